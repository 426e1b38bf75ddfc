// Synthetic forward model: what the camera sees of the drum through the front mesh, written in
// every supported format so tests and the main job exercise the real readers.
//
// Per pixel (notes §5, FLIR external-optics form, eq. of ObjectTemperatureModel kFlir):
//   W_cam = tw(x,y) [tau (e W(T_o) + (1-e) W(T_r(x,y))) + (1-tau) W(T_atm)]
//           + (1 - tw(x,y) - rw) W(T_mesh) + rw W(T_r),        raw = W_cam - O
// tw(x,y): the mesh's open-area pattern (mean = mesh transmission) or uniform; T_r(x,y): the
// reflected temperature plus an optional Gaussian reflection; then camera noise (NETD, white,
// scene-referred) and quantisation to 16-bit counts.
#ifndef DRUMLAB_THERMOGRAPHY_SYNTH_H_
#define DRUMLAB_THERMOGRAPHY_SYNTH_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "drumlab/thermography/frame.h"
#include "drumlab/thermography/roi.h"
#include "drumlab/thermography/writers.h"

namespace drumlab::thermography {

struct Particle {
  double x_px = 0, y_px = 0, radius_px = 0;
  double temperature_K = 0;
};

struct SceneOptions {
  int width = 640;
  int height = 480;
  DrumCircle drum{320.0, 240.0, 200.0};  // inner edge of the ring in the image
  double ring_width_px = 14.0;

  // Parametric bed (used when `particles` is empty): the circular segment holding
  // `fill_fraction` of the drum's cross-section, free surface at `angle_of_repose_deg`
  // (positive: rising to the right in the image).
  double fill_fraction = 0.35;
  double angle_of_repose_deg = 30.0;
  // Bed from a DEM snapshot: discs in pixel coordinates, drawn in order; bed pixels not covered
  // by any disc show the background.
  std::vector<Particle> particles;

  double background_K = 293.15;  // drum back wall
  double ring_K = 293.15;
  double bed_emissivity = 0.38;  // true emissivity of the particles
  double background_emissivity = 0.9;
  double ring_emissivity = 0.3;

  // Scene (truth) around the object; also what the camera states unless `stated` is set.
  ObjectParameters scene;  // scene.emissivity is ignored (per-surface emissivities above)
  // Mesh: transmission = scene.window_transmission, temperature = scene.window_K.
  bool mesh_pattern = false;     // render the wire pattern (moiré) instead of a uniform window
  double mesh_pitch_px = 1.3;    // 0.42 mm pitch at ~0.33 mm/px (notes §5)
  double mesh_angle_deg = 7.0;

  // Reflection of a warm source on the front surfaces (adds to the reflected temperature).
  double reflection_K = 0.0;
  double reflection_x_px = 0.0, reflection_y_px = 0.0, reflection_sigma_px = 30.0;

  double netd_K = 0.03;  // camera noise (1 sigma); 0 = noise off
  std::uint64_t seed = 1;

  // Camera: SC660-like calibration by default. The stated object parameters default to the
  // scene's with emissivity = bed_emissivity.
  PlanckConstants planck;
  AtmosphereConstants atmosphere;
  std::optional<ObjectParameters> stated;
  std::string camera_model = "drumlab synthetic A700";
  std::int64_t start_unix_time_s = 1655000000;  // time stamp of t = 0
  int frame_rate_hz = 30;

  // Temperature-linear and CSV outputs.
  double tlinear_kelvin_per_count = 0.01;  // 0.01 (10 mK) or 0.1 (100 mK)
  CsvWriteOptions csv;

  std::string Validate() const;  // empty when usable
  ObjectParameters StatedParameters() const;
};

struct RenderedFrame {
  Frame frame;                        // kRadiometric with CameraInfo, time stamp set
  std::vector<float> true_object_K;   // imposed temperature per pixel
  std::vector<std::uint8_t> bed_mask; // 1 where the bed (a particle, or the parametric segment) is
};

// Renders one frame at time `time_s` with a uniform bed temperature (parametric bed) or the
// particles' own temperatures. `frame_index` seeds the noise.
RenderedFrame RenderFrame(const SceneOptions& scene, double time_s, double bed_temperature_K,
                          std::uint64_t frame_index = 0);

// The camera's view converted to a temperature-linear frame (what an A700 streams in
// TemperatureLinear mode: the camera's stated parameters applied, FLIR form).
Frame ToTemperatureLinear(const Frame& radiometric, double kelvin_per_count);

// A synthetic output format: the name of one of the format table's synthetic writers
// ("flir-jpeg", "flir-jpeg-png", "seq", "csq", "tiff", "png", "csv", "thermimage-raw";
// SynthFormatNames() in formats.h). Constructing one from an unknown name is a UsageError.
class SynthFormat {
 public:
  SynthFormat(std::string_view name);  // NOLINT(google-explicit-constructor): SynthFormat("seq")
  SynthFormat(const char* name) : SynthFormat(std::string_view(name)) {}  // NOLINT
  const std::string& name() const { return name_; }
  bool operator==(const SynthFormat& other) const = default;

 private:
  std::string name_;
};
const char* ToString(const SynthFormat& f);
SynthFormat ParseSynthFormat(const std::string& name);  // UsageError listing the known names
std::vector<SynthFormat> AllSynthFormats();

struct RecordingFiles {
  std::vector<std::filesystem::path> files;  // in frame order; one file for SEQ/CSQ
  SynthFormat format = "seq";
};

// Renders a recording of one experimental condition: a frame at each time with the bed at
// bed_temperature_K(t) (parametric bed), written to `dir` in `format`. Single-frame formats are
// named frame_<index>_t<seconds>s.<ext> (times also in the metadata where the format has it);
// multi-frame ones recording.<ext> (Thermimage raw: recording_W<w>_H<h>_F<n>_I<interval>.raw).
RecordingFiles RenderRecording(const SceneOptions& scene, const std::vector<double>& frame_times_s,
                               const std::function<double(double)>& bed_temperature_K, const SynthFormat& format,
                               const std::filesystem::path& dir);
// Renders a recording whose bed moves: frame i is `scene` with the discs `particles(i)` as its
// bed (ProjectParticles' discs, each at its own temperature; must not be empty), at
// frame_times_s[i], written like RenderRecording.
RecordingFiles RenderParticleRecording(const SceneOptions& scene, const std::vector<double>& frame_times_s,
                                       const std::function<std::vector<Particle>(std::size_t)>& particles,
                                       const SynthFormat& format, const std::filesystem::path& dir);
// Writes already rendered frames (e.g. from a DEM snapshot sequence).
RecordingFiles WriteRecording(const SceneOptions& scene, std::span<const Frame> frames, const SynthFormat& format,
                              const std::filesystem::path& dir);

// The bed ROI a lead job can use: the largest axis-aligned rectangle of `size_px` centred on the
// parametric bed's centroid (inside the bed segment).
Roi SuggestedBedRoi(const SceneOptions& scene, int size_px = 40);

// DEM snapshot (drum axis at the origin, x right, y up, metres) -> discs in image pixels.
std::vector<Particle> ProjectParticles(std::span<const double> x_m, std::span<const double> y_m,
                                       std::span<const double> radius_m, std::span<const double> temperature_K,
                                       double drum_radius_m, const SceneOptions& scene);

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_SYNTH_H_
