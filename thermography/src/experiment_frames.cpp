#include "drumlab/thermography/experiment_frames.h"

#include <algorithm>

#include <fmt/format.h>

#include "drumlab/core/config.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/thermography/import.h"

namespace drumlab::thermography {

namespace {

constexpr const char* kManifest = "recording.toml";

// The manifest, read with the project's config machinery (unknown keys are errors).
struct Manifest {
  std::string condition;
  double rpm = 0.0;
  int particles = 0;
  std::string roi;
  std::string drum;
  double every_s = 300.0;
  double end_s = 1800.0;
  double tolerance_s = 1.0;
  std::string format;
  int repeats = 0;
  template <class V>
  void Visit(V& v) {
    v.Field("condition", condition, "condition name");
    v.Field("rpm", rpm, "drum speed [rev/min]", config::NonNegative());
    v.Field("particles", particles, "particle count", config::InRange(0, 1e7));  // particles.count's bound
    v.Field("roi", roi, "ROI X,Y,W,H of the bed (pixels)");
    v.Field("drum", drum, "drum circle CX,CY,R (pixels)");
    // A curves file's bound on time_s: what a drum measurement can last.
    v.Field("every_s", every_s, "reading interval [s]", config::Positive(), config::InRange(0, 1e6));
    v.Field("end_s", end_s, "last reading [s]", config::Positive(), config::InRange(0, 1e6));
    v.Field("tolerance_s", tolerance_s, "largest distance of a frame from a reading time [s]", config::Positive());
    v.Field("format", format, "file format of the recordings");
    v.Field("repeats", repeats, "number of repeat folders", config::InRange(1, 1000));
  }
};

std::string RepeatFolder(int r) { return fmt::format("repeat_{}", r + 1); }

}  // namespace

SceneOptions ConditionScene(int width_px, int particles, double background_K, double ring_K, std::uint64_t seed) {
  SceneOptions scene;
  scene.width = width_px;
  scene.height = width_px * 3 / 4;
  scene.drum = DrumCircle{0.5 * scene.width, 0.5 * scene.height, 0.42 * scene.height};
  scene.ring_width_px = std::max(2.0, 0.03 * scene.width);
  scene.background_K = background_K;
  scene.ring_K = ring_K;
  scene.seed = seed;
  scene.fill_fraction = std::clamp(0.36 * particles / 800.0, 0.05, 0.6);
  return scene;
}

Roi WriteConditionRecordings(const ExperimentCurve& curve, const SceneOptions& scene, SynthFormat format,
                             const std::filesystem::path& folder) {
  if (curve.repeats_K.empty())
    throw UsageError(fmt::format("condition {}: no repeats to render", curve.condition));
  if (const std::string why = scene.Validate(); !why.empty()) throw UsageError("scene: " + why);
  const Roi roi = SuggestedBedRoi(scene);
  for (std::size_t r = 0; r < curve.repeats_K.size(); ++r) {
    SceneOptions repeat_scene = scene;
    repeat_scene.seed = scene.seed + r;
    const std::vector<double>& rise = curve.repeats_K[r];
    const auto temperature_K = [&](double t) {
      return scene.background_K + InterpolateLinear(curve.time_s, rise, t, OutsideRange::kClamp);
    };
    RenderRecording(repeat_scene, curve.time_s, temperature_K, format, folder / RepeatFolder(static_cast<int>(r)));
  }
  const double every = curve.time_s.size() > 1 ? curve.time_s[1] - curve.time_s[0] : curve.time_s.back();
  const std::string manifest = fmt::format(
      "# Camera recordings of one condition: one folder per repeat (drumlab synth experiment).\n"
      "condition = \"{}\"\nrpm = {}\nparticles = {}\nroi = \"{}\"\ndrum = \"{},{},{}\"\nevery_s = {}\nend_s = {}\n"
      "format = \"{}\"\nrepeats = {}\n",
      curve.condition, curve.rpm, curve.particles, roi.ToString(), scene.drum.center_x_px, scene.drum.center_y_px, scene.drum.radius_px,
      every, curve.time_s.back(), ToString(format), curve.repeats_K.size());
  WriteFileAtomically(folder / kManifest, manifest);
  return roi;
}

ExperimentCurve ImportConditionRecordings(const std::filesystem::path& folder, const std::string& condition,
                                          double rpm, int particles, int threads) {
  const std::filesystem::path manifest_path = folder / kManifest;
  if (!std::filesystem::exists(manifest_path))
    throw InputError(fmt::format("{}: missing; a frame folder needs a manifest naming its ROI and readings",
                                 manifest_path.string()));
  Manifest m;
  config::Read(config::Document::FromFile(manifest_path), m);
  ImportOptions options;
  try {
    options.rois = {Roi::Parse(m.roi)};
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: key `roi`: {}", manifest_path.string(), e.what()));
  }
  options.threads = threads;
  std::vector<double> times;
  try {
    times = EveryTimes(m.every_s, m.end_s);
  } catch (const UsageError& e) {
    throw InputError(fmt::format("{}: keys `every_s` and `end_s`: {}", manifest_path.string(), e.what()));
  }
  std::vector<std::vector<FrameResult>> repeats;
  for (int r = 0; r < m.repeats; ++r) {
    const std::filesystem::path dir = folder / RepeatFolder(r);
    if (!std::filesystem::is_directory(dir))
      throw InputError(fmt::format("{}: missing repeat folder (the manifest says {} repeats)", dir.string(), m.repeats));
    repeats.push_back(ImportAtTimes(Recording::Open({dir}, options.sequence), options, times, m.tolerance_s));
  }
  return BuildCurve(repeats, condition.empty() ? m.condition : condition, rpm > 0 ? rpm : m.rpm,
                    particles > 0 ? particles : m.particles);
}

}  // namespace drumlab::thermography
