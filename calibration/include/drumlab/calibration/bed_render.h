// The camera's view of a stored DEM window (issue 25 item 1): the window's bed frames
// (solver::BedFrames, the particles' positions at the camera's frame rate) projected through the
// camera geometry of a synthetic scene (thermography::ProjectParticles: the drum circle in the
// image, the drum's inner radius in metres), each particle at its own temperature, so that
// thermography::RenderFrame draws the DEM's bed through the mesh window with the bed's emissivity.
// Here rather than in thermography, which knows no solver.
#ifndef DRUMLAB_CALIBRATION_BED_RENDER_H_
#define DRUMLAB_CALIBRATION_BED_RENDER_H_

#include <cstddef>
#include <memory>
#include <span>
#include <vector>

#include "drumlab/solver/config.h"
#include "drumlab/solver/thermal.h"
#include "drumlab/thermography/experiment_frames.h"
#include "drumlab/thermography/synth.h"

namespace drumlab::calibration {

// Bed frame `frame` of `window` as discs in the image of `scene`: particle i at its x, y in the
// cross-section, radius geometry.radius_m[i], temperature temperature_K[i] (one per particle).
// The discs are in drawing order, back wall first: the camera looks through the front wall, so a
// particle nearer the front hides one behind it. UsageError when the window has no such frame
// (windows recorded before drumlab kept bed frames have none) or the sizes differ.
std::vector<thermography::Particle> ProjectBedFrame(const solver::ThermalWindow& window, std::size_t frame,
                                                    std::span<const double> temperature_K, double drum_radius_m,
                                                    const thermography::SceneOptions& scene);

// `scene` with that bed as its particles: RenderFrame(BedScene(...), t, 0.0) is the frame.
thermography::SceneOptions BedScene(const thermography::SceneOptions& scene, const solver::ThermalWindow& window,
                                    std::size_t frame, std::span<const double> temperature_K,
                                    double drum_radius_m);

// Each particle's rise over thermal.initial_temperature_K at `times_s` (ascending, >= 0) as the
// replay of `window` gives it at `lambda` with `effects` (IntegrateReplay with its default seed,
// as SolverForwardModel replays a window), times the camera gain: [time][particle], the curve's
// row nearest each time (rows every thermal.output_interval_s).
std::vector<std::vector<double>> ReplayParticleRises(const solver::ThermalWindow& window,
                                                     const solver::ThermalConfig& thermal,
                                                     const solver::EffectsConfig& effects, double lambda,
                                                     const std::vector<double>& times_s);

// The condition's bed for thermography::WriteConditionRecordings: the window's bed frames through
// `scene`, particle i at the bed's mean plus deviation_K[reading][i] (an empty `deviation_K`:
// every particle at the mean).
thermography::ConditionBed WindowConditionBed(std::shared_ptr<const solver::ThermalWindow> window,
                                              std::vector<std::vector<double>> deviation_K, double drum_radius_m,
                                              const thermography::SceneOptions& scene);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_BED_RENDER_H_
