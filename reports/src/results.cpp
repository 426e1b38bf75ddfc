#include "drumlab/reports/results.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string_view>
#include <system_error>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/record.h"
#include "drumlab/h5/h5.h"
#include "drumlab/reports/emulator_file.h"

namespace fs = std::filesystem;

namespace drumlab::reports {

std::string CheckEmulatorFile(const EmulatorFile& file) {
  const EmulatorPosterior& p = file.posterior;
  const std::size_t n = p.names.size();
  if (n == 0) return "posterior.names: empty (no sampled quantity)";
  if (p.mean.size() != n || p.std.size() != n)
    return fmt::format("posterior: {} means and {} standard deviations for {} names", p.mean.size(), p.std.size(), n);
  if (p.quantiles.size() != n) return fmt::format("posterior.quantiles: {} rows for {} names", p.quantiles.size(), n);
  for (std::size_t i = 0; i < n; ++i)
    if (p.quantiles[i].size() != p.quantiles_percent.size())
      return fmt::format("posterior.quantiles[{}]: {} values for {} quantiles_percent", i, p.quantiles[i].size(),
                         p.quantiles_percent.size());
  for (std::size_t k = 0; k < p.chain.size(); ++k)
    if (p.chain[k].size() != n) return fmt::format("posterior.chain[{}]: {} values for {} names", k, p.chain[k].size(), n);
  return {};
}

std::string HeatSeriesName(int index) {
  return fmt::format("{}_{}", kHeatMechanisms[index / 2], kHeatPartners[index % 2]);
}

namespace {

// Reads a JSON file; on failure returns null and sets `error`.
nlohmann::json ReadJsonFile(const fs::path& path, std::string* error) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    *error = fmt::format("no file {}", path.string());
    return nullptr;
  }
  try {
    return ParseJson(ReadFile(path), path.string());
  } catch (const InputError& e) {
    *error = e.what();
  } catch (const std::exception& e) {
    *error = fmt::format("{}: {}", path.string(), e.what());
  }
  return nullptr;
}

// A result file read through its record; on failure empty and `error` says why (the file and the
// JSON path of what is wrong).
template <class T>
std::optional<T> ReadRecordFile(const fs::path& path, std::string* error) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    *error = fmt::format("no file {}", path.string());
    return std::nullopt;
  }
  try {
    return record::ReadJsonFile<T>(path);
  } catch (const std::exception& e) {
    *error = e.what();
  }
  return std::nullopt;
}

// Drum radius from a summary's config: a JSON object {"drum": {"inner_diameter_m": ...}} or the
// TOML text of the config.
double DrumRadiusFromConfig(const nlohmann::json& summary) {
  if (!summary.is_object() || !summary.contains("config")) return 0.0;
  const auto& config = summary["config"];
  if (config.is_object() && config.contains("drum") && config["drum"].is_object()) {
    const auto& drum = config["drum"];
    if (drum.contains("inner_diameter_m") && drum["inner_diameter_m"].is_number())
      return 0.5 * drum["inner_diameter_m"].get<double>();
  }
  if (config.is_string()) {
    // `inner_diameter_m = <number>` in the TOML text (no std::regex: GCC 12 warns inside it).
    const std::string text = config.get<std::string>();
    for (std::size_t pos = text.find("inner_diameter_m"); pos != std::string::npos;
         pos = text.find("inner_diameter_m", pos + 1)) {
      std::size_t k = pos + std::string_view("inner_diameter_m").size();
      while (k < text.size() && (text[k] == ' ' || text[k] == '\t')) ++k;
      if (k >= text.size() || text[k] != '=') continue;
      const char* start = text.c_str() + k + 1;
      char* end = nullptr;
      const double d = std::strtod(start, &end);
      if (end != start && d > 0.0 && std::isfinite(d)) return 0.5 * d;
    }
  }
  return 0.0;
}

// The layout `drumlab simulate` writes (solver/src/run.cpp, thermal_io.cpp; docs/reports.md):
//   /thermal/curve/{time_s, measured_rise_K, mean_rise_K}          bed-mean rise over drum time
//   /thermal/heat/{series_time_s [S], series_generated_J [S,3,2]}  heat per interval, HeatIndex order
//   /thermal/final/{position_m [N,3], radius_m [N], temperature_K [N]}, attribute position_time_s
void LoadCurve(const h5::File& file, SimulationResult* r) {
  if (!file.Exists("thermal/curve/time_s")) {
    r->curve_error = fmt::format("{}: no temperature curve (/thermal/curve/time_s)", file.file());
    return;
  }
  const h5::Group g = file.OpenGroup("thermal/curve");
  // The rise as the camera sees it (camera gain applied) is what is compared with measurements.
  const char* name = g.Exists("measured_rise_K") ? "measured_rise_K" : "mean_rise_K";
  if (!g.Exists(name)) {
    r->curve_error = fmt::format("{}: /thermal/curve has no measured_rise_K or mean_rise_K", file.file());
    return;
  }
  std::vector<double> time = g.ReadDoubles("time_s");
  std::vector<double> rise = g.ReadDoubles(name);
  if (time.size() != rise.size() || time.empty()) {
    r->curve_error = fmt::format("{}: /thermal/curve has {} times and {} values of {}", file.file(), time.size(),
                                 rise.size(), name);
    return;
  }
  r->time_s = std::move(time);
  r->mean_rise_K = std::move(rise);
  r->curve_dataset = fmt::format("/thermal/curve/{}", name);
}

void LoadHeat(const h5::File& file, SimulationResult* r) {
  if (!file.Exists("thermal/heat/series_time_s") || !file.Exists("thermal/heat/series_generated_J")) {
    r->heat_error = fmt::format("{}: no heat-generation time series (/thermal/heat/series_generated_J)", file.file());
    return;
  }
  const h5::Group g = file.OpenGroup("thermal/heat");
  std::vector<double> time = g.ReadDoubles("series_time_s");
  h5::Dims dims;
  const std::vector<double> series = g.ReadDoubles("series_generated_J", &dims);
  if (dims.size() != 3 || dims[0] != time.size() || dims[1] != 3 || dims[2] != 2) {
    r->heat_error = fmt::format("{}: /thermal/heat/series_generated_J must be [{}, 3, 2] (time, mechanism, partner)",
                                file.file(), time.size());
    return;
  }
  for (int s = 0; s < kHeatSeries; ++s) {
    auto& out = r->heat_J[static_cast<std::size_t>(s)];
    out.resize(time.size());
    for (std::size_t k = 0; k < time.size(); ++k) out[k] = series[k * kHeatSeries + static_cast<std::size_t>(s)];
  }
  r->heat_time_s = std::move(time);
}

void LoadParticles(const h5::File& file, SimulationResult* r) {
  if (!file.Exists("thermal/final/position_m")) {
    r->particles_error = fmt::format("{}: no final particle positions (/thermal/final/position_m)", file.file());
    return;
  }
  const h5::Group g = file.OpenGroup("thermal/final");
  h5::Dims dims;
  const std::vector<double> position = g.ReadDoubles("position_m", &dims);
  if (dims.size() != 2 || dims[1] != 3) {
    r->particles_error = fmt::format("{}: /thermal/final/position_m must be [N, 3]", file.file());
    return;
  }
  const std::size_t n = dims[0];
  if (!g.Exists("temperature_K")) {
    r->particles_error = fmt::format("{}: no final particle temperatures (/thermal/final/temperature_K)", file.file());
    return;
  }
  std::vector<double> temperature = g.ReadDoubles("temperature_K");
  std::vector<double> radius = g.Exists("radius_m") ? g.ReadDoubles("radius_m") : std::vector<double>();
  if (temperature.size() != n || radius.size() != n) {
    r->particles_error = fmt::format("{}: {} particle positions but {} temperatures and {} radii", file.file(), n,
                                     temperature.size(), radius.size());
    return;
  }
  if (g.HasAttribute("position_time_s")) r->snapshot_time_s = g.DoubleAttribute("position_time_s");
  r->x_m.resize(n);
  r->y_m.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    r->x_m[i] = position[3 * i];
    r->y_m[i] = position[3 * i + 1];
  }
  r->radius_m = std::move(radius);
  r->temperature_K = std::move(temperature);
}

// k of "emulator_round<k>.jsonl", or -1 for any other file name.
int EmulatorRound(const fs::path& path) {
  constexpr std::string_view kPrefix = "emulator_round";
  const std::string stem = path.stem().string();
  if (path.extension() != ".jsonl" || stem.rfind(kPrefix, 0) != 0 || stem.size() == kPrefix.size() ||
      stem.size() > kPrefix.size() + 6)
    return -1;
  int k = 0;
  for (char c : stem.substr(kPrefix.size())) {
    if (c < '0' || c > '9') return -1;
    k = 10 * k + (c - '0');
  }
  return k;
}

// The evaluations of a log, in sequence order; throws InputError for a damaged log.
std::vector<Evaluation> ReadEvaluations(const fs::path& path, calibration::EvaluationLogHeader* header,
                                        std::vector<int>* torn_lines) {
  calibration::EvaluationLog log = calibration::ReadEvaluationLog(path);
  if (log.header && header) *header = std::move(*log.header);
  if (torn_lines) *torn_lines = std::move(log.torn_lines);
  std::vector<Evaluation> evaluations;
  for (calibration::LoggedEvaluation& e : log.evaluations) evaluations.push_back(std::move(e.record));
  std::stable_sort(evaluations.begin(), evaluations.end(),
                   [](const Evaluation& a, const Evaluation& b) { return a.sequence < b.sequence; });
  return evaluations;
}

// The job's log: the first *.jsonl that is not a round's log of the emulator, else the last round's.
void LoadEvaluationLogs(const fs::path& cal, CalibrationResult* result, std::vector<fs::path>* inputs) {
  std::error_code ec;
  std::vector<fs::path> logs, rounds;
  if (fs::is_directory(cal, ec))
    for (const auto& entry : fs::directory_iterator(cal, ec))
      if (entry.is_regular_file() && entry.path().extension() == ".jsonl")
        (EmulatorRound(entry.path()) < 0 ? logs : rounds).push_back(entry.path());
  std::sort(logs.begin(), logs.end());
  std::sort(rounds.begin(), rounds.end(),
            [](const fs::path& a, const fs::path& b) { return EmulatorRound(a) < EmulatorRound(b); });
  if (logs.empty() && !rounds.empty()) logs.push_back(rounds.back());
  if (logs.empty()) {
    result->log_error = fmt::format("no evaluation log ({}/*.jsonl)", cal.string());
    return;
  }
  result->log_path = logs.front();
  try {
    result->evaluations = ReadEvaluations(logs.front(), &result->header, &result->torn_lines);
    inputs->push_back(logs.front());
    if (result->evaluations.empty()) result->log_error = fmt::format("{}: no evaluations", logs.front().string());
  } catch (const std::exception& e) {
    result->log_error = e.what();
  }
}

// calibration/emulator.json and the rounds' logs.
void LoadEmulator(const fs::path& cal, EmulatorResult* result, std::vector<fs::path>* inputs) {
  std::error_code ec;
  if (fs::is_directory(cal, ec))
    for (const auto& entry : fs::directory_iterator(cal, ec))
      if (const int k = EmulatorRound(entry.path()); k >= 0 && entry.is_regular_file())
        result->rounds.push_back({k, entry.path(), {}, {}});
  std::sort(result->rounds.begin(), result->rounds.end(),
            [](const EmulatorRoundLog& a, const EmulatorRoundLog& b) { return a.round < b.round; });
  for (EmulatorRoundLog& r : result->rounds) {
    try {
      r.evaluations = ReadEvaluations(r.path, nullptr, nullptr);
      // The last round's log may be the job's own log too (LoadEvaluationLogs), listed once.
      if (std::find(inputs->begin(), inputs->end(), r.path) == inputs->end()) inputs->push_back(r.path);
      if (r.evaluations.empty()) r.error = fmt::format("{}: no evaluations", r.path.string());
    } catch (const std::exception& e) {
      r.error = e.what();
    }
  }
  result->path = cal / "emulator.json";
  if (!fs::exists(result->path, ec) && result->rounds.empty()) return;  // no calibration on an emulator
  result->file = ReadRecordFile<EmulatorFile>(result->path, &result->error);
  if (!result->file) return;
  if (std::string problem = CheckEmulatorFile(*result->file); !problem.empty()) {
    result->error = fmt::format("{}: {}", result->path.string(), problem);
    result->file.reset();
    return;
  }
  inputs->push_back(result->path);
}

}  // namespace

void LoadSimulationResults(const fs::path& results_h5, SimulationResult* r) {
  std::error_code ec;
  if (!fs::exists(results_h5, ec)) {
    const std::string reason = fmt::format("no file {}", results_h5.string());
    r->curve_error = r->heat_error = r->particles_error = reason;
    return;
  }
  // Each part on its own, so one broken dataset does not hide the others.
  auto guarded = [&](auto&& load, std::string* error) {
    try {
      const h5::File file = h5::File::OpenReadOnly(results_h5);
      load(file, r);
    } catch (const std::exception& e) {
      *error = e.what();
    }
  };
  guarded(LoadCurve, &r->curve_error);
  guarded(LoadHeat, &r->heat_error);
  guarded(LoadParticles, &r->particles_error);
}

JobResults LoadJobResults(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw UsageError(fmt::format("{}: not a job directory", dir.string()));
  JobResults job;
  job.dir = dir;

  // Measured curves.
  const fs::path curves = dir / "curves.csv";
  if (!fs::exists(curves, ec)) {
    job.measured_error = fmt::format("no file {}", curves.string());
  } else {
    try {
      job.measured = ReadCurvesCsv(curves);
      job.inputs.push_back(curves);
      if (job.measured.empty()) job.measured_error = fmt::format("{}: no curves", curves.string());
    } catch (const std::exception& e) {
      job.measured_error = e.what();
    }
  }

  job.provenance = ReadRecordFile<DataProvenance>(dir / kProvenanceFile, &job.provenance_error);
  if (job.provenance) job.inputs.push_back(dir / kProvenanceFile);

  // Simulations.
  const fs::path sims = dir / "simulations";
  if (!fs::is_directory(sims, ec)) {
    job.simulations_error = fmt::format("no folder {}", sims.string());
  } else {
    for (const auto& entry : fs::directory_iterator(sims, ec)) {
      if (!entry.is_directory()) continue;
      SimulationResult r;
      r.condition = entry.path().filename().string();
      r.dir = entry.path();
      r.summary = ReadJsonFile(entry.path() / "summary.json", &r.summary_error);
      if (!r.summary.is_null()) {
        job.inputs.push_back(entry.path() / "summary.json");
        job.metadata.push_back({"simulations/" + r.condition, entry.path() / "summary.json", r.summary});
      }
      LoadSimulationResults(entry.path() / "results.h5", &r);
      if (r.has_curve() || r.has_heat() || r.has_particles()) job.inputs.push_back(entry.path() / "results.h5");
      if (r.drum_radius_m <= 0.0) r.drum_radius_m = DrumRadiusFromConfig(r.summary);
      job.simulations.push_back(std::move(r));
    }
    std::sort(job.simulations.begin(), job.simulations.end(),
              [](const SimulationResult& a, const SimulationResult& b) { return a.condition < b.condition; });
    if (job.simulations.empty()) job.simulations_error = fmt::format("{}: no simulation folders", sims.string());
  }

  // Calibration.
  const fs::path cal = dir / "calibration";
  job.calibration.summary = ReadRecordFile<calibration::SummaryFile>(cal / "summary.json", &job.calibration.summary_error);
  if (job.calibration.summary) {
    job.inputs.push_back(cal / "summary.json");
    job.metadata.push_back({"calibration", cal / "summary.json", record::ToJson(*job.calibration.summary)});
  }
  LoadEvaluationLogs(cal, &job.calibration, &job.inputs);
  LoadEmulator(cal, &job.calibration.emulator, &job.inputs);

  // Diagnosis.
  const fs::path diag = dir / "diagnosis" / "diagnosis.json";
  job.diagnosis.file = ReadRecordFile<diagnosis::DiagnosisFile>(diag, &job.diagnosis.error);
  if (job.diagnosis.file) job.inputs.push_back(diag);
  std::string ignored;
  const nlohmann::json diag_summary = ReadJsonFile(dir / "diagnosis" / "summary.json", &ignored);
  if (!diag_summary.is_null()) job.metadata.push_back({"diagnosis", dir / "diagnosis" / "summary.json", diag_summary});
  const nlohmann::json job_summary = ReadJsonFile(dir / "summary.json", &ignored);
  if (!job_summary.is_null()) job.metadata.push_back({"job", dir / "summary.json", job_summary});
  return job;
}

}  // namespace drumlab::reports
