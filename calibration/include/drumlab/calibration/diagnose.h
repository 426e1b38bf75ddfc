// Sim-to-real gap diagnosis (issue 7): where the calibrated baseline misses the data, which
// unmodelled effect explains it, and how far the gap shrinks when that effect is added.
//
// Everything runs on the stored mechanics of one θ: the forward model is asked for the λ-free
// response with different EffectsConfig, never for a new drum run per candidate.
//
//   DiagnosisProblem problem{data, theta, baseline_effects, &model, lambda_bounds};
//   DiagnosisOptions options = DiagnosisOptionsFromJob(job);
//   DiagnosisSummary summary;
//   Diagnose(options, problem, &summary);
//   WriteJsonAtomically(out / "diagnosis.json", summary.ToJson());
#ifndef DRUMLAB_CALIBRATION_DIAGNOSE_H_
#define DRUMLAB_CALIBRATION_DIAGNOSE_H_

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/forward_model.h"
#include "drumlab/calibration/job.h"

namespace drumlab::calibration {

// The candidate effects and their fitted parameters (keys under effects.<name>).
//   convection     h_W_m2K                         (fixed h on the exposed surface), or
//                  exposed_fraction                (Ranz-Marshall h from each particle's speed)
//   wall_heating   heat_capacity_J_K, loss_W_K     (walls as a lumped capacity)
//   radiation      emissivity                      (linearised exchange with the surroundings)
//   ambient_drift  K_per_h                         (room warming)
//   camera_gain    factor                          (indistinguishable from λ: reported, never a verdict)
const std::vector<std::string>& CandidateEffects();

struct DiagnosisOptions {
  std::vector<std::string> candidates = CandidateEffects();
  bool pairs = true;
  int max_evaluations_per_fit = 300;
  double min_delta_aicc = 10.0;
  double min_holdout_gain = 0.3;
  int threads = 2;
  std::string Validate() const;
};
DiagnosisOptions DiagnosisOptionsFromJob(const Job& job);

struct DiagnosisProblem {
  std::vector<ConditionData> data;
  MechanicalParameters theta;      // the calibrated mechanics (stored)
  solver::EffectsConfig baseline;  // the calibrated model's effects (usually all off)
  ForwardModel* model = nullptr;
  double lambda_lower = 0.0;
  double lambda_upper = 1.0;
};

struct FittedEffectParameter {
  std::string key;  // e.g. "convection.h_W_m2K"
  double value = 0.0;
  double std = 0.0;  // from the Jacobian of the weighted residuals (λ included); ∞ when not identifiable
  bool log_scale = false;  // fitted in ln(value): the interval is value·exp(±std_ln), std = value·std_ln
  double std_ln = 0.0;
  // Profile-likelihood 2σ interval (Δχ² = 4 with the other parameters and λ refitted): holds at a
  // bound and along curved valleys where the Jacobian σ does not; a search bound when open.
  double lower_2sigma = 0.0, upper_2sigma = 0.0;
  double lower = 0.0, upper = 0.0;  // search range
};

struct CandidateResult {
  std::string effect;  // "convection" or "convection+wall_heating"
  // The form convection was fitted in, the better of "fixed" (h, key convection.h_W_m2K) and
  // "ranz_marshall" (h from each particle's speed, key convection.exposed_fraction); empty when
  // the candidate has no convection.
  std::string convection_model;
  std::vector<FittedEffectParameter> params;
  double lambda = 0.0;     // shared λ refitted with the effect
  double lambda_std = 0.0;
  std::vector<double> lambda_per_condition;  // per-condition λ with the effect's parameters
  double lambda_cv = 0.0;                    // their coefficient of variation
  double chi2 = 0.0;
  std::vector<double> chi2_per_condition;
  std::vector<double> rmse_per_condition;
  double rmse_K = 0.0;
  double aicc = 0.0;
  double delta_aicc = 0.0;  // AICc - AICc(baseline): negative = better than the baseline
  double akaike_weight = 0.0;
  double holdout_rmse_K = 0.0;  // leave one condition out
  std::vector<double> holdout_rmse_per_condition;
  double holdout_chi2 = 0.0;  // whitened χ² of the held-out predictions
  // The part of χ² in the smooth time shapes τ, τ², τ³ of each condition (m = 3 per condition):
  // where a systematic gap lies, with a noise floor that scatters by √(2m) instead of √(2n).
  double smooth_chi2 = 0.0;
  double holdout_smooth_chi2 = 0.0;
  // Gap = √max(0, smooth χ² − floor) in units of σ, floor m − k fitted (m held out); shrink = the
  // share of the baseline's gap removed.
  double gap_sigma = 0.0;
  double holdout_gap_sigma = 0.0;
  double shrink_percent = 0.0;
  double rmse_shrink_percent = 0.0;     // plain RMSE reduction vs the baseline
  double holdout_shrink_percent = 0.0;  // held-out gap removed
  bool plausible = true;        // every parameter's 2σ interval reaches its physical range
  bool point_plausible = true;  // ... and every point estimate lies inside it
  bool identifiable = true;  // false for camera_gain (absorbed by λ)
  std::vector<std::string> flags;
  int evaluations = 0;
};

struct ConditionWhere {
  std::string condition;
  std::string signature;  // "early_slope", "curvature_asymptote", "late_drift", "consistent"
  double chi2 = 0.0;
  int points = 0;
  double chi2_p_value = 1.0;
  double z_source = 0.0, z_curvature = 0.0;  // significance of the two residual templates
  double worst_window_start_s = 0.0, worst_window_end_s = 0.0;
  double worst_window_rms_sigma = 0.0;  // RMS of residual/σ in the worst window
};

struct SparseTerm {
  std::string term;
  std::string effect;
  double coefficient = 0.0;
  double std = 0.0;
  bool active = false;
};

struct DiagnosisSummary {
  std::vector<std::string> conditions;
  CandidateResult baseline;  // the model as calibrated, shared λ
  std::vector<double> baseline_lambda_per_condition;
  double baseline_lambda_cv = 0.0;
  std::vector<ConditionWhere> where;
  std::vector<CandidateResult> ranking;  // sorted by AICc
  std::string verdict;                   // effect, "a+b", or "none"
  std::string verdict_reason;
  std::vector<SparseTerm> sparse;
  std::string sparse_verdict;
  std::vector<std::string> notes;
  int evaluations = 0;
  double wall_s = 0.0;
  int points = 0;
  double noise_rms_K = 0.0;  // RMS σ of the mean curves: the RMSE a perfect model leaves

  nlohmann::json ToJson() const;
  // A short Markdown section for the report.
  std::string ToMarkdown() const;
};

void Diagnose(const DiagnosisOptions& options, const DiagnosisProblem& problem,
              DiagnosisSummary* summary);

// Sets effects.<key> ("convection.h_W_m2K", ...) and enables the effect; a convection key also
// sets the form it belongs to (h_W_m2K: fixed, exposed_fraction: ranz_marshall).
void SetEffectParameter(solver::EffectsConfig& effects, const std::string& key, double value);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_DIAGNOSE_H_
