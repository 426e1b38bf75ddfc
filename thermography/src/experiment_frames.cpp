#include "drumlab/thermography/experiment_frames.h"

#include <algorithm>
#include <cmath>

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
  std::string flow;  // sub-folder of the flow recording; empty: none (manifests before it)
  double flow_frame_rate_hz = 0.0;
  int flow_frames = 0;
  std::string rotation = "ccw";  // as the camera sees the drum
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
    v.Field("flow", flow, "sub-folder of the flow recording (the bed at the camera's frame rate)");
    v.Field("flow_frame_rate_hz", flow_frame_rate_hz, "frame rate of the flow recording [Hz]", config::NonNegative());
    v.Field("flow_frames", flow_frames, "frames of the flow recording", config::InRange(0, 1e6));
    v.Field("rotation", rotation, "which way the drum turns as the camera sees it", config::OneOf({"ccw", "cw"}));
  }
};

Manifest ReadManifest(const std::filesystem::path& folder) {
  const std::filesystem::path manifest_path = folder / kManifest;
  if (!std::filesystem::exists(manifest_path))
    throw InputError(fmt::format("{}: missing; a frame folder needs a manifest naming its ROI and readings",
                                 manifest_path.string()));
  Manifest m;
  config::Read(config::Document::FromFile(manifest_path), m);
  return m;
}

constexpr const char* kFlowFolder = "flow";

// The bed pixels of every bed frame (noise-free renders of the discs).
std::vector<std::vector<std::uint8_t>> BedMasks(const SceneOptions& scene, const ConditionBed& bed) {
  SceneOptions s = scene;
  s.netd_K = 0.0;
  std::vector<std::vector<std::uint8_t>> masks;
  for (std::size_t f = 0; f < bed.frames; ++f) {
    s.particles = bed.particles(f, 0, scene.background_K);
    masks.push_back(RenderFrame(s, 0.0, scene.background_K).bed_mask);
  }
  return masks;
}

// The largest square up to `size_px` about the centre of the pixels that are bed in most frames,
// at least `min_bed` bed in every frame: between the discs the camera sees the back wall, and a
// reading's ROI mean should be mostly particles.
Roi BedFramesRoi(const SceneOptions& scene, const std::vector<std::vector<std::uint8_t>>& masks, int size_px = 40,
                 double min_bed = 0.8) {
  const int w = scene.width, h = scene.height;
  std::vector<int> count(static_cast<std::size_t>(w) * h, 0);
  for (const auto& m : masks)
    for (std::size_t i = 0; i < m.size(); ++i) count[i] += m[i];
  double sx = 0, sy = 0, n = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (2 * count[static_cast<std::size_t>(y) * w + x] > static_cast<int>(masks.size())) {
        sx += x + 0.5;
        sy += y + 0.5;
        n += 1;
      }
  if (n == 0) throw UsageError("the DEM bed covers no pixel in most of its frames");
  for (int sz = size_px; sz >= 2; --sz) {
    const int x0 = static_cast<int>(std::lround(sx / n - sz / 2.0)), y0 = static_cast<int>(std::lround(sy / n - sz / 2.0));
    if (x0 < 0 || y0 < 0 || x0 + sz > w || y0 + sz > h) continue;
    bool ok = true;
    for (std::size_t f = 0; ok && f < masks.size(); ++f) {
      int bed_px = 0;
      for (int y = y0; y < y0 + sz; ++y)
        for (int x = x0; x < x0 + sz; ++x) bed_px += masks[f][static_cast<std::size_t>(y) * w + x];
      ok = bed_px >= min_bed * sz * sz;
    }
    if (ok) return Roi::Rect(x0, y0, sz, sz, "bed");
  }
  throw UsageError(fmt::format("the DEM bed is too thin for an ROI at least {:.0f} % bed in every frame", 100 * min_bed));
}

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
                             const std::filesystem::path& folder, const ConditionBed* bed) {
  if (curve.repeats_K.empty())
    throw UsageError(fmt::format("condition {}: no repeats to render", curve.condition));
  if (const std::string why = scene.Validate(); !why.empty()) throw UsageError("scene: " + why);
  if (bed != nullptr && (bed->frames == 0 || !(bed->frame_rate_hz > 0) || !bed->particles))
    throw UsageError(fmt::format("condition {}: the DEM bed has no frames or no frame rate", curve.condition));
  const Roi roi = bed != nullptr ? BedFramesRoi(scene, BedMasks(scene, *bed)) : SuggestedBedRoi(scene);
  const std::size_t readings = curve.time_s.size();
  for (std::size_t r = 0; r < curve.repeats_K.size(); ++r) {
    SceneOptions repeat_scene = scene;
    repeat_scene.seed = scene.seed + r;
    const std::vector<double>& rise = curve.repeats_K[r];
    const std::filesystem::path dir = folder / RepeatFolder(static_cast<int>(r));
    if (bed == nullptr) {
      const auto temperature_K = [&](double t) {
        return scene.background_K + InterpolateLinear(curve.time_s, rise, t, OutsideRange::kClamp);
      };
      RenderRecording(repeat_scene, curve.time_s, temperature_K, format, dir);
    } else {
      // The repeats go on through the window's frames, so each reading shows another bed.
      const auto particles = [&](std::size_t k) {
        return bed->particles((r * readings + k) % bed->frames, k, scene.background_K + rise[k]);
      };
      RenderParticleRecording(repeat_scene, curve.time_s, particles, format, dir);
    }
  }
  const double every = curve.time_s.size() > 1 ? curve.time_s[1] - curve.time_s[0] : curve.time_s.back();
  std::string manifest = fmt::format(
      "# Camera recordings of one condition: one folder per repeat (drumlab synth experiment).\n"
      "condition = \"{}\"\nrpm = {}\nparticles = {}\nroi = \"{}\"\ndrum = \"{},{},{}\"\nevery_s = {}\nend_s = {}\n"
      "format = \"{}\"\nrepeats = {}\n",
      curve.condition, curve.rpm, curve.particles, roi.ToString(), scene.drum.center_x_px, scene.drum.center_y_px, scene.drum.radius_px,
      every, curve.time_s.back(), ToString(format), curve.repeats_K.size());
  if (bed != nullptr) {
    SceneOptions flow_scene = scene;
    flow_scene.seed = scene.seed + curve.repeats_K.size();
    const double end_rise = curve.temperature_rise_K.empty() ? curve.repeats_K[0].back() : curve.temperature_rise_K.back();
    std::vector<double> times;
    for (std::size_t f = 0; f < bed->frames; ++f) times.push_back(curve.time_s.back() + static_cast<double>(f) / bed->frame_rate_hz);
    RenderParticleRecording(
        flow_scene, times,
        [&](std::size_t f) { return bed->particles(f, readings - 1, scene.background_K + end_rise); }, format,
        folder / kFlowFolder);
    manifest += fmt::format(
        "# The flow recording: the DEM window's bed at the camera's frame rate, from the last reading on.\n"
        "flow = \"{}\"\nflow_frame_rate_hz = {}\nflow_frames = {}\n",
        kFlowFolder, bed->frame_rate_hz, bed->frames);
  }
  WriteFileAtomically(folder / kManifest, manifest);
  return roi;
}

std::optional<FlowRecording> ConditionFlowRecording(const std::filesystem::path& folder) {
  const Manifest m = ReadManifest(folder);
  if (m.flow.empty()) return std::nullopt;
  const std::filesystem::path dir = folder / m.flow;
  if (!std::filesystem::is_directory(dir))
    throw InputError(fmt::format("{}: missing flow recording folder (the manifest names `flow = \"{}\"`)", dir.string(), m.flow));
  if (!(m.flow_frame_rate_hz > 0) || m.flow_frames < 1)
    throw InputError(fmt::format("{}: `flow` needs a positive flow_frame_rate_hz and flow_frames", (folder / kManifest).string()));
  FlowRecording out{dir, m.flow_frame_rate_hz, m.flow_frames, m.format, {}, ParseRotationSense(m.rotation), {}};
  try {
    out.drum = ParseDrumCircle(m.drum);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: key `drum` (the flow recording needs the drum circle): {}",
                                 (folder / kManifest).string(), e.what()));
  }
  try {
    out.curve_roi = Roi::Parse(m.roi);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: key `roi`: {}", (folder / kManifest).string(), e.what()));
  }
  return out;
}

std::optional<FlowSummary> ImportConditionFlow(const std::filesystem::path& folder, const BedOptions& bed,
                                               int threads) {
  const std::optional<FlowRecording> flow = ConditionFlowRecording(folder);
  if (!flow) return std::nullopt;
  const Manifest m = ReadManifest(folder);
  const std::filesystem::path manifest_path = folder / kManifest;
  ImportOptions options;
  options.drum = flow->drum;
  try {
    options.rois = {Roi::Parse(m.roi)};  // the import's ROI statistics are not used here
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: key `roi`: {}", manifest_path.string(), e.what()));
  }
  options.bed = bed;
  options.bed.rotation = flow->rotation;
  options.sequence.frame_rate_hz = flow->frame_rate_hz;
  options.threads = threads;
  const Recording recording = Recording::Open({flow->dir}, options.sequence);
  if (recording.size() != static_cast<std::size_t>(flow->frames))
    throw InputError(fmt::format("{}: {} frames, the manifest says flow_frames = {}", flow->dir.string(),
                                 recording.size(), flow->frames));
  return SummariseFlow(ImportRecording(recording, options), options.bed.rotation);
}

ExperimentCurve ImportConditionRecordings(const std::filesystem::path& folder, const std::string& condition,
                                          double rpm, int particles, int threads) {
  const Manifest m = ReadManifest(folder);
  const std::filesystem::path manifest_path = folder / kManifest;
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
