// Calibration: the variable-projection objective, and the durable screen + NLopt driver.
//
//   Problem problem = MakeProblem(job, &model, effects);
//   Options options = OptionsFromJob(job, out_dir);
//   Summary summary;
//   Calibrate(options, problem, &summary);
//   WriteResults(out_dir, problem, summary);   // summary.json + calibration.h5
#ifndef DRUMLAB_CALIBRATION_CALIBRATE_H_
#define DRUMLAB_CALIBRATION_CALIBRATE_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/forward_model.h"
#include "drumlab/calibration/job.h"
#include "drumlab/calibration/statistics.h"
#include "drumlab/core/record.h"
#include "drumlab/core/run_info.h"

namespace drumlab::calibration {

// One evaluation of the objective, as logged (one JSON line) and cached.
struct EvaluationRecord {
  std::uint64_t hash = 0;  // of the mechanical parameters
  std::vector<double> x;   // fitted parameters, job order
  bool ok = false;
  std::string error;       // why the simulation failed (ok = false)
  double objective = 0.0;  // failure_penalty when !ok
  std::vector<double> lambda;
  std::vector<double> chi2_per_condition;
  std::vector<double> rmse_per_condition;
  double chi2_observables = 0.0;
  double wall_s = 0.0;
  std::string phase;  // "screen", "local<k>", "global", "jacobian"
  std::int64_t sequence = 0;  // order of completion in the log

  nlohmann::json ToJson() const;
  static EvaluationRecord FromJson(const nlohmann::json& j);
};

struct Problem {
  std::vector<ConditionData> data;
  std::vector<FittedParameter> parameters;
  LambdaOptions lambda;
  double observable_weight = 1.0;
  bool curves_inform_mechanics = true;  // TargetsSpec::curves_inform_mechanics
  solver::EffectsConfig effects;  // the model's effects (the baseline: all off)
  ForwardModel* model = nullptr;
  std::uint64_t fingerprint = 0;  // identifies the job in the log header: a hash of the parts below
  // What the fingerprint covers, part by part (named in the error when a log does not match).
  std::map<std::string, std::uint64_t> fingerprint_parts;

  MechanicalParameters Theta(const std::vector<double>& x) const;
  std::vector<std::string> ConditionNames() const;
};

// Runs one point on every condition (in parallel with `threads` > 1) and projects λ out.
// Never throws for a failing simulation: the record has ok = false and the penalty objective.
EvaluationRecord EvaluatePoint(const Problem& problem, const std::vector<double>& x, int threads,
                               double failure_penalty);

// One (point, condition) task of a batch: the model's response, or why it failed.
struct TaskOutcome {
  bool ok = false;
  ConditionResponse response;
  std::string error;
  // The drum run failed for these inputs (SimulationFailure: a blow-up), so the failure belongs
  // to them and may be stored as their result; any other failure (I/O, a worker's fault) may not.
  bool simulation_failure = false;
  double wall_s = 0.0;
};

// Evaluates batches of points on every condition; the MPI farm implements it across ranks.
class BatchRunner {
 public:
  virtual ~BatchRunner() = default;
  // Every condition of every point, each on its own: outcomes[point][condition].
  virtual std::vector<std::vector<TaskOutcome>> RunTasks(const Problem& problem,
                                                         const std::vector<std::vector<double>>& points) = 0;
  virtual int Slots() const = 0;  // how many tasks it evaluates at once
  // RunTasks with λ projected out per point (a point fails when any of its conditions does).
  // `responses` (may be null) receives each point's model responses (empty for a failed one).
  std::vector<EvaluationRecord> Run(const Problem& problem, const std::vector<std::vector<double>>& points,
                                    double failure_penalty, std::vector<std::vector<ConditionResponse>>* responses);
};

struct Options {
  std::string algorithm = "BOBYQA";
  std::string local_algorithm = "BOBYQA";
  int screen_points = 16;
  int local_starts = 2;
  int max_evaluations = 200;
  double xtol_rel = 1e-3;
  double ftol_rel = 1e-6;
  double initial_step = 0.25;
  std::uint64_t seed = 1;
  int threads = 2;
  double failure_penalty = 1e12;
  bool uncertainty = true;
  double uncertainty_step = 0.02;
  // Durable log (JSON lines). Empty = in memory only.
  std::filesystem::path log_path;
  // Stops the job after this many new evaluations, as a kill would (0 = no limit). Tests only.
  int stop_after_new_evaluations = 0;
  // Farms evaluations out (MPI); null = OpenMP threads in this process.
  BatchRunner* runner = nullptr;

  // Empty string or the reason the options cannot be used.
  std::string Validate(const Problem& problem) const;
};

struct ParameterUncertainty {
  std::vector<std::string> names;  // mechanical parameters, then lambda (or lambda_<condition>)
  std::vector<double> value;
  std::vector<double> std;           // the larger of std_jacobian and std_profile
  std::vector<double> std_scaled;    // std times sqrt(max(1, χ²/dof))
  std::vector<double> std_jacobian;  // local: (JᵀJ)⁻¹ at the best point, from the measured std
  std::vector<double> std_profile;   // ProfileFromEvaluations; λ by the delta method through it
  // Per λ (after the mechanical parameters in `names`): the model windows' sampling error in λ
  // that std_profile holds, the larger of the best point's own (model_gain_variance) and
  // lambda_scatter, the residual std of λ*(θ) about a quadratic over the surface's evaluations.
  std::vector<double> lambda_window_std;
  std::vector<double> lambda_scatter;
  std::vector<std::vector<double>> correlation;          // Jacobian, all names
  std::vector<std::vector<double>> profile_correlation;  // response surface, mechanical parameters
  int profile_points = 0;  // evaluations the response surface was fitted to (0: too few)
  bool profile_flat = false;
  bool valid = false;
};

// calibration/summary.json, a record (core/record.h): written by WriteResults, read through the
// same description by `drumlab diagnose --calibration`, the report and `drumlab reproduce`.
struct ConditionFit {
  double chi2 = 0.0;    // temperature points of the best fit
  double rmse_K = 0.0;
  int points = 0;
  template <class V>
  void Visit(V& v) {
    v.Field("chi2", chi2);
    v.Field("rmse_K", rmse_K);
    v.Field("points", points);
  }
  bool operator==(const ConditionFit&) const = default;
};
struct ParameterStd {  // one row of ParameterUncertainty
  double value = 0.0, std = 0.0, std_scaled = 0.0, std_jacobian = 0.0, std_profile = 0.0;
  // λ rows: ParameterUncertainty::lambda_window_std and lambda_scatter (0 for the others).
  double window_std = 0.0, scatter = 0.0;
  template <class V>
  void Visit(V& v) {
    v.Field("value", value);
    v.Field("std", std);
    v.Field("std_scaled", std_scaled);
    v.Field("std_jacobian", std_jacobian);
    v.Field("std_profile", std_profile);
    v.Optional("window_std", window_std);  // absent in files written before 2026-12-22
    v.Optional("scatter", scatter);
  }
  bool operator==(const ParameterStd&) const = default;
};
struct Correlation {
  std::vector<std::string> names;
  std::vector<std::vector<double>> matrix;
  template <class V>
  void Visit(V& v) {
    v.Field("names", names);
    v.Field("matrix", matrix);
  }
  bool operator==(const Correlation&) const = default;
};
struct ProfileSurface {  // ParameterUncertainty's response surface
  int points = 0;
  bool flat = false;
  std::vector<std::vector<double>> correlation;
  template <class V>
  void Visit(V& v) {
    v.Field("points", points);
    v.Field("flat", flat);
    v.Field("correlation", correlation);
  }
  bool operator==(const ProfileSurface&) const = default;
};
struct SummaryFile {
  std::string status;
  std::map<std::string, double> best;  // fitted parameter -> best value
  // The same point as drum config keys (a parameter of pair "both" sets two), as `--drum-set`
  // takes them; absent in files written before 2026-12-24.
  std::map<std::string, double> best_config;
  double objective = 0.0;
  int evaluations = 0, new_evaluations = 0, cached_evaluations = 0, failed_evaluations = 0;
  double wall_s = 0.0;
  std::string model;
  std::map<std::string, double> lambda;  // condition -> λ
  std::string lambda_mode;               // "shared", "per_condition", "fixed"
  std::map<std::string, ConditionFit> conditions;
  double chi2_temperature = 0.0, chi2_observables = 0.0;
  // Each flow observable at the best point: which of them pull the fit, and how hard; absent in
  // files written before 2026-12-24 (session 13).
  std::vector<ObservableFit> observables;
  std::map<std::string, ParameterStd> uncertainty;  // empty when not estimated
  bool uncertainty_valid = false;
  Correlation correlation;
  ProfileSurface profile;
  std::vector<std::string> warnings;
  RunInfo metadata;

  template <class V>
  void Visit(V& v) {
    v.Field("status", status);
    v.Field("best", best);
    v.Optional("best_config", best_config);
    v.Field("objective", objective);
    v.Field("evaluations", evaluations);
    v.Field("new_evaluations", new_evaluations);
    v.Field("cached_evaluations", cached_evaluations);
    v.Field("failed_evaluations", failed_evaluations);
    v.Field("wall_s", wall_s);
    v.Field("model", model);
    v.Field("lambda", lambda);
    v.Field("lambda_mode", lambda_mode);
    v.Field("conditions", conditions);
    v.Field("chi2_temperature", chi2_temperature);
    v.Field("chi2_observables", chi2_observables);
    v.Optional("observables", observables);
    v.Field("uncertainty", uncertainty);
    v.Field("uncertainty_valid", uncertainty_valid);
    v.Field("correlation", correlation);
    v.Field("profile", profile);
    v.Field("warnings", warnings);
    v.Field("metadata", metadata);
  }
  bool operator==(const SummaryFile&) const = default;

  // The fitted parameters of `job` in its order, from `best`; throws InputError naming `source`
  // and the parameter it lacks.
  std::vector<double> BestX(const std::vector<FittedParameter>& parameters, const std::string& source) const;
};

struct Summary {
  std::string status;  // "converged", "budget", "interrupted", "failed"
  std::vector<std::string> names;
  std::vector<double> best_x;
  double objective = 0.0;
  std::vector<double> lambda;  // per condition
  ProjectedFit best_fit;
  int evaluations = 0;         // distinct evaluations in the log (this run and earlier runs)
  int new_evaluations = 0;     // run by this invocation
  int cached_evaluations = 0;  // answered from the log
  int failed_evaluations = 0;
  double wall_s = 0.0;
  ParameterUncertainty uncertainty;
  std::vector<std::string> warnings;
  std::vector<EvaluationRecord> history;  // completion order
  std::string model;

  // What summary.json holds (metadata: this drumlab, now).
  SummaryFile ToFile(const Problem& problem) const;
};

Problem MakeProblem(const Job& job, ForwardModel* model, const solver::EffectsConfig& effects);
Options OptionsFromJob(const Job& job, const std::filesystem::path& out_dir);

// Screen (quasi-random, parallel) then NLopt from the best points, durable through the log.
// Throws UsageError for invalid options and RuntimeFailure when the log cannot be used.
void Calibrate(const Options& options, const Problem& problem, Summary* summary);

// OUT/summary.json (best, objective, evaluations, lambda, uncertainty, warnings) and
// OUT/calibration.h5 (best point, history, correlations).
void WriteResults(const std::filesystem::path& out_dir, const Problem& problem, const Summary& summary);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_CALIBRATE_H_
