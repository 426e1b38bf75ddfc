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
// curve.csv (core/curves.h format), plus what the mechanics writes (timeseries.csv, snapshots),
// and restart.h5 every run.restart_every_s of drum time (the state to continue from, `resume`).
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
  // Continue the run from out_dir/restart.h5 (CheckResume first): the outputs are cut back to the
  // restart point and continued, so they end as an uninterrupted run's (same thread count).
  // Without it a run removes a restart.h5 left in out_dir, so no later resume mixes two runs.
  bool resume = false;

  // Returns false and a reason when the options cannot run (e.g. direct mode on a stored window,
  // a window longer than the run, a replay step that is not a whole number of samples).
  bool IsValid(std::string* why) const;
};

// One packing of an ensemble (particles.packings): the numbers that differ between packings.
struct PackingResult {
  std::uint64_t seed = 0;
  std::string regime;
  double centre_of_mass_angle_deg = 0.0;
  double dynamic_angle_of_repose_deg = 0.0;
  double end_wall_weight_share = 0.0;   // of the settled bed
  double generated_power_W = 0.0;       // heat generated at lambda = 1 over the window (or the run)
  double mean_temperature_rise_K = 0.0; // at the end, at lambda
  std::vector<double> measured_rise_K;  // the curve, at the curve's times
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
  ThermalGeometry geometry;  // the particles' static data (the first packing's)
  // Particle positions at the end of the mechanics (the first packing of an ensemble).
  std::vector<Vec3> final_position_m;
  double final_position_time_s = 0.0;
  // Every packing (one entry for a single run). With particles.packings = K > 1 the fields above
  // are ensemble means (curve, heat, mechanics), the per-particle fields the first packing's.
  std::vector<PackingResult> packings;

  // summary.json content: the mechanics keys (issue 3) plus the thermal ones.
  nlohmann::json ToJson() const;
  std::string BriefReport() const;
};

// Runs everything; throws UsageError on invalid options, RuntimeFailure on a failed run (result
// files already written are kept). With particles.packings = K > 1 the K packings (seeds seed,
// seed + 1, ...) run one after the other, each with every thread, each into out_dir/packing_<k>
// as a complete single run; out_dir then holds the ensemble: mean curve with the spread over
// packings as curve.csv's std_K, summary.json with the mean and spread of each packing number.
void Run(const RunOptions& options, RunSummary* summary);

// Throws unless out_dir/restart.h5 can continue these options: InputError naming the file when
// it is missing or unreadable, UsageError naming the first differing config line or the thread
// counts. Reads only, so a refused resume leaves the folder as it was.
void CheckResume(const RunOptions& options);

// heat_generated_J in the shape of dissipated_J: {mechanism: {partner: J}, "total": J}, at lambda.
nlohmann::json HeatJson(const HeatTally& tally, double lambda);

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_RUN_H_
