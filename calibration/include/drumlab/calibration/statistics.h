// The statistics shared by the calibration and the gap diagnosis: the covariance of a measured mean
// curve (Whiten), λ in closed form (generalised least squares) and the objective with λ projected
// out. Everything is in terms of ConditionData (the measurement) and ConditionResponse (the model).
#ifndef DRUMLAB_CALIBRATION_STATISTICS_H_
#define DRUMLAB_CALIBRATION_STATISTICS_H_

#include <string>
#include <vector>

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

// Sets each condition's model_gain_variance from responses of the same conditions (the model's
// sampling error at one θ, held for the whole job so that the objective keeps one covariance; the
// diagnosis holds it for every candidate fit).
void HoldModelVariance(std::vector<ConditionData>& data, const std::vector<ConditionResponse>& responses);

// Generalised least-squares λ for y ≈ offset + λ·unit (covariance of Whiten), clamped to [lower, upper]
// (the objective is a parabola in λ, so clamping gives the constrained optimum exactly).
// All conditions passed are pooled into one λ (call once per condition for per-condition λ).
double OptimalLambda(const std::vector<const ConditionData*>& data,
                     const std::vector<const ConditionResponse*>& responses, double lower,
                     double upper);

// One flow observable of one condition at a fitted point: what the camera measured, what the
// model gives, their errors and the whitened residual z (ObservableResidual).
struct ObservableFit {
  std::string condition, name;
  double measured = 0.0, measured_std = 0.0, model = 0.0, model_std = 0.0, z = 0.0;
  template <class V>
  void Visit(V& v) {
    v.Field("condition", condition);
    v.Field("name", name);
    v.Field("measured", measured);
    v.Field("measured_std", measured_std);
    v.Field("model", model);
    v.Field("model_std", model_std);
    v.Field("z", z);
  }
  bool operator==(const ObservableFit&) const = default;
};

// Whitened residual of a measured flow observable, (measured − model) / √(σ_measured² + σ_model²):
// σ_model is the model's own sampling error (ConditionResponse::observable_std; a DEM window's
// mean is one random realisation). Throws RuntimeFailure when the model does not give it.
double ObservableResidual(const Observable& measured, const ConditionResponse& model, const std::string& condition);
// The same with the values it was formed from.
ObservableFit FitOfObservable(const Observable& measured, const ConditionResponse& model, const std::string& condition);

// The objective at one θ with λ projected out.
struct ProjectedFit {
  std::vector<double> lambda;              // per condition (equal entries when shared)
  std::vector<double> chi2_per_condition;  // temperature points only
  std::vector<double> rmse_per_condition;  // [K]
  std::vector<std::vector<double>> model_K;
  std::vector<std::vector<double>> residual_K;  // measured - model
  double chi2_temperature = 0.0;
  double chi2_observables = 0.0;
  std::vector<ObservableFit> observables;  // condition by condition, in the data's order
  // chi2_temperature (unless the curves do not inform the mechanics) + observable_weight * chi2_observables
  double objective = 0.0;
  int points = 0;          // temperature points
};
ProjectedFit ProjectLambda(const std::vector<ConditionData>& data,
                           const std::vector<ConditionResponse>& responses,
                           const LambdaOptions& lambda, double observable_weight = 1.0,
                           bool curves_inform_mechanics = true);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_STATISTICS_H_
