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

namespace drumlab::calibration {

enum class LambdaMode { kShared, kPerCondition, kFixed };
LambdaMode ParseLambdaMode(const std::string& mode);

struct LambdaOptions {
  LambdaMode mode = LambdaMode::kShared;
  double fixed_value = 0.25;
  double lower = 0.0;
  double upper = 1.0;
};

// Whitened residual W r with WᵀW = Σ⁻¹, Σ = diag(white_sigma²) + gain_variance · y yᵀ +
// offset_variance · u uᵀ (y the measured rise, u = 1 after t = 0; ConditionData). With neither
// correlated part this is r/σ. χ² = |W r|².
std::vector<double> Whiten(const ConditionData& data, const std::vector<double>& r);

// Sets each condition's model_gain_variance from responses of the same conditions (the packing
// spread at one θ, held for the whole job so that the objective keeps one covariance; the
// diagnosis holds it for every candidate fit).
void HoldModelVariance(std::vector<ConditionData>& data, const std::vector<ConditionResponse>& responses);

// Generalised least-squares λ for y ≈ offset + λ·unit (covariance of Whiten), clamped to [lower, upper]
// (the objective is a parabola in λ, so clamping gives the constrained optimum exactly).
// All conditions passed are pooled into one λ (call once per condition for per-condition λ).
double OptimalLambda(const std::vector<const ConditionData*>& data,
                     const std::vector<const ConditionResponse*>& responses, double lower,
                     double upper);

// Whitened residual of a measured flow observable, (measured − model) / √(σ_measured² + σ_model²):
// σ_model is the model's own sampling error (ConditionResponse::observable_std; a DEM window's
// mean is one random realisation). Throws RuntimeFailure when the model does not give it.
double ObservableResidual(const Observable& measured, const ConditionResponse& model, const std::string& condition);

// The objective at one θ with λ projected out.
struct ProjectedFit {
  std::vector<double> lambda;              // per condition (equal entries when shared)
  std::vector<double> chi2_per_condition;  // temperature points only
  std::vector<double> rmse_per_condition;  // [K]
  std::vector<std::vector<double>> model_K;
  std::vector<std::vector<double>> residual_K;  // measured - model
  double chi2_temperature = 0.0;
  double chi2_observables = 0.0;
  double objective = 0.0;  // chi2_temperature + observable_weight * chi2_observables
  int points = 0;          // temperature points
};
ProjectedFit ProjectLambda(const std::vector<ConditionData>& data,
                           const std::vector<ConditionResponse>& responses,
                           const LambdaOptions& lambda, double observable_weight = 1.0);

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

// Evaluates batches of points on every condition; the MPI farm implements it across ranks.
class BatchRunner {
 public:
  virtual ~BatchRunner() = default;
  // `responses` (may be null) receives each point's model responses (empty for a failed one).
  virtual std::vector<EvaluationRecord> Run(const Problem& problem,
                                            const std::vector<std::vector<double>>& points,
                                            double failure_penalty,
                                            std::vector<std::vector<ConditionResponse>>* responses) = 0;
  virtual int Slots() const = 0;  // how many points it evaluates at once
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
  std::vector<std::vector<double>> correlation;          // Jacobian, all names
  std::vector<std::vector<double>> profile_correlation;  // response surface, mechanical parameters
  int profile_points = 0;  // evaluations the response surface was fitted to (0: too few)
  bool profile_flat = false;
  bool valid = false;
};

// An uncertainty of the mechanical parameters that does not assume the objective is linear at
// the best point (along a noisy, nearly degenerate valley the Jacobian's is optimistic), from
// the evaluations already logged — no extra model runs:
//  - a quadratic response surface of the objective (a χ²) fitted to the evaluations within
//    Δχ² ≤ 25 of the best (5σ of one parameter; 100, 400, all of them when the noise there hides
//    the curvature); its Hessian H gives cov = 2 H⁻¹ (Δχ² = 1 at 1σ). Each
//    principal curvature is lowered by its regression standard error (a curvature the noise of the
//    evaluations cannot confirm is no curvature); a direction whose σ would exceed the box's own
//    (range/√12) is flat: the targets do not constrain it;
//  - the distance from the best point to the surface's minimum (where the noise put the best
//    point), added in quadrature;
//  - never less than the likelihood-ratio set: the farthest evaluation within Δχ² ≤ 1 of the best.
struct ProfileEstimate {
  std::vector<double> std;                      // per mechanical parameter, job units
  std::vector<std::vector<double>> covariance;  // job units
  std::vector<double> likelihood_ratio_half_width;
  std::vector<std::vector<double>> lambda_gradient;  // dλ_c/dx_i over the surface's points
  std::vector<double> flat_direction;                // unit vector in range-normalised coordinates
  bool flat = false;
  int points = 0;  // 0 = too few evaluations near the best for a surface (std: the likelihood-ratio set)
};
ProfileEstimate ProfileFromEvaluations(const std::vector<FittedParameter>& parameters,
                                       const std::vector<EvaluationRecord>& evaluations,
                                       const std::vector<double>& best_x, double best_objective);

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

  nlohmann::json ToJson(const Problem& problem) const;
};

Problem MakeProblem(const Job& job, ForwardModel* model, const solver::EffectsConfig& effects);
Options OptionsFromJob(const Job& job, const std::filesystem::path& out_dir);

// Screen (quasi-random, parallel) then NLopt from the best points, durable through the log.
// Throws UsageError for invalid options and RuntimeFailure when the log cannot be used.
void Calibrate(const Options& options, const Problem& problem, Summary* summary);

// OUT/summary.json (best, objective, evaluations, lambda, uncertainty, warnings) and
// OUT/calibration.h5 (best point, history, correlations).
void WriteResults(const std::filesystem::path& out_dir, const Problem& problem, const Summary& summary);

// Halton points in [0,1)^dims with a seeded Cranley–Patterson rotation.
std::vector<std::vector<double>> HaltonDesign(int points, int dims, std::uint64_t seed);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_CALIBRATE_H_
