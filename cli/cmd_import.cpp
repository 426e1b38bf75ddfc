// drumlab import: FLIR recordings -> kelvin -> ROI statistics per frame, optional sampling every
// N seconds, repeats -> curves CSV.
#include <cmath>
#include <filesystem>
#include <iostream>
#include <optional>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/folder_lock.h"
#include "drumlab/core/run_info.h"
#include "drumlab/thermography/formats.h"
#include "drumlab/thermography/import.h"

namespace drumlab::cli {

namespace {

namespace th = drumlab::thermography;

struct ImportArgs {
  std::vector<std::string> inputs;
  std::vector<std::string> rois;
  std::string out_dir;
  std::optional<double> emissivity, reflected_K, atmosphere_K, window_K, window_transmission, window_reflectance,
      distance_m, humidity;
  std::string model = "flir";
  std::string time_source = "auto";
  double frame_rate_hz = 0.0;
  double file_name_time_unit_s = 1.0;
  double tlinear_resolution_K = 0.01;
  bool csv_kelvin = false;
  std::optional<double> every_s;
  std::optional<double> sample_tolerance_s;
  std::string drum;
  std::string rotation = "ccw";
  bool roi_in_bed = false;
  bool repeats = false;
  std::string unit = "K";
  std::string condition;
  double rpm = 0.0;
  int particles = 0;
  std::string curves_csv;
  int threads = 0;
};

std::optional<double> ToFraction(std::optional<double> h) {
  if (h && *h > 1.0) return *h / 100.0;  // given in percent
  return h;
}

// Median spacing of frame times (for the default sampling tolerance).
double MedianSpacing(const std::vector<th::FrameResult>& f) {
  std::vector<double> d;
  for (std::size_t i = 1; i < f.size(); ++i) d.push_back(f[i].time_s - f[i - 1].time_s);
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

int RunImport(const ImportArgs& a) {
  th::ImportOptions o;
  for (const auto& r : a.rois) o.rois.push_back(th::Roi::Parse(r));
  o.conversion.model = th::ParseObjectModel(a.model);
  th::ObjectOverrides& ov = o.conversion.overrides;
  ov.emissivity = a.emissivity;
  ov.reflected_K = a.reflected_K;
  ov.atmosphere_K = a.atmosphere_K;
  ov.window_K = a.window_K;
  ov.window_transmission = a.window_transmission;
  ov.window_reflectance = a.window_reflectance;
  ov.distance_m = a.distance_m;
  ov.relative_humidity = ToFraction(a.humidity);
  o.sequence.time_source = th::ParseTimeSource(a.time_source);
  o.sequence.frame_rate_hz = a.frame_rate_hz;
  o.sequence.file_name_time_unit_s = a.file_name_time_unit_s;
  o.sequence.read.tlinear_kelvin_per_count = a.tlinear_resolution_K;
  o.sequence.read.csv_celsius = !a.csv_kelvin;
  if (!a.drum.empty()) o.drum = th::ParseDrumCircle(a.drum);
  o.bed.rotation = th::ParseRotationSense(a.rotation);
  o.roi_within_bed = a.roi_in_bed;
  o.threads = a.threads;
  if (auto why = o.Validate(); !why.empty()) throw UsageError(why);
  // Every number is checked before the first output is written.
  if (a.every_s && !(*a.every_s > 0 && std::isfinite(*a.every_s)))
    throw UsageError(fmt::format("--every-s must be a finite number of seconds > 0, got {}", *a.every_s));
  if (a.sample_tolerance_s && !(*a.sample_tolerance_s >= 0 && std::isfinite(*a.sample_tolerance_s)))
    throw UsageError(fmt::format("--sample-tolerance-s must be a finite number of seconds >= 0, got {}",
                                 *a.sample_tolerance_s));
  if (!(a.rpm >= 0 && std::isfinite(a.rpm))) throw UsageError(fmt::format("--rpm must be >= 0, got {}", a.rpm));
  if (a.particles < 0) throw UsageError(fmt::format("--particles must be >= 0, got {}", a.particles));
  if (const std::string why = ConditionNameProblem(a.condition); !a.condition.empty() && !why.empty())
    throw UsageError("--condition: " + why);
  const th::CsvTemperatureUnit unit = th::ParseCsvTemperatureUnit(a.unit);
  if (a.out_dir.empty()) throw UsageError("--out DIR is required");
  const std::filesystem::path out(a.out_dir);
  const FolderLock lock(out);
  const FolderLog log(out);

  // One recording of all inputs, or one recording per input (repeats of one condition).
  std::vector<std::vector<std::filesystem::path>> recordings;
  if (a.repeats) {
    for (const auto& in : a.inputs) recordings.push_back({in});
  } else {
    recordings.emplace_back(a.inputs.begin(), a.inputs.end());
  }
  std::string condition = a.condition;
  if (condition.empty()) condition = (a.rpm > 0 && a.particles > 0) ? ConditionName(a.rpm, a.particles) : "import";

  nlohmann::json summary;
  summary["run"] = RunMetadata();
  summary["command"] = "import";
  summary["condition"] = condition;
  // Every recording is imported and sampled, and the curve built, before the first file is
  // written: a bad repeat leaves no output of the earlier ones behind.
  struct Imported {
    std::filesystem::path dir;
    th::ImportSummary summary;
    std::vector<th::FrameResult> frames, picked;
  };
  std::vector<Imported> imported;
  for (std::size_t r = 0; r < recordings.size(); ++r) {
    Imported& m = imported.emplace_back();
    m.dir = a.repeats ? out / ("repeat_" + std::to_string(r)) : out;
    m.frames = th::ImportFiles(recordings[r], o, &m.summary);
    spdlog::info("import: {} frames from {} file(s) in {:.2f} s ({:.0f} frames/s)", m.summary.frames,
                 m.summary.files.size(), m.summary.elapsed_s, m.summary.frames_per_s);
    m.picked = m.frames;
    if (a.every_s) {
      const double tol = a.sample_tolerance_s ? *a.sample_tolerance_s : std::max(0.5 * MedianSpacing(m.frames), 1e-6);
      m.picked = th::SampleAtTimes(m.frames, th::EveryTimes(*a.every_s, m.frames.back().time_s), tol);
    }
  }
  std::optional<ExperimentCurve> curve;
  if (!a.curves_csv.empty() || a.repeats) {
    // Repeats may differ in length: keep the common sampling times.
    std::size_t n = imported.front().picked.size();
    for (const Imported& m : imported) n = std::min(n, m.picked.size());
    std::vector<std::vector<th::FrameResult>> sampled;
    for (const Imported& m : imported) sampled.emplace_back(m.picked.begin(), m.picked.begin() + n);
    curve = th::BuildCurve(sampled, condition, a.rpm, a.particles, 0, 1);
  }

  nlohmann::json outputs = nlohmann::json::array();
  nlohmann::json recs = nlohmann::json::array();
  for (const Imported& m : imported) {
    const std::filesystem::path& dir = m.dir;
    th::WriteRoiCsv(dir / "roi.csv", m.frames, 0, unit);
    outputs.push_back((dir / "roi.csv").string());
    for (std::size_t k = 1; k < o.rois.size(); ++k) {
      th::WriteRoiCsv(dir / ("roi_" + std::to_string(k) + ".csv"), m.frames, k, unit);
      outputs.push_back((dir / ("roi_" + std::to_string(k) + ".csv")).string());
    }
    if (o.drum) {
      th::WriteBedCsv(dir / "bed.csv", m.frames);
      outputs.push_back((dir / "bed.csv").string());
      th::WriteFlowCsv(dir / "flow.csv", m.frames);
      outputs.push_back((dir / "flow.csv").string());
      th::WriteFlowJson(dir / "flow.json", m.frames, o.bed.rotation);
      outputs.push_back((dir / "flow.json").string());
    }
    th::WriteImportHdf5(dir / "roi.h5", m.frames, o, m.summary);
    outputs.push_back((dir / "roi.h5").string());
    if (a.every_s) {
      th::WriteRoiCsv(dir / "samples.csv", m.picked, 0, unit);
      outputs.push_back((dir / "samples.csv").string());
    }
    nlohmann::json js = m.summary.ToJson(o);
    js["output_dir"] = dir.string();
    recs.push_back(js);
  }
  summary["recordings"] = recs;
  if (curve) {
    const std::filesystem::path path = a.curves_csv.empty() ? out / "curves.csv" : std::filesystem::path(a.curves_csv);
    WriteCurvesCsv(path, {*curve});
    outputs.push_back(path.string());
    summary["curve"] = {{"path", path.string()}, {"repeats", curve->repeats}, {"ddof", curve->ddof},
                        {"times", curve->time_s.size()}};
  }
  summary["outputs"] = outputs;
  summary["csv_temperature_unit"] = a.unit;
  WriteJsonAtomically(out / "summary.json", summary);
  return 0;
}

}  // namespace

void AddImport(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("import", "import FLIR recordings and extract ROI temperature curves");
  auto a = std::make_shared<ImportArgs>();
  app->add_option("inputs", a->inputs, drumlab::thermography::SupportedFormatsHelp() + " files, or folders")
      ->required()
      ->check(CLI::ExistingPath);
  app->add_option("--roi", a->rois, "ROI X,Y,W,H (column, row of the top-left pixel, 0-based) or poly:x,y;x,y;...")
      ->required();
  app->add_option("--out", a->out_dir, "output directory (roi.csv, roi.h5, summary.json)")->required();
  app->add_option("--emissivity", a->emissivity, "override the object emissivity (0.38 raw, 0.47 mesh-adjusted)");
  app->add_option("--reflected-K", a->reflected_K, "override the reflected apparent temperature [K]");
  app->add_option("--atmosphere-K", a->atmosphere_K, "override the atmospheric temperature [K]");
  app->add_option("--window-K", a->window_K, "override the external window (mesh) temperature [K]");
  app->add_option("--window-transmission", a->window_transmission, "override the window (mesh) transmission");
  app->add_option("--window-reflectance", a->window_reflectance, "window reflectance (default 0)");
  app->add_option("--distance-m", a->distance_m, "override the object distance [m]");
  app->add_option("--humidity", a->humidity, "override the relative humidity (fraction, or percent if > 1)");
  app->add_option("--model", a->model, "object-temperature equation: flir (default) or thermimage");
  app->add_option("--time-source", a->time_source, "auto, metadata, filename, framerate or interval");
  app->add_option("--frame-rate", a->frame_rate_hz, "frame rate [Hz] for --time-source framerate");
  app->add_option("--file-name-time-unit", a->file_name_time_unit_s, "seconds per unit of the number in file names");
  app->add_option("--tlinear-resolution", a->tlinear_resolution_K,
                  "kelvin per count of TIFF/PNG without drumlab metadata (0.01 or 0.1)");
  app->add_flag("--csv-kelvin", a->csv_kelvin, "CSV matrices are in kelvin (default degrees Celsius)");
  app->add_option("--every-s", a->every_s, "also sample the ROI at 0, N, 2N, ... seconds (samples.csv)");
  app->add_option("--sample-tolerance-s", a->sample_tolerance_s, "largest |frame time - sampling time| accepted");
  app->add_option("--drum", a->drum,
                  "drum circle CX,CY,R [px]: bed mask, free surface, angle of repose (bed.csv) and flow observables "
                  "(flow.csv, flow.json)");
  app->add_option("--rotation", a->rotation,
                  "which way the drum turns as the camera sees it (signs of the flow observables)")
      ->check(CLI::IsMember({"ccw", "cw"}))
      ->capture_default_str();
  app->add_flag("--roi-in-bed", a->roi_in_bed, "ROI statistics only over bed pixels");
  app->add_flag("--repeats", a->repeats, "each INPUT is one repeat recording of the same condition");
  app->add_option("--unit", a->unit, "temperatures in roi.csv and samples.csv: K (kelvin) or C (degrees Celsius)")
      ->check(CLI::IsMember({"K", "C"}))
      ->capture_default_str();
  app->add_option("--condition", a->condition, "condition name for the curves CSV");
  app->add_option("--rpm", a->rpm, "drum speed for the curves CSV");
  app->add_option("--particles", a->particles, "particle count for the curves CSV");
  app->add_option("--curves-csv", a->curves_csv, "write the temperature-rise curve (mean, std ddof=1, n) here");
  AddThreadsOption(*app, a->threads, "frames decoded in parallel (0 = all cores; results do not depend on it)");
  app->callback([&action, a] { action = [a] { return RunImport(*a); }; });
}

}  // namespace drumlab::cli
