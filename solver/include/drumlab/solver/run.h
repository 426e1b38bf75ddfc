// The drum run orchestrator behind `drumlab simulate`: mechanics (fill and settle, or restart),
// then mechanics only, or thermal in direct, replay or lumped mode, and the result files.
//
//   solver::RunOptions options;
//   options.config = solver::LoadSimulationConfig(doc);
//   options.out_dir = "runs/rpm55";
//   solver::RunSummary summary;
//   solver::Run(options, &summary);
//   std::cout << summary.BriefReport();
//
// Files in out_dir (layout in docs/thermal.md): summary.json, config.toml (effective config),
// results.h5 (/thermal/curve, /thermal/heat, /thermal/final, /thermal/window, /thermal/lumped),
// curve.csv (core/curves.h format), plus what the mechanics writes (timeseries.csv, snapshots).
#ifndef DRUMLAB_SOLVER_RUN_H_
#define DRUMLAB_SOLVER_RUN_H_

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "drumlab/solver/config.h"
#include "drumlab/solver/dem.h"
#include "drumlab/solver/thermal.h"

namespace drumlab::solver {

struct RunOptions {
  SimulationConfig config;
  std::filesystem::path out_dir;  // empty: nothing is written
  // Thermal-only run on a stored window (a results.h5 or a window file): no new mechanics.
  // Needs thermal.mode = replay or lumped.
  std::filesystem::path window_from;
  // Write the stored window into results.h5 (replay and lumped).
  bool store_window = true;

  // Returns false and a reason when the options cannot run (e.g. direct mode on a stored window,
  // a window longer than the run, a replay step that is not a whole number of samples).
  bool IsValid(std::string* why) const;
};

struct RunSummary {
  bool ran_mechanics = false;
  MechanicsSummary mechanics;
  bool thermal_enabled = false;
  std::string thermal_mode;  // "direct", "replay", "lumped", or "off"
  double lambda = 1.0;
  ThermalCurve curve;        // both linear parts; curve.MeanRise(lambda) is the result
  HeatTally heat;            // heat generated during the simulated mechanics at lambda = 1
  HeatTally window_heat;     // over the recorded window (replay/lumped)
  LumpedModel lumped;        // from the window (replay/lumped)
  double mean_temperature_rise_K = 0.0;  // at the end of run.duration_s, at lambda
  double measured_rise_K = 0.0;          // camera gain applied
  double temperature_std_K = 0.0;        // spread over particles at the end
  double temperature_min_K = 0.0, temperature_max_K = 0.0;
  double mechanics_wall_s = 0.0;
  double thermal_wall_s = 0.0;
  double total_wall_s = 0.0;
  std::filesystem::path out_dir;

  // summary.json content: the mechanics keys (issue 3) plus the thermal ones.
  nlohmann::json ToJson() const;
  std::string BriefReport() const;
};

// Runs everything; throws UsageError on invalid options, RuntimeFailure on a failed run (result
// files already written are kept).
void Run(const RunOptions& options, RunSummary* summary);

// heat_generated_J in the shape of dissipated_J: {mechanism: {partner: J}, "total": J}, at lambda.
nlohmann::json HeatJson(const HeatTally& tally, double lambda);

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_RUN_H_
