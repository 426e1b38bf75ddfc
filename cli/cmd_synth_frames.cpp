// drumlab synth frames: render synthetic FLIR recordings of the drum (forward model in
// thermography/synth.h) in every supported format, so the readers can be exercised end to end.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/folder_lock.h"
#include "drumlab/core/run_info.h"
#include "drumlab/thermography/formats.h"
#include "drumlab/thermography/synth.h"

namespace drumlab::cli {

namespace {

namespace th = drumlab::thermography;

struct SynthFramesArgs {
  std::string out_dir;
  std::vector<std::string> formats = {"seq"};
  std::vector<double> times;
  double every_s = 300.0;
  double duration_s = 1800.0;
  double bed_start_K = 300.0;
  double bed_rate_K_per_s = 0.002;
  std::string bed_curve;   // CSV time_s,temperature_K (linear interpolation)
  std::string particles;   // CSV x_px,y_px,radius_px,temperature_K
  int width = 640, height = 480;
  std::string drum = "320,240,200";
  double fill = 0.35, angle_deg = 30.0;
  double emissivity = 0.38;
  std::optional<double> stated_emissivity;
  double background_K = 293.15, reflected_K = 293.15, atmosphere_K = 293.15, window_K = 293.15;
  double window_transmission = 1.0, distance_m = 0.5, humidity = 0.5;
  bool mesh_pattern = false;
  double mesh_pitch_px = 1.3;
  double reflection_K = 0.0;
  double netd_K = 0.03;
  std::uint64_t seed = 1;
  double tlinear_resolution_K = 0.01;
};

// Rows of numbers from a small CSV with a header line.
std::vector<std::vector<double>> ReadTable(const std::string& path, std::size_t cols) {
  // Regular files only, bounded: a FIFO would block, /dev/zero never end.
  std::istringstream in(ReadFile(path, std::uint64_t{256} << 20, "table"));
  std::vector<std::vector<double>> rows;
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (line.empty() || line[0] == '#' || (no == 1 && line.find_first_of("0123456789") != 0 && line[0] != '-')) continue;
    std::stringstream ss(line);
    std::string item;
    std::vector<double> r;
    while (std::getline(ss, item, ',')) {
      try {
        r.push_back(std::stod(item));
      } catch (const std::exception&) {
        throw InputError(fmt::format("{}:{}: expected a number, got '{}'", path, no, item));
      }
    }
    if (r.size() != cols) throw InputError(fmt::format("{}:{}: expected {} values, got {}", path, no, cols, r.size()));
    rows.push_back(std::move(r));
  }
  if (rows.empty()) throw InputError(path + ": no rows");
  return rows;
}

int RunSynthFrames(const SynthFramesArgs& a) {
  if (a.out_dir.empty()) throw UsageError("--out DIR is required");
  th::SceneOptions s;
  s.width = a.width;
  s.height = a.height;
  s.drum = th::ParseDrumCircle(a.drum);
  s.fill_fraction = a.fill;
  s.angle_of_repose_deg = a.angle_deg;
  s.bed_emissivity = a.emissivity;
  s.background_K = a.background_K;
  s.ring_K = a.background_K;
  s.scene.reflected_K = a.reflected_K;
  s.scene.atmosphere_K = a.atmosphere_K;
  s.scene.window_K = a.window_K;
  s.scene.window_transmission = a.window_transmission;
  s.scene.distance_m = a.distance_m;
  s.scene.relative_humidity = a.humidity > 1 ? a.humidity / 100 : a.humidity;
  if (a.stated_emissivity) {
    th::ObjectParameters st = s.scene;
    st.emissivity = *a.stated_emissivity;
    s.stated = st;
  }
  s.mesh_pattern = a.mesh_pattern;
  s.mesh_pitch_px = a.mesh_pitch_px;
  s.reflection_K = a.reflection_K;
  s.reflection_x_px = s.drum.center_x_px - 0.4 * s.drum.radius_px;
  s.reflection_y_px = s.drum.center_y_px - 0.4 * s.drum.radius_px;
  s.netd_K = a.netd_K;
  s.seed = a.seed;
  s.tlinear_kelvin_per_count = a.tlinear_resolution_K;
  if (!a.particles.empty())
    for (const auto& r : ReadTable(a.particles, 4)) s.particles.push_back({r[0], r[1], r[2], r[3]});
  if (auto why = s.Validate(); !why.empty()) throw UsageError("synthetic scene: " + why);

  std::vector<double> times = a.times;
  if (times.empty()) {
    if (!(a.every_s > 0) || !(a.duration_s >= 0) || !std::isfinite(a.duration_s))
      throw UsageError("--every-s must be > 0 and --duration-s a finite number >= 0");
    // Counted before anything is allocated: each frame is a whole camera image in every format.
    constexpr double kMaxFrames = 100000;
    if (a.duration_s / a.every_s + 1 > kMaxFrames)
      throw UsageError(fmt::format("--every-s {} over --duration-s {} gives {:.3g} frames, more than the {:g} a "
                                   "synthetic recording may have; render at a longer interval",
                                   a.every_s, a.duration_s, a.duration_s / a.every_s + 1, kMaxFrames));
    for (int k = 0; k * a.every_s <= a.duration_s * (1 + 1e-12); ++k) times.push_back(k * a.every_s);
  }
  std::function<double(double)> bed = [&](double t) { return a.bed_start_K + a.bed_rate_K_per_s * t; };
  std::vector<std::vector<double>> curve;
  if (!a.bed_curve.empty()) {
    curve = ReadTable(a.bed_curve, 2);
    bed = [&curve](double t) {
      if (t <= curve.front()[0]) return curve.front()[1];
      for (std::size_t i = 1; i < curve.size(); ++i)
        if (t <= curve[i][0]) {
          const double w = (t - curve[i - 1][0]) / (curve[i][0] - curve[i - 1][0]);
          return curve[i - 1][1] + w * (curve[i][1] - curve[i - 1][1]);
        }
      return curve.back()[1];
    };
  }
  std::vector<th::SynthFormat> formats;
  for (const auto& f : a.formats) {
    if (f == "all") {
      formats = th::AllSynthFormats();
      break;
    }
    formats.push_back(th::ParseSynthFormat(f));
  }
  const std::filesystem::path out(a.out_dir);
  const FolderLock lock(out);
  const FolderLog log(out);
  nlohmann::json files = nlohmann::json::object();
  for (th::SynthFormat f : formats) {
    const auto rec = th::RenderRecording(s, times, bed, f, out / th::ToString(f));
    nlohmann::json list = nlohmann::json::array();
    for (const auto& p : rec.files) list.push_back(p.string());
    files[th::ToString(f)] = list;
    spdlog::info("synth frames: {} frames as {} in {}", times.size(), th::ToString(f), (out / th::ToString(f)).string());
  }
  std::string truth = "time_s,bed_temperature_K\n";
  for (double t : times) truth += fmt::format("{:.6f},{:.6f}\n", t, bed(t));
  WriteFileAtomically(out / "truth.csv", truth);
  nlohmann::json summary;
  summary["run"] = RunMetadata();
  summary["command"] = "synth frames";
  summary["frames"] = times.size();
  summary["files"] = files;
  summary["truth_csv"] = (out / "truth.csv").string();
  if (s.particles.empty()) summary["suggested_roi"] = th::SuggestedBedRoi(s).ToString();
  summary["scene"] = {{"width", s.width},
                      {"height", s.height},
                      {"drum_circle_px", {s.drum.center_x_px, s.drum.center_y_px, s.drum.radius_px}},
                      {"fill_fraction", s.fill_fraction},
                      {"angle_of_repose_deg", s.angle_of_repose_deg},
                      {"bed_emissivity", s.bed_emissivity},
                      {"stated_emissivity", s.StatedParameters().emissivity},
                      {"reflected_K", s.scene.reflected_K},
                      {"atmosphere_K", s.scene.atmosphere_K},
                      {"window_K", s.scene.window_K},
                      {"window_transmission", s.scene.window_transmission},
                      {"distance_m", s.scene.distance_m},
                      {"relative_humidity", s.scene.relative_humidity},
                      {"mesh_pattern", s.mesh_pattern},
                      {"netd_K", s.netd_K},
                      {"seed", s.seed},
                      {"particles", s.particles.size()},
                      {"tlinear_kelvin_per_count", s.tlinear_kelvin_per_count}};
  WriteJsonAtomically(out / "summary.json", summary);
  return 0;
}

}  // namespace

void AddSynthFrames(CLI::App& synth, Action& action) {
  auto* app = synth.add_subcommand("frames", "render synthetic FLIR frames of the drum in every supported format");
  auto a = std::make_shared<SynthFramesArgs>();
  app->add_option("--out", a->out_dir, "output directory (one folder per format, truth.csv, summary.json)")->required();
  app->add_option("--format", a->formats,
                  fmt::format("{} or all (repeatable)", fmt::join(drumlab::thermography::SynthFormatNames(), ", ")));
  app->add_option("--times", a->times, "frame times [s] (comma separated)")->delimiter(',');
  app->add_option("--every-s", a->every_s, "frame interval [s] when --times is not given");
  app->add_option("--duration-s", a->duration_s, "recording length [s] when --times is not given");
  app->add_option("--bed-start-K", a->bed_start_K, "bed temperature at t = 0 [K]");
  app->add_option("--bed-rate-K-per-s", a->bed_rate_K_per_s, "linear bed heating rate [K/s]");
  app->add_option("--bed-curve", a->bed_curve, "CSV time_s,temperature_K of the bed (overrides start/rate)")
      ->check(CLI::ExistingFile);
  app->add_option("--particles", a->particles, "CSV x_px,y_px,radius_px,temperature_K: bed from a DEM snapshot")
      ->check(CLI::ExistingFile);
  app->add_option("--width", a->width, "image width [px]");
  app->add_option("--height", a->height, "image height [px]");
  app->add_option("--drum", a->drum, "drum circle CX,CY,R [px]");
  app->add_option("--fill", a->fill, "bed fill fraction of the drum cross-section");
  app->add_option("--angle", a->angle_deg, "dynamic angle of repose [deg]");
  app->add_option("--emissivity", a->emissivity, "true bed emissivity (0.38 in the paper)");
  app->add_option("--stated-emissivity", a->stated_emissivity, "emissivity the camera states in the files");
  app->add_option("--background-K", a->background_K, "drum back wall and ring temperature [K]");
  app->add_option("--reflected-K", a->reflected_K, "reflected apparent temperature [K]");
  app->add_option("--atmosphere-K", a->atmosphere_K, "air temperature [K]");
  app->add_option("--window-K", a->window_K, "mesh temperature [K]");
  app->add_option("--window-transmission", a->window_transmission, "mesh transmission (open fraction)");
  app->add_option("--distance-m", a->distance_m, "camera-object distance [m]");
  app->add_option("--humidity", a->humidity, "relative humidity (fraction, or percent if > 1)");
  app->add_flag("--mesh-pattern", a->mesh_pattern, "render the wire pattern (moire) instead of a uniform window");
  app->add_option("--mesh-pitch-px", a->mesh_pitch_px, "mesh pitch in pixels");
  app->add_option("--reflection-K", a->reflection_K, "amplitude of a warm reflection on the front surfaces [K]");
  app->add_option("--netd-K", a->netd_K, "camera noise, 1 sigma [K] (0: off)");
  app->add_option("--seed", a->seed, "noise seed");
  app->add_option("--tlinear-resolution", a->tlinear_resolution_K, "kelvin per count of TIFF/PNG outputs (0.01 or 0.1)");
  app->callback([&action, a] { action = [a] { return RunSynthFrames(*a); }; });
}

}  // namespace drumlab::cli
