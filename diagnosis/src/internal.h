// Internal helpers shared by the diagnosis sources (not part of the public API). One file per
// job (docs/diagnosis.md): effect_catalogue.cpp, candidate_fit.cpp, uncertainty.cpp,
// signatures.cpp, verdict.cpp, output.cpp.
#ifndef DRUMLAB_DIAGNOSIS_SRC_INTERNAL_H_
#define DRUMLAB_DIAGNOSIS_SRC_INTERNAL_H_

#include <atomic>
#include <cstddef>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/forward_model.h"
#include "drumlab/calibration/job.h"
#include "drumlab/calibration/residual.h"
#include "drumlab/diagnosis/diagnose.h"

namespace drumlab::diagnosis {

using calibration::ConditionData;
using calibration::ConditionResponse;
using calibration::HoldModelVariance;
using calibration::OptimalLambda;
using calibration::RiseResidual;
using calibration::Whiten;

// ---- Effect catalogue (effect_catalogue.cpp) ---------------------------------------------------

// One fitted parameter of a candidate under its full key ("convection.h_W_m2K"): bounds of the
// search and the physically plausible range, as the effect's file gives them
// (solver::EffectParameter; the reasons for each range are there).
struct ParamSpec {
  std::string key;
  double lower, upper, start;
  bool log_scale;
  double plausible_lo, plausible_hi;
  double prior_value = 0.0, prior_std = 0.0;  // a ParameterPrior on it; std 0 = none
};

// The parameters of one effect in one of its forms (FormsOf). Throws UsageError for an unknown
// effect.
std::vector<ParamSpec> SpecsOf(const std::string& effect, const std::string& form);
// Sets the prior of every spec a prior names (by key).
void ApplyPriors(const std::vector<ParameterPrior>& priors, std::vector<ParamSpec>* specs);
// The forms of an effect ({"fixed", "ranz_marshall"} for convection), {""} when it has one.
std::vector<std::string> FormsOf(const std::string& effect);
// "convection+wall_heating" -> {"convection", "wall_heating"}.
std::vector<std::string> Split(const std::string& effect);
// The search coordinate z in [0, 1] and back (log-scaled parameters: z is linear in ln v).
double FromUnit(const ParamSpec& s, double z);
double ToUnit(const ParamSpec& s, double v);
// dv/dz of FromUnit: the Jacobian is taken in the search coordinate z, then mapped to v.
double UnitScale(const ParamSpec& s, double v);

// ---- Candidate fit (candidate_fit.cpp; ProfileInterval in uncertainty.cpp) -----------------------

// Bounded local minimisation of f(z) over the unit cube from z (updated to the optimum), with
// coordinate `fixed` held (-1: none); BOBYQA in 2+ free dimensions, subplex in one. Returns the
// best value seen.
double Polish(const std::function<double(const std::vector<double>&)>& f, std::vector<double>& z, int fixed,
              int budget, double step);

// The effects condition c of the problem sees (its ConditionReading).
solver::EffectsConfig EffectsOf(const DiagnosisProblem& problem, std::size_t c, const solver::EffectsConfig& effects);

class Fitter {
 public:
  Fitter(const DiagnosisProblem& problem, int max_evaluations)
      : problem_(problem), max_evaluations_(max_evaluations) {}

  struct Fit {
    std::vector<double> values;  // physical parameter values
    double lambda = 0.0;
    double chi2 = 1e300;
    int evaluations = 0;
  };

  // Responses of the conditions in `use` (all when empty) for parameters `values`.
  std::vector<ConditionResponse> Responses(const std::vector<ParamSpec>& specs, const std::vector<double>& values,
                                           const std::vector<int>& use) const;
  // The shared λ of the conditions in `use` and the whitened χ² it leaves (with the design's λ
  // observation, when it has one, as one more datum).
  std::pair<double, double> SharedLambdaChi2(const std::vector<ConditionResponse>& rs,
                                             const std::vector<int>& use) const;
  // The χ² of the data that are not rise curves: the specs' priors and the design's drift
  // observation, at parameters `values`.
  double PriorChi2(const std::vector<ParamSpec>& specs, const std::vector<double>& values) const;
  double Chi2(const std::vector<ParamSpec>& specs, const std::vector<double>& values, const std::vector<int>& use,
              double* lambda = nullptr) const;
  // Grid over the unit cube, then a bounded local polish from the best grid points.
  Fit Run(const std::vector<ParamSpec>& specs, const std::vector<int>& use) const;
  // Profile-likelihood interval of parameter `i` (uncertainty.cpp): {lower, upper} values.
  std::pair<double, double> ProfileInterval(const std::vector<ParamSpec>& specs, const Fit& at, int i,
                                            double delta) const;

  int evaluations() const { return evaluations_.load(); }

 private:
  const DiagnosisProblem& problem_;
  int max_evaluations_;
  mutable std::atomic<int> evaluations_{0};
};

std::vector<int> AllConditions(std::size_t n);
double Aicc(double chi2, int k, int n);
// GLS λ of one condition without bounds, and its σ (1/|W u| for the whitened unit response u).
std::pair<double, double> ConditionLambda(const ConditionData& d, const ConditionResponse& r);
// Whitened χ² with one unbounded λ per condition (ConditionLambda); the λ go to `lambdas` when given.
double Chi2WithConditionLambdas(const std::vector<ConditionData>& data, const std::vector<ConditionResponse>& rs,
                                std::vector<double>* lambdas = nullptr);
// Sample coefficient of variation (std with ddof = 1 over the mean); 0 for fewer than two values or mean <= 0.
double CoefficientOfVariation(const std::vector<double>& values);
// Full evaluation of one candidate (or the baseline when `effect` is empty): fit in the better
// convection form, per-condition statistics, uncertainty, plausibility flags, leave-one-out.
CandidateResult Evaluate(const DiagnosisProblem& problem, const Fitter& fitter, const std::string& effect,
                         int n_points);

// ---- Verdict and next measurement (verdict.cpp, next_measurement.cpp) ---------------------------

// The fitted curves of a candidate (its parameters and λ as fitted) at every condition of
// problem.data.
std::vector<std::vector<double>> FittedCurves(const DiagnosisProblem& problem, const CandidateResult& candidate);
// Whitened squared distance between two candidates' fitted curves over every reading.
double CurveDistance2(const DiagnosisProblem& problem, const CandidateResult& a, const CandidateResult& b);
// The feasible additional measurements ranked by how well they separate `members` (effect names
// of candidates in `fits`; "baseline" for the calibrated model).
std::vector<NextMeasurement> RankNextMeasurements(const DiagnosisOptions& options, const DiagnosisProblem& problem,
                                                  const std::vector<const CandidateResult*>& members);

// ---- Uncertainty (uncertainty.cpp) --------------------------------------------------------------

// σ of every parameter and of λ from the Jacobian of the whitened residuals at `fit`, the 2σ
// profile intervals, and the kNotIdentifiable / kCorrelated flags: fills out->params,
// out->lambda_std, out->identifiable and appends to out->flags. `rs`: the responses at `fit`.
void EstimateUncertainty(const DiagnosisProblem& problem, const Fitter& fitter, const std::vector<ParamSpec>& specs,
                         const Fitter::Fit& fit, const std::vector<ConditionResponse>& rs, int n_points,
                         CandidateResult* out);

// ---- Signatures (signatures.cpp) ----------------------------------------------------------------

// Upper tail of the χ² distribution, and the quantile for a normal quantile z (Wilson–Hilferty).
double Chi2PValue(double chi2, double dof);
double Chi2Quantile(double dof, double z);
// Number of smooth time shapes per condition on which the gap is measured (SmoothChi2).
int GapShapes(const ConditionData& d);
// The smooth part of a condition's whitened residual (projection on τ, τ², τ³).
double SmoothChi2(const ConditionData& d, const std::vector<double>& residual);
// Points that carry information (t > 0: the rise is zero at the start by definition).
int InformativePoints(const std::vector<ConditionData>& data);
// Residual signature of one condition against the model rise `model`.
ConditionWhere Where(const ConditionData& d, const std::vector<double>& model, double chi2);
// Integral-form sparse regression of the baseline residuals; *verdict the effects it names.
std::vector<SparseTerm> SparseRegression(const std::vector<ConditionData>& data,
                                         const std::vector<std::vector<double>>& model, std::string* verdict);
// The energy bound of every condition (empty when the model does not give the powers).
std::vector<EnergyBound> EnergyBounds(const std::vector<ConditionData>& data,
                                      const std::vector<ConditionResponse>& rs);
// How the baseline's residual looks, for a gap no candidate explains.
ResidualSignature Signature(const std::vector<ConditionData>& data, const std::vector<ConditionResponse>& rs,
                            const std::vector<ConditionWhere>& where, double chi2_shared, int n_points);

}  // namespace drumlab::diagnosis

#endif  // DRUMLAB_DIAGNOSIS_SRC_INTERNAL_H_
