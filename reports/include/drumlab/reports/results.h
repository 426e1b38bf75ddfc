// The stored results of one job directory, as the report reads them. Every part is optional: a
// part that is missing or unreadable keeps an empty value and a reason ("no such file ...",
// "file:line: ..."), so the report shows "not available: <reason>" instead of failing or making
// a number up. Nothing here runs a simulation.
//
// Layout of a job directory (docs/reports.md has the full description):
//   curves.csv                               measured curves (core/curves.h)
//   provenance.json                          where they came from (core/provenance.h)
//   simulations/<condition>/summary.json     `drumlab simulate` summary (config, version, wall time)
//   simulations/<condition>/results.h5       temperature curve, heat per mechanism, final particles
//   calibration/summary.json                 `drumlab calibrate` summary (calibration::SummaryFile)
//   calibration/*.jsonl                      evaluation log (one JSON object per line)
//   calibration/emulator.json                a calibration on an emulator (emulator_file.h), with
//   calibration/emulator_round<k>.jsonl      the evaluation log of each round's fit on the emulator
//   diagnosis/diagnosis.json                 `drumlab diagnose` result (diagnosis::DiagnosisFile)
#ifndef DRUMLAB_REPORTS_RESULTS_H_
#define DRUMLAB_REPORTS_RESULTS_H_

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/evaluation_log.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/provenance.h"
#include "drumlab/diagnosis/diagnose.h"
#include "drumlab/reports/emulator_file.h"

namespace drumlab::reports {

// Heat series order: mechanism-major, the same as solver::HeatIndex(m, p) = m * 2 + p.
inline constexpr int kHeatSeries = 6;
inline constexpr const char* kHeatMechanisms[3] = {"sliding", "rolling", "viscous"};
inline constexpr const char* kHeatPartners[2] = {"particle_particle", "particle_wall"};
// "sliding_particle_particle", ...
std::string HeatSeriesName(int index);

struct SimulationResult {
  std::string condition;  // the folder name under simulations/
  std::filesystem::path dir;

  nlohmann::json summary;     // summary.json as stored; null when unreadable
  std::string summary_error;  // why it is null

  // Bed-mean temperature rise over drum time, as the camera sees it (measured_rise_K: camera
  // gain applied) or, in files without it, the true mean rise.
  std::vector<double> time_s;
  std::vector<double> mean_rise_K;
  std::string curve_dataset;  // which HDF5 dataset it came from
  std::string curve_error;

  // Heat generated per mechanism and partner during each sampling interval ending at
  // heat_time_s[k] [J], at the run's lambda.
  std::vector<double> heat_time_s;
  std::array<std::vector<double>, kHeatSeries> heat_J;
  std::string heat_error;

  // Final particle state (drum frame, axis along z).
  std::vector<double> x_m, y_m, radius_m, temperature_K;
  double snapshot_time_s = 0.0;
  double drum_radius_m = 0.0;  // 0 = unknown
  std::string particles_error;

  bool has_curve() const { return !time_s.empty(); }
  bool has_heat() const { return !heat_time_s.empty(); }
  bool has_particles() const { return !x_m.empty(); }
};

// One evaluation of the calibration's log (calibration/evaluation_log.h reads it).
using Evaluation = calibration::EvaluationRecord;

// The evaluation log of one round of the fit on the emulator.
struct EmulatorRoundLog {
  int round = 0;  // k of emulator_round<k>.jsonl
  std::filesystem::path path;
  std::vector<Evaluation> evaluations;  // sequence order
  std::string error;                    // why the log could not be read
};

// A calibration on an emulator. Nothing of it is expected (and the report shows nothing) when
// the calibration folder holds neither emulator.json nor a round's log.
struct EmulatorResult {
  std::filesystem::path path;           // calibration/emulator.json
  std::optional<EmulatorFile> file;     // empty when missing or unreadable
  std::string error;                    // why it is empty
  std::vector<EmulatorRoundLog> rounds;  // by round
  bool expected() const { return file.has_value() || !error.empty(); }
};

struct CalibrationResult {
  // calibration/summary.json, read through its record; empty when missing or unreadable.
  std::optional<calibration::SummaryFile> summary;
  std::string summary_error;
  // The job's evaluation log: evaluations.jsonl (any *.jsonl but a round's log of the emulator),
  // else the last round's log of a calibration on an emulator (the round summary.json describes).
  std::filesystem::path log_path;
  calibration::EvaluationLogHeader header;  // names the columns of Evaluation::x and ::lambda
  std::vector<Evaluation> evaluations;      // completion order
  std::vector<int> torn_lines;              // lines of the log cut short by a kill, skipped
  std::string log_error;
  EmulatorResult emulator;
};

struct DiagnosisResult {
  // diagnosis/diagnosis.json, read through its record; empty when missing or unreadable.
  std::optional<diagnosis::DiagnosisFile> file;
  std::string error;
};

// A summary.json found anywhere in the job, for the run-metadata section.
struct MetadataSource {
  std::string label;  // "simulations/rpm15_n800", "calibration", "diagnosis", "job"
  std::filesystem::path path;
  nlohmann::json summary;
};

struct JobResults {
  std::filesystem::path dir;
  std::vector<ExperimentCurve> measured;
  std::string measured_error;
  std::optional<DataProvenance> provenance;  // provenance.json; empty when not recorded
  std::string provenance_error;
  std::vector<SimulationResult> simulations;  // sorted by condition
  std::string simulations_error;               // set when there is no simulations/ folder
  CalibrationResult calibration;
  DiagnosisResult diagnosis;
  std::vector<MetadataSource> metadata;
  std::vector<std::filesystem::path> inputs;  // files that were read
};

// Reads what exists under `dir`. Throws UsageError only when `dir` is not a directory; every
// other problem is recorded as a reason in the result.
JobResults LoadJobResults(const std::filesystem::path& dir);

// Reads one results.h5 into `result` (curve, heat series, particles), recording reasons for the
// parts that are missing. Never throws.
void LoadSimulationResults(const std::filesystem::path& results_h5, SimulationResult* result);

}  // namespace drumlab::reports

#endif  // DRUMLAB_REPORTS_RESULTS_H_
