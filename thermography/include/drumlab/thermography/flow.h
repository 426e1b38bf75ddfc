// The flow observables of a frame series, and the model's side of them: a DEM frame's particles
// drawn through the camera's geometry and analysed by the same AnalyseBed as the camera's frames,
// so that what the image analysis does to a bed (pixel grid, smoothing, threshold, morphology)
// is done to both sides of the comparison (docs/thermography.md, "Flow observables").
#ifndef DRUMLAB_THERMOGRAPHY_FLOW_H_
#define DRUMLAB_THERMOGRAPHY_FLOW_H_

#include <cmath>
#include <cstddef>
#include <filesystem>
#include <map>
#include <span>
#include <string>

#include <nlohmann/json.hpp>

#include "drumlab/thermography/roi.h"
#include "drumlab/thermography/synth.h"

namespace drumlab::thermography {

// One frame's bed as the series summary sees it (BedAnalysis without its mask).
struct BedFlow {
  bool found = false;
  std::string reason;  // why not found
  BedFlowObservables observables;
};
BedFlow FlowOf(const BedAnalysis& bed);

struct FlowStatistic {
  double mean = std::nan("");
  double frame_std = std::nan("");       // frame-to-frame scatter, sample std (ddof 1)
  double standard_error = std::nan("");  // of the mean, blocked (core/blocking.h); NaN below 4 frames
};

// The series: frames where the bed was not found are counted by their reason and left out; the
// others are taken in order (consecutive frames stay neighbours for the blocking, across a gap too).
struct FlowSummary {
  std::size_t frames = 0;                       // analysed
  std::size_t frames_used = 0;                  // bed found
  std::map<std::string, std::size_t> excluded;  // reason -> frames
  RotationSense rotation = RotationSense::kCounterClockwise;
  std::map<std::string, FlowStatistic> observables;  // by BedFlowFields() name, every one present

  // flow.json: {"frames", "frames_used", "excluded": {reason: n}, "rotation": "ccw",
  // "standard_error": "<method>", "observables": {name: {"mean", "frame_std", "standard_error"}}}
  // (null for NaN).
  nlohmann::json ToJson() const;
  // Throws InputError naming `source` and the key when a field is missing or of the wrong type.
  static FlowSummary FromJson(const nlohmann::json& j, const std::string& source);
};
FlowSummary SummariseFlow(std::span<const BedFlow> frames, RotationSense rotation);

// The model's bed in one frame: particle centres (drum axis at the origin, x right, y up, metres)
// and radii, the drum's inner radius in metres, drawn by ProjectParticles and the scene's own
// rasterisation (RenderFrame's true temperature: the particles `bed_warmer` ? 10 K above : below
// the back wall, the ring at its temperature; no camera noise, mesh or reflection, which the
// analysis's low-pass is for and which a model cannot know), then AnalyseBed with `options` on
// the scene's drum circle. A frame without particles is not found.
BedAnalysis AnalyseParticleBed(std::span<const double> x_m, std::span<const double> y_m,
                               std::span<const double> radius_m, double drum_radius_m, const SceneOptions& scene,
                               const BedOptions& options);

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_FLOW_H_
