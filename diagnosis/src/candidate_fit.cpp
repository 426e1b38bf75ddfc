// Candidate fit (calibration notes §6): each candidate effect refitted with λ on the stored
// mechanics (grid, then bounded local polishes), in the better of the two convection forms, its
// per-condition statistics and plausibility flags, and the leave-one-condition-out prediction.
#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <numeric>
#include <sstream>

#include <nlopt.hpp>

#include "drumlab/solver/effects.h"
#include "internal.h"

namespace drumlab::diagnosis {

// Bounded local minimisation of f(z) over the unit cube from z (updated to the optimum), with
// coordinate `fixed` held (-1: none); BOBYQA in 2+ free dimensions, subplex in one. Returns the
// best value seen.
double Polish(const std::function<double(const std::vector<double>&)>& f, std::vector<double>& z, int fixed,
              int budget, double step) {
  const int n = static_cast<int>(z.size());
  std::vector<int> free;
  for (int k = 0; k < n; ++k) {
    if (k != fixed) free.push_back(k);
  }
  const int m = static_cast<int>(free.size());
  double best = 1e300;
  std::vector<double> best_z = z;
  auto reduced = [&](const std::vector<double>& y) {
    std::vector<double> full = z;
    for (int k = 0; k < m; ++k) full[free[k]] = y[k];
    const double v = f(full);
    if (v < best) best = v, best_z = full;
    return v;
  };
  std::vector<double> y(m);
  for (int k = 0; k < m; ++k) y[k] = z[free[k]];
  nlopt::opt opt(m >= 2 ? nlopt::LN_BOBYQA : nlopt::LN_SBPLX, m);
  opt.set_lower_bounds(std::vector<double>(m, 0.0));
  opt.set_upper_bounds(std::vector<double>(m, 1.0));
  opt.set_maxeval(std::max(4, budget));
  opt.set_xtol_abs(1e-6);
  opt.set_ftol_abs(1e-7);
  opt.set_initial_step(std::vector<double>(m, step));
  auto fn = [](unsigned k, const double* yy, double*, void* data) {
    auto* g = static_cast<decltype(reduced)*>(data);
    return (*g)(std::vector<double>(yy, yy + k));
  };
  opt.set_min_objective(fn, &reduced);
  double value = 0.0;
  try {
    opt.optimize(y, value);
  } catch (const std::exception&) {
    // roundoff-limited or forced stop: the best point seen is kept
  }
  z = best_z;
  return best;
}

// Responses of the conditions in `use` (all when empty) for parameters `values`.
std::vector<ConditionResponse> Fitter::Responses(const std::vector<ParamSpec>& specs,
                                                 const std::vector<double>& values,
                                                 const std::vector<int>& use) const {
  solver::EffectsConfig fx = problem_.baseline;
  for (std::size_t i = 0; i < specs.size(); ++i) SetEffectParameter(fx, specs[i].key, values[i]);
  std::vector<ConditionResponse> out;
  for (int c : use)
    out.push_back(problem_.model->Evaluate(problem_.theta, problem_.data[c].condition, EffectsOf(problem_, c, fx)));
  evaluations_ += 1;
  return out;
}

solver::EffectsConfig AsRead(solver::EffectsConfig effects, ConditionReading reading) {
  solver::Effects::ForEach([&]<class E>() {
    if ((reading == ConditionReading::kCovered && E::kAirExchange) ||
        (reading == ConditionReading::kThermocouple && E::kCameraReading))
      E::Of(effects).enabled = false;
  });
  return effects;
}

solver::EffectsConfig EffectsOf(const DiagnosisProblem& problem, std::size_t c, const solver::EffectsConfig& effects) {
  if (problem.readings.empty() || problem.readings[c] == ConditionReading::kCamera) return effects;
  return AsRead(effects, problem.readings[c]);
}

double Fitter::PriorChi2(const std::vector<ParamSpec>& specs, const std::vector<double>& values) const {
  double chi2 = 0.0;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    if (specs[i].prior_std > 0.0) chi2 += std::pow((values[i] - specs[i].prior_value) / specs[i].prior_std, 2);
  }
  if (std::isfinite(problem_.drift_observed_K_h)) {
    solver::EffectsConfig fx = problem_.baseline;
    for (std::size_t i = 0; i < specs.size(); ++i) SetEffectParameter(fx, specs[i].key, values[i]);
    chi2 += std::pow((solver::AmbientDriftRate_K_s(fx) * 3600.0 - problem_.drift_observed_K_h) /
                         problem_.drift_observed_std_K_h,
                     2);
  }
  return chi2;
}

double Fitter::Chi2(const std::vector<ParamSpec>& specs, const std::vector<double>& values, const std::vector<int>& use,
                    double* lambda) const {
  const auto [l, chi2] = SharedLambdaChi2(Responses(specs, values, use), use);
  if (lambda) *lambda = l;
  return chi2 + PriorChi2(specs, values);
}

std::pair<double, double> Fitter::SharedLambdaChi2(const std::vector<ConditionResponse>& rs,
                                                   const std::vector<int>& use) const {
  std::vector<const ConditionData*> d;
  std::vector<const ConditionResponse*> r;
  for (std::size_t k = 0; k < use.size(); ++k) {
    d.push_back(&problem_.data[use[k]]);
    r.push_back(&rs[k]);
  }
  double lambda = OptimalLambda(d, r, problem_.lambda_lower, problem_.lambda_upper);
  double chi2 = 0.0;
  if (std::isfinite(problem_.lambda_observed)) {
    // One more datum of λ: the GLS estimate λ̂ (weight Σ(Wu)²) and the observation (weight 1/σ²)
    // combine as a weighted mean, clamped like the closed form.
    const double free = OptimalLambda(d, r, -std::numeric_limits<double>::max(), std::numeric_limits<double>::max());
    double uu = 0.0;
    for (std::size_t k = 0; k < use.size(); ++k)
      for (double z : Whiten(*d[k], rs[k].unit_K)) uu += z * z;
    const double w = 1.0 / (problem_.lambda_observed_std * problem_.lambda_observed_std);
    lambda = std::clamp((uu * free + w * problem_.lambda_observed) / (uu + w), problem_.lambda_lower,
                        problem_.lambda_upper);
    chi2 += w * (lambda - problem_.lambda_observed) * (lambda - problem_.lambda_observed);
  }
  for (std::size_t k = 0; k < use.size(); ++k) {
    const ConditionData& cd = *d[k];
    for (double z : Whiten(cd, RiseResidual(cd, rs[k], lambda))) chi2 += z * z;
  }
  return {lambda, chi2};
}

// Grid over the unit cube, then a bounded local polish from the best grid point.
Fitter::Fit Fitter::Run(const std::vector<ParamSpec>& specs, const std::vector<int>& use) const {
  Fit best;
  const int n = static_cast<int>(specs.size());
  // This fit's own count: fits of other candidates run on other threads at the same time, so the
  // shared counter's difference would count theirs too (the counts changed from run to run).
  int calls = 0;
  auto objective = [&](const std::vector<double>& z) {
    ++calls;
    std::vector<double> v(n);
    for (int i = 0; i < n; ++i) v[i] = FromUnit(specs[i], z[i]);
    try {
      double lambda = 0.0;
      const double chi2 = Chi2(specs, v, use, &lambda);
      if (std::isfinite(chi2) && chi2 < best.chi2) {
        best.chi2 = chi2;
        best.values = v;
        best.lambda = lambda;
      }
      return std::isfinite(chi2) ? chi2 : 1e300;
    } catch (const std::exception&) {
      return 1e300;  // an effect value the thermal model refuses: not a fit
    }
  };
  if (n == 0) {
    objective({});
    best.evaluations = calls;
    return best;
  }
  // Multi-start: the two-parameter wall (and the pairs with it) has a curved valley.
  const int per_dim = n == 1 ? 9 : (n == 2 ? 7 : 4);
  std::vector<std::pair<double, std::vector<double>>> grid;
  std::vector<int> idx(n, 0);
  while (true) {
    std::vector<double> z(n);
    for (int i = 0; i < n; ++i) z[i] = (idx[i] + 0.5) / per_dim;
    grid.emplace_back(objective(z), z);
    int d = 0;
    while (d < n && ++idx[d] == per_dim) idx[d++] = 0;
    if (d == n) break;
  }
  // Start value of the spec as a grid point too (the default effect magnitude).
  {
    std::vector<double> z(n);
    for (int i = 0; i < n; ++i) z[i] = ToUnit(specs[i], specs[i].start);
    grid.emplace_back(objective(z), z);
  }
  std::stable_sort(grid.begin(), grid.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  // Polish the best grid points (more than one: two-parameter effects such as the wall's
  // capacity and loss have curved valleys with more than one basin).
  // Each polish gets the whole NLopt budget: 3 parameters need ~100-300 BOBYQA steps.
  const int polishes = n == 1 ? 1 : 3;
  const int left = max_evaluations_;
  // The best grid points, then a restart from the best point found (a fresh simplex or trust
  // region gets out of a narrow valley that the first one crawled along).
  for (int k = 0; k <= polishes && k < static_cast<int>(grid.size()); ++k) {
    std::vector<double> z = grid[k].second;
    if (k == polishes) {
      for (int i = 0; i < n; ++i) z[i] = ToUnit(specs[i], best.values[i]);
    }
    Polish(objective, z, -1, left, 0.5 / per_dim);
  }
  best.evaluations = calls;
  return best;
}

std::vector<int> AllConditions(std::size_t n) {
  std::vector<int> v(n);
  std::iota(v.begin(), v.end(), 0);
  return v;
}

double Aicc(double chi2, int k, int n) {
  // -2 ln L = χ² + const with the measured σ; AICc = AIC + 2k(k+1)/(n-k-1) (calibration notes §6).
  const double denom = std::max(1, n - k - 1);
  return chi2 + 2.0 * k + 2.0 * k * (k + 1) / denom;
}

// GLS λ of one condition without bounds, and its σ (1/|W u| for the whitened unit response u).
std::pair<double, double> ConditionLambda(const ConditionData& d, const ConditionResponse& r) {
  const double lambda = OptimalLambda({&d}, {&r}, -std::numeric_limits<double>::max(),
                                      std::numeric_limits<double>::max());
  double uu = 0.0;
  for (double z : Whiten(d, r.unit_K)) uu += z * z;
  return {lambda, uu > 0.0 ? 1.0 / std::sqrt(uu) : std::numeric_limits<double>::infinity()};
}

double Chi2WithConditionLambdas(const std::vector<ConditionData>& data, const std::vector<ConditionResponse>& rs,
                                std::vector<double>* lambdas) {
  double chi2 = 0.0;
  for (std::size_t c = 0; c < data.size(); ++c) {
    const double lambda = ConditionLambda(data[c], rs[c]).first;
    if (lambdas) lambdas->push_back(lambda);
    for (double z : Whiten(data[c], RiseResidual(data[c], rs[c], lambda))) chi2 += z * z;
  }
  return chi2;
}

double CoefficientOfVariation(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  const double n = static_cast<double>(values.size());
  const double mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  double var = 0.0;
  for (double v : values) var += (v - mean) * (v - mean);
  return mean > 0.0 && values.size() > 1 ? std::sqrt(var / (n - 1.0)) / mean : 0.0;
}

// Full evaluation of one candidate (or the baseline when `effect` is empty).
CandidateResult Evaluate(const DiagnosisProblem& problem, const Fitter& fitter, const std::string& effect,
                         int n_points) {
  CandidateResult out;
  out.effect = effect.empty() ? "baseline" : effect;
  const std::vector<std::string> parts = effect.empty() ? std::vector<std::string>{} : Split(effect);
  const std::size_t nc = problem.data.size();
  const std::vector<int> all = AllConditions(nc);
  // An effect with several forms (convection: a loss that does not depend on the drum speed, fixed
  // h, and one that grows with the particles' speed, Ranz-Marshall) is fitted in each and the
  // better one is kept. The forms of one effect have as many parameters, so AICc compares them
  // fairly; the chosen form is reported (convection_model). A pair tries every combination.
  std::vector<std::vector<std::string>> combinations{{}};
  for (const std::string& part : parts) {
    std::vector<std::vector<std::string>> next;
    for (const auto& c : combinations) {
      for (const std::string& form : FormsOf(part)) {
        next.push_back(c);
        next.back().push_back(form);
      }
    }
    combinations = std::move(next);
  }
  auto form_name = [&](const std::vector<std::string>& forms) {
    std::string name;
    for (const std::string& f : forms) {
      if (!f.empty()) name += (name.empty() ? "" : "+") + f;
    }
    return name;
  };
  std::string multi_form;  // the effect whose form is chosen, for the flag
  for (const std::string& part : parts) {
    if (FormsOf(part).size() > 1) multi_form += (multi_form.empty() ? "" : "+") + part;
  }
  std::vector<ParamSpec> specs;
  Fitter::Fit fit;
  int evaluations = 0;
  double other_form_chi2 = std::numeric_limits<double>::infinity();
  std::string other_form;
  for (const std::vector<std::string>& forms : combinations) {
    std::vector<ParamSpec> trial;
    for (std::size_t p = 0; p < parts.size(); ++p) {
      for (const ParamSpec& s : SpecsOf(parts[p], forms[p])) trial.push_back(s);
    }
    ApplyPriors(problem.priors, &trial);
    Fitter::Fit f = fitter.Run(trial, all);
    evaluations += f.evaluations;
    if (specs.empty() || f.chi2 < fit.chi2) {
      if (!specs.empty() && fit.chi2 < other_form_chi2) other_form_chi2 = fit.chi2, other_form = out.convection_model;
      fit = std::move(f);
      specs = std::move(trial);
      out.convection_model = form_name(forms);
    } else if (f.chi2 < other_form_chi2) {
      other_form_chi2 = f.chi2;
      other_form = form_name(forms);
    }
  }
  fit.evaluations = evaluations;
  if (combinations.size() > 1 && other_form_chi2 - fit.chi2 < 2.0) {
    std::ostringstream f;
    f.precision(3);
    f << multi_form << " form not determined: the " << other_form << " form fits about as well (chi2 "
      << other_form_chi2 << " vs " << fit.chi2 << ")";
    out.flags.push_back({FlagKind::kFormNotDetermined, f.str()});
  }
  out.evaluations = fit.evaluations;
  out.lambda = fit.lambda;
  out.chi2 = fit.chi2;
  out.prior_chi2 = specs.empty() ? 0.0 : fitter.PriorChi2(specs, fit.values);
  const int k = static_cast<int>(specs.size()) + 1;
  out.aicc = Aicc(fit.chi2, k, n_points);
  // Per-condition residuals, and per-condition λ with the effect's parameters held.
  const auto rs = fitter.Responses(specs, fit.values, all);
  double sq = 0.0;
  int count = 0;
  for (std::size_t c = 0; c < nc; ++c) {
    const ConditionData& d = problem.data[c];
    double chi2 = 0.0, s = 0.0;
    const std::vector<double> res = RiseResidual(d, rs[c], fit.lambda);
    for (std::size_t i = 0; i < res.size(); ++i) {
      if (d.condition.time_s[i] > 0.0) s += res[i] * res[i], ++count;
    }
    for (double z : Whiten(d, res)) chi2 += z * z;
    out.smooth_chi2 += SmoothChi2(d, res);
    sq += s;
    out.chi2_per_condition.push_back(chi2);
    const int pts = std::max(1, static_cast<int>(std::count_if(d.condition.time_s.begin(), d.condition.time_s.end(),
                                                               [](double t) { return t > 0.0; })));
    out.rmse_per_condition.push_back(std::sqrt(s / pts));
    out.lambda_per_condition.push_back(
        OptimalLambda({&problem.data[c]}, {&rs[c]}, problem.lambda_lower, problem.lambda_upper));
  }
  out.rmse_K = std::sqrt(sq / std::max(1, count));
  // Do the conditions agree on λ once the effect is in? With one λ per condition (the effect's
  // parameters held) a right model gains only noise: χ²(shared) − χ²(per condition) ~ χ²(nc − 1).
  out.chi2_lambda_per_condition = Chi2WithConditionLambdas(problem.data, rs);
  out.lambda_homogeneity_p =
      nc > 1 ? Chi2PValue(std::max(0.0, out.chi2 - out.prior_chi2 - out.chi2_lambda_per_condition),
                          static_cast<double>(nc - 1))
             : 1.0;
  out.lambda_cv = CoefficientOfVariation(out.lambda_per_condition);
  // Uncertainty: Jacobian σ and 2σ profile intervals (uncertainty.cpp).
  EstimateUncertainty(problem, fitter, specs, fit, rs, n_points, &out);
  // Plausibility (calibration notes §7): implausible when the whole 2σ profile interval lies
  // outside the physical range (a fit at h = 6.5 [5.8, 7.3] W/m²K does not contradict Nu ≥ 2; one
  // at ε = 2.6 [2.2, 3.0] does contradict ε ≤ 1). A point estimate outside the range with an
  // interval reaching into it is noted (`point_plausible`), and loses ties to one inside.
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const ParamSpec& s = specs[i];
    FittedEffectParameter& p = out.params[i];
    p.plausible_lo = s.plausible_lo;
    p.plausible_hi = s.plausible_hi;
    p.prior_value = s.prior_value;
    p.prior_std = s.prior_std;
    const double v = fit.values[i];
    const double span = s.upper - s.lower;
    if (p.upper_2sigma < s.plausible_lo || p.lower_2sigma > s.plausible_hi) {
      std::ostringstream f;
      f << s.key << " = " << v << " [" << p.lower_2sigma << ", " << p.upper_2sigma
        << "] outside the plausible range [" << s.plausible_lo << ", " << s.plausible_hi << "]";
      out.flags.push_back({FlagKind::kOutsidePlausibleRange, f.str()});
      out.plausible = false;
    } else if (v < s.plausible_lo || v > s.plausible_hi) {
      std::ostringstream f;
      f << s.key << " = " << v << " outside the plausible range [" << s.plausible_lo << ", " << s.plausible_hi
        << "], but its 2σ interval [" << p.lower_2sigma << ", " << p.upper_2sigma << "] reaches into it";
      out.flags.push_back({FlagKind::kPointOutsidePlausibleRange, f.str()});
      out.point_plausible = false;
    } else if ((!s.log_scale && (v <= s.lower + 1e-4 * span || v >= s.upper - 1e-4 * span)) ||
               (s.log_scale && (v <= s.lower * 1.001 || v >= s.upper * 0.999))) {
      // Informational: the bound itself is plausible (e.g. no wall loss), but its σ is one-sided.
      out.flags.push_back({FlagKind::kAtSearchBound, s.key + " at the bound of its search range (its std is not meaningful)"});
    }
  }
  if (fit.lambda <= problem.lambda_lower + 1e-9 || fit.lambda >= problem.lambda_upper - 1e-9) {
    out.flags.push_back({FlagKind::kLambdaAtBound, "lambda at its bound"});
    out.plausible = false;
  }
  for (const std::string& part : parts) {
    if (!solver::EffectScalesLikeLambda(part)) continue;
    std::string words = part;  // "camera_gain" -> "camera gain"
    std::replace(words.begin(), words.end(), '_', ' ');
    out.identifiable = false;
    out.flags.push_back({FlagKind::kAbsorbedByLambda,
                         words + " multiplies the rise exactly like lambda: indistinguishable in temperature data"});
  }
  // Leave one condition out: fit on the others, predict the one left out.
  if (nc >= 2) {
    double sq_h = 0.0;
    int count_h = 0;
    for (std::size_t h = 0; h < nc; ++h) {
      std::vector<int> use;
      for (std::size_t c = 0; c < nc; ++c) {
        if (c != h) use.push_back(static_cast<int>(c));
      }
      const Fitter::Fit f = fitter.Run(specs, use);
      const auto rh = fitter.Responses(specs, f.values, {static_cast<int>(h)});
      const ConditionData& d = problem.data[h];
      double s = 0.0;
      int pts = 0;
      const std::vector<double> res = RiseResidual(d, rh[0], f.lambda);
      for (std::size_t i = 0; i < res.size(); ++i) {
        if (d.condition.time_s[i] <= 0.0) continue;
        s += res[i] * res[i];
        ++pts;
      }
      for (double z : Whiten(d, res)) out.holdout_chi2 += z * z;
      out.holdout_smooth_chi2 += SmoothChi2(d, res);
      sq_h += s;
      count_h += pts;
      out.holdout_rmse_per_condition.push_back(std::sqrt(s / std::max(1, pts)));
      out.evaluations += f.evaluations;
    }
    out.holdout_rmse_K = std::sqrt(sq_h / std::max(1, count_h));
  }
  return out;
}

bool CandidateResult::Has(FlagKind kind) const {
  return std::any_of(flags.begin(), flags.end(), [kind](const CandidateFlag& f) { return f.kind == kind; });
}

}  // namespace drumlab::diagnosis
