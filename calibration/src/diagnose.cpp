// Sim-to-real gap diagnosis (calibration notes §6, §8): residual signatures of the calibrated
// baseline, candidate effects refitted with λ and ranked by AICc and leave-one-condition-out
// error, and an integral-form sparse regression on the residuals as a second opinion.
#include "drumlab/calibration/diagnose.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>
#include <sstream>

#include <Eigen/Dense>
#include <nlopt.hpp>

#include "drumlab/core/errors.h"
#include "internal.h"

namespace drumlab::calibration {

namespace {

// One fitted parameter of a candidate: bounds of the search and the physically plausible range
// (calibration notes §7): h of a 6.35 mm sphere is never below the conduction limit Nu = 2,
// h = 2 k_air / d = 8.1 W/m²K (lower bound 7 leaves margin; forced flow reaches ~50); emissivity
// is at most 1, so linearised radiation is at most 4σT³ = 5.7 W/m²K — the two losses have the same
// shape and are told apart by these ranges. Walls: PMMA plates 250-1700 J/K each plus the ring,
// of which at least the part under the bed takes part in 30 minutes (heat penetrates ~14 mm of
// PMMA in that time), so the search keeps C_w in [100, 2·10⁴] J/K: below ~100 J/K the wall would
// follow the bed within a minute, a basin that only mimics a smaller wall conductance. The wall's
// loss to the room (natural convection from ~0.1 m² of plate, 0.5-1 W/K) is searched in
// [10⁻³, 10] W/K. Both in log space: their effect on the bed scales with ratios (time constant
// C_w/(G + G_wa), coupling G_wa/(G + G_wa)), not with differences. A controlled room drifts well
// under 3 K/h; a camera gain beyond ±20 % is an operator error.
struct ParamSpec {
  std::string key;
  double lower, upper, start;
  bool log_scale;
  double plausible_lo, plausible_hi;
};

// Convection has two forms (Evaluate fits both): fixed h, or Ranz-Marshall (h from each
// particle's speed, Nu = 2 + 0.6 Re^½ Pr^⅓), whose free number is the exposed share of the
// surface; that share is searched past 1 for the same reason as the emissivity.
std::vector<ParamSpec> SpecsOf(const std::string& effect, const std::string& convection_model) {
  if (effect == "convection") {
    if (convection_model == "ranz_marshall") {
      return {{"convection.exposed_fraction", 1e-3, 3.0, 0.3, true, 0.02, 1.0}};
    }
    return {{"convection.h_W_m2K", 0.1, 150.0, 10.0, true, 7.0, 100.0}};
  }
  if (effect == "wall_heating") {
    return {{"wall_heating.heat_capacity_J_K", 100.0, 2e4, 1000.0, true, 100.0, 2e4},
            {"wall_heating.loss_W_K", 1e-3, 10.0, 0.5, true, 0.0, 10.0}};
  }
  // Linearised radiation is a conductance 4εσT³A; the search runs past ε = 1 so that a fit
  // needing more than a black body says so (with its interval) instead of sticking to the bound.
  if (effect == "radiation") return {{"radiation.emissivity", 0.0, 3.0, 0.4, false, 0.02, 1.0}};
  if (effect == "ambient_drift") return {{"ambient_drift.K_per_h", -6.0, 6.0, 0.0, false, -3.0, 3.0}};
  if (effect == "camera_gain") return {{"camera_gain.factor", 0.5, 2.0, 1.0, false, 0.8, 1.25}};
  throw UsageError("unknown candidate effect `" + effect + "`");
}

std::vector<std::string> Split(const std::string& effect) {
  std::vector<std::string> parts;
  std::stringstream ss(effect);
  std::string p;
  while (std::getline(ss, p, '+')) parts.push_back(p);
  return parts;
}

double FromUnit(const ParamSpec& s, double z) {
  z = std::clamp(z, 0.0, 1.0);
  if (s.log_scale) return s.lower * std::pow(s.upper / s.lower, z);
  return s.lower + z * (s.upper - s.lower);
}

// dv/dz of FromUnit: the Jacobian is taken in the search coordinate z, then mapped to v.
double UnitScale(const ParamSpec& s, double v) {
  return s.log_scale ? v * std::log(s.upper / s.lower) : s.upper - s.lower;
}

double ToUnit(const ParamSpec& s, double v) {
  if (s.log_scale) return std::log(v / s.lower) / std::log(s.upper / s.lower);
  return (v - s.lower) / (s.upper - s.lower);
}

// Upper tail of the χ² distribution (Wilson–Hilferty; plenty for a flag).
double Chi2PValue(double chi2, double dof) {
  if (dof <= 0.0) return 1.0;
  const double z = (std::cbrt(chi2 / dof) - (1.0 - 2.0 / (9.0 * dof))) / std::sqrt(2.0 / (9.0 * dof));
  return 0.5 * std::erfc(z / std::sqrt(2.0));
}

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
                                           const std::vector<int>& use) const {
    solver::EffectsConfig fx = problem_.baseline;
    for (std::size_t i = 0; i < specs.size(); ++i) SetEffectParameter(fx, specs[i].key, values[i]);
    std::vector<ConditionResponse> out;
    for (int c : use) out.push_back(problem_.model->Evaluate(problem_.theta, problem_.data[c].condition, fx));
    evaluations_ += 1;
    return out;
  }

  std::pair<double, double> SharedLambdaChi2(const std::vector<ConditionResponse>& rs, const std::vector<int>& use) const {
    std::vector<const ConditionData*> d;
    std::vector<const ConditionResponse*> r;
    for (std::size_t k = 0; k < use.size(); ++k) {
      d.push_back(&problem_.data[use[k]]);
      r.push_back(&rs[k]);
    }
    const double lambda = OptimalLambda(d, r, problem_.lambda_lower, problem_.lambda_upper);
    double chi2 = 0.0;
    for (std::size_t k = 0; k < use.size(); ++k) {
      const ConditionData& cd = *d[k];
      std::vector<double> res(cd.rise_K.size());
      for (std::size_t i = 0; i < cd.rise_K.size(); ++i) res[i] = cd.rise_K[i] - rs[k].offset_K[i] - lambda * rs[k].unit_K[i];
      for (double z : Whiten(cd, res)) chi2 += z * z;
    }
    return {lambda, chi2};
  }

  // Bounded local minimisation of f(z) over the unit cube from z (updated to the optimum), with
  // coordinate `fixed` held (-1: none); BOBYQA in 2+ free dimensions, subplex in one. Returns the
  // best value seen.
  template <class F>
  static double Polish(F& f, std::vector<double>& z, int fixed, int budget, double step) {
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

  // Grid over the unit cube, then a bounded local polish from the best grid point.
  Fit Run(const std::vector<ParamSpec>& specs, const std::vector<int>& use) const {
    Fit best;
    const int n = static_cast<int>(specs.size());
    const int before = evaluations_.load();
    auto objective = [&](const std::vector<double>& z) {
      std::vector<double> v(n);
      for (int i = 0; i < n; ++i) v[i] = FromUnit(specs[i], z[i]);
      try {
        const auto rs = Responses(specs, v, use);
        const auto [lambda, chi2] = SharedLambdaChi2(rs, use);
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
      best.evaluations = evaluations_.load() - before;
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
    best.evaluations = evaluations_.load() - before;
    return best;
  }

  // Profile-likelihood interval of parameter `i` (calibration notes §6): the range of its search
  // coordinate over which χ² minimised over the other parameters (and λ) stays within `delta` of
  // the best fit `at`. Walked outwards from the fit in steps growing from 1/100 to 1/10 of the
  // range, each inner fit started from the previous one's optimum; crossings interpolated in
  // √Δχ² (linear in the distance for a quadratic profile). Unlike the Jacobian
  // σ it holds at a search bound and along curved valleys. Returns {lower, upper} values.
  std::pair<double, double> ProfileInterval(const std::vector<ParamSpec>& specs, const Fit& at, int i,
                                            double delta) const {
    const int n = static_cast<int>(specs.size());
    std::vector<int> use(problem_.data.size());
    std::iota(use.begin(), use.end(), 0);
    std::vector<double> z_fit(n);
    for (int k = 0; k < n; ++k) z_fit[k] = ToUnit(specs[k], at.values[k]);
    // χ² at parameter i = zi, the others refitted from `free_z` (updated to their optimum).
    auto profile = [&](double zi, std::vector<double>& free_z) {
      auto chi2_at = [&](const std::vector<double>& z) {
        std::vector<double> v(n);
        for (int k = 0; k < n; ++k) v[k] = FromUnit(specs[k], k == i ? zi : z[k]);
        try {
          const double c = SharedLambdaChi2(Responses(specs, v, use), use).second;
          return std::isfinite(c) ? c : 1e300;
        } catch (const std::exception&) {
          return 1e300;
        }
      };
      if (n == 1) return chi2_at(free_z);
      return Polish(chi2_at, free_z, i, max_evaluations_ / 3, 0.05);
    };
    const double threshold = at.chi2 + delta;
    double bounds[2];
    for (int side = 0; side < 2; ++side) {
      const double dir = side == 0 ? -1.0 : 1.0;
      std::vector<double> free_z = z_fit;
      double z_prev = z_fit[i], c_prev = at.chi2, z_cross = dir < 0 ? 0.0 : 1.0, step = 0.01;
      auto root = [&](double c) { return std::sqrt(std::max(0.0, c - at.chi2)); };
      while (dir < 0 ? z_prev > 0.0 : z_prev < 1.0) {
        const double z = std::clamp(z_prev + dir * step, 0.0, 1.0);
        const double c = profile(z, free_z);
        if (c > threshold) {
          const double r0 = root(c_prev), r1 = root(c);
          z_cross = z_prev + (z - z_prev) * (std::sqrt(delta) - r0) / std::max(1e-300, r1 - r0);
          break;
        }
        z_prev = z, c_prev = c;
        step = std::min(0.1, 1.5 * step);
      }
      bounds[side] = FromUnit(specs[i], z_cross);
    }
    return {bounds[0], bounds[1]};
  }

  int evaluations() const { return evaluations_.load(); }

 private:
  const DiagnosisProblem& problem_;
  int max_evaluations_;
  mutable std::atomic<int> evaluations_{0};
};

std::vector<int> AllConditions(std::size_t n) {
  std::vector<int> v(n);
  std::iota(v.begin(), v.end(), 0);
  return v;
}

// Number of smooth time shapes per condition on which the gap is measured (SmoothChi2).
constexpr int kGapShapes = 3;

int GapShapes(const ConditionData& d) {
  const int informative = static_cast<int>(
      std::count_if(d.condition.time_s.begin(), d.condition.time_s.end(), [](double t) { return t > 0.0; }));
  return std::min(kGapShapes, informative);
}

// The smooth part of a condition's whitened residual: its squared projection on the whitened
// shapes τ, τ², τ³ (τ = t / t_end; the rise is zero at t = 0). A sim-to-real difference is a
// smooth function of time; reading noise is not. Measuring the gap in this 3-dimensional space
// instead of all n readings keeps the noise floor's own scatter at √(2·3) per condition instead
// of √(2n), so the gap estimate does not drown in the noise of χ² when readings are many.
double SmoothChi2(const ConditionData& d, const std::vector<double>& residual) {
  const int p = GapShapes(d);
  const std::size_t n = residual.size();
  if (p == 0) return 0.0;
  const double t_end = std::max(1e-9, d.condition.time_s.back());
  Eigen::MatrixXd w(n, p);
  for (int j = 0; j < p; ++j) {
    std::vector<double> shape(n);
    for (std::size_t i = 0; i < n; ++i) shape[i] = std::pow(d.condition.time_s[i] / t_end, j + 1);
    const std::vector<double> ws = Whiten(d, shape);
    for (std::size_t i = 0; i < n; ++i) w(i, j) = ws[i];
  }
  const std::vector<double> wr = Whiten(d, residual);
  const Eigen::VectorXd z = Eigen::Map<const Eigen::VectorXd>(wr.data(), static_cast<Eigen::Index>(n));
  const Eigen::VectorXd coef = w.colPivHouseholderQr().solve(z);
  return (w * coef).squaredNorm();
}

// Points that carry information (t > 0: the rise is zero at the start by definition).
int InformativePoints(const std::vector<ConditionData>& data) {
  int n = 0;
  for (const auto& d : data) {
    for (double t : d.condition.time_s) n += t > 0.0;
  }
  return n;
}

double Aicc(double chi2, int k, int n) {
  // -2 ln L = χ² + const with the measured σ; AICc = AIC + 2k(k+1)/(n-k-1) (calibration notes §6).
  const double denom = std::max(1, n - k - 1);
  return chi2 + 2.0 * k + 2.0 * k * (k + 1) / denom;
}

std::pair<double, double> ConditionLambda(const ConditionData& d, const ConditionResponse& r);

// Full evaluation of one candidate (or the baseline when `effect` is empty).
CandidateResult Evaluate(const DiagnosisProblem& problem, const Fitter& fitter, const std::string& effect,
                         int n_points) {
  CandidateResult out;
  out.effect = effect.empty() ? "baseline" : effect;
  const std::vector<std::string> parts = effect.empty() ? std::vector<std::string>{} : Split(effect);
  const bool convective = std::find(parts.begin(), parts.end(), "convection") != parts.end();
  const std::size_t nc = problem.data.size();
  const std::vector<int> all = AllConditions(nc);
  // Convection is fitted in both of its forms and the better one is kept: a loss that does not
  // depend on the drum speed (fixed h) and one that grows with the particles' speed (Ranz-Marshall).
  // Both have one parameter, so AICc compares them fairly; the chosen form is reported.
  std::vector<ParamSpec> specs;
  Fitter::Fit fit;
  int evaluations = 0;
  double other_form_chi2 = std::numeric_limits<double>::infinity();
  const std::vector<std::string> forms =
      convective ? std::vector<std::string>{"fixed", "ranz_marshall"} : std::vector<std::string>{""};
  for (const std::string& form : forms) {
    std::vector<ParamSpec> trial;
    for (const std::string& part : parts) {
      for (const ParamSpec& s : SpecsOf(part, form)) trial.push_back(s);
    }
    Fitter::Fit f = fitter.Run(trial, all);
    evaluations += f.evaluations;
    if (specs.empty() || f.chi2 < fit.chi2) {
      if (!specs.empty()) other_form_chi2 = fit.chi2;
      fit = std::move(f);
      specs = std::move(trial);
      out.convection_model = form;
    } else {
      other_form_chi2 = f.chi2;
    }
  }
  fit.evaluations = evaluations;
  if (convective && other_form_chi2 - fit.chi2 < 2.0) {
    std::ostringstream f;
    f.precision(3);
    f << "convection form not determined: the " << (out.convection_model == "fixed" ? "ranz_marshall" : "fixed")
      << " form fits about as well (chi2 " << other_form_chi2 << " vs " << fit.chi2 << ")";
    out.flags.push_back({FlagKind::kFormNotDetermined, f.str()});
  }
  out.evaluations = fit.evaluations;
  out.lambda = fit.lambda;
  out.chi2 = fit.chi2;
  const int k = static_cast<int>(specs.size()) + 1;
  out.aicc = Aicc(fit.chi2, k, n_points);
  // Per-condition residuals, and per-condition λ with the effect's parameters held.
  const auto rs = fitter.Responses(specs, fit.values, all);
  double sq = 0.0;
  int count = 0;
  for (std::size_t c = 0; c < nc; ++c) {
    const ConditionData& d = problem.data[c];
    double chi2 = 0.0, s = 0.0;
    std::vector<double> res(d.rise_K.size());
    for (std::size_t i = 0; i < d.rise_K.size(); ++i) {
      const double r = d.rise_K[i] - rs[c].offset_K[i] - fit.lambda * rs[c].unit_K[i];
      res[i] = r;
      if (d.condition.time_s[i] > 0.0) s += r * r, ++count;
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
  for (std::size_t c = 0; c < nc; ++c) {
    const ConditionData& d = problem.data[c];
    const double lambda_c = ConditionLambda(d, rs[c]).first;
    std::vector<double> res(d.rise_K.size());
    for (std::size_t i = 0; i < res.size(); ++i) res[i] = d.rise_K[i] - rs[c].offset_K[i] - lambda_c * rs[c].unit_K[i];
    for (double z : Whiten(d, res)) out.chi2_lambda_per_condition += z * z;
  }
  out.lambda_homogeneity_p =
      nc > 1 ? Chi2PValue(std::max(0.0, out.chi2 - out.chi2_lambda_per_condition), static_cast<double>(nc - 1)) : 1.0;
  {
    const auto& l = out.lambda_per_condition;
    const double mean = std::accumulate(l.begin(), l.end(), 0.0) / l.size();
    double var = 0.0;
    for (double v : l) var += (v - mean) * (v - mean);
    out.lambda_cv = mean > 0.0 && l.size() > 1 ? std::sqrt(var / (l.size() - 1)) / mean : 0.0;
  }
  // Uncertainty: Jacobian of the whitened residuals in (search coordinates z, λ), so log-scaled
  // parameters get a multiplicative σ (std_ln) and the linear σ follows by dv/dz. A direction
  // the data do not constrain (singular JᵀJ) has an infinite σ, not the pseudo-inverse's zero.
  {
    auto residuals = [&](const std::vector<double>& values, double lambda) {
      const auto rr = fitter.Responses(specs, values, all);
      std::vector<double> r;
      for (std::size_t c = 0; c < nc; ++c) {
        const ConditionData& d = problem.data[c];
        std::vector<double> res(d.rise_K.size());
        for (std::size_t i = 0; i < d.rise_K.size(); ++i) res[i] = d.rise_K[i] - rr[c].offset_K[i] - lambda * rr[c].unit_K[i];
        for (double z : Whiten(d, res)) r.push_back(z);
      }
      return r;
    };
    const std::vector<double> r0 = residuals(fit.values, fit.lambda);
    const std::size_t m = r0.size(), q = specs.size() + 1;
    Eigen::MatrixXd jac(m, q);
    for (std::size_t i = 0; i < specs.size(); ++i) {
      const double z0 = ToUnit(specs[i], fit.values[i]);
      const double zp = std::min(1.0, z0 + 1e-4), zm = std::max(0.0, z0 - 1e-4);
      std::vector<double> vp = fit.values, vm = fit.values;
      vp[i] = FromUnit(specs[i], zp);
      vm[i] = FromUnit(specs[i], zm);
      const auto rp = residuals(vp, fit.lambda), rm = residuals(vm, fit.lambda);
      for (std::size_t j = 0; j < m; ++j) jac(j, i) = (rp[j] - rm[j]) / (zp - zm);
    }
    std::size_t row = 0;
    for (std::size_t c = 0; c < nc; ++c) {
      const std::vector<double> wu = Whiten(problem.data[c], rs[c].unit_K);
      for (std::size_t i = 0; i < problem.data[c].rise_K.size(); ++i, ++row) jac(row, q - 1) = -wu[i];
    }
    // A parameter pinned at a search bound (no wall loss at all, say) is held there: the data
    // may be flat in it, which says nothing about the others. Its interval is the profile's.
    std::vector<int> cols;
    for (std::size_t i = 0; i < specs.size(); ++i) {
      const double z = ToUnit(specs[i], fit.values[i]);
      if (z > 1e-3 && z < 1.0 - 1e-3) cols.push_back(static_cast<int>(i));
    }
    cols.push_back(static_cast<int>(q - 1));
    const int qr = static_cast<int>(cols.size());
    Eigen::MatrixXd jr(m, qr);
    for (int k = 0; k < qr; ++k) jr.col(k) = jac.col(cols[k]);
    const Eigen::MatrixXd jtj = jr.transpose() * jr;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(jtj, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::VectorXd sv = svd.singularValues();
    bool singular = false;
    for (int i = 0; i < qr; ++i) singular = singular || !(sv(i) > 1e-10 * sv(0) && sv(i) > 0.0);
    Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(q, q, std::numeric_limits<double>::infinity());
    if (!singular) {
      const Eigen::MatrixXd cr = svd.matrixV() * sv.cwiseInverse().asDiagonal() * svd.matrixU().transpose();
      for (int a = 0; a < qr; ++a) {
        for (int b = 0; b < qr; ++b) cov(cols[a], cols[b]) = cr(a, b);
      }
    }
    const double dof = std::max(1.0, static_cast<double>(n_points) - static_cast<double>(q));
    const double scale2 = std::max(1.0, fit.chi2 / dof);
    for (std::size_t i = 0; i < specs.size(); ++i) {
      FittedEffectParameter p;
      p.key = specs[i].key;
      p.value = fit.values[i];
      const double sz = std::sqrt(std::max(0.0, cov(i, i) * scale2));
      p.std = sz * UnitScale(specs[i], p.value);
      if (specs[i].log_scale) p.std_ln = sz * std::log(specs[i].upper / specs[i].lower);
      p.log_scale = specs[i].log_scale;
      p.lower = specs[i].lower;
      p.upper = specs[i].upper;
      out.params.push_back(p);
    }
    out.lambda_std = std::sqrt(std::max(0.0, cov(q - 1, q - 1) * scale2));
    // 2σ profile intervals: Δχ² = 4, scaled like σ when the fit leaves χ²/dof > 1.
    for (std::size_t i = 0; i < specs.size(); ++i) {
      const auto [lo, hi] = fitter.ProfileInterval(specs, fit, static_cast<int>(i), 4.0 * scale2);
      out.params[i].lower_2sigma = lo;
      out.params[i].upper_2sigma = hi;
    }
    if (singular && !specs.empty()) {
      out.identifiable = false;
      out.flags.push_back({FlagKind::kNotIdentifiable, "parameters not identifiable jointly with lambda (singular Jacobian)"});
    }
    // Strongly correlated effect parameters: the data fix a combination, not each one (the wall's
    // capacity and loss trade along a valley in 30-minute curves).
    for (std::size_t i = 0; !singular && i < specs.size(); ++i) {
      for (std::size_t j = i + 1; j < specs.size(); ++j) {
        const double r = cov(i, j) / std::sqrt(cov(i, i) * cov(j, j));
        if (std::isfinite(r) && std::abs(r) > 0.95) {
          std::ostringstream f;
          f.precision(3);
          f << specs[i].key << " and " << specs[j].key << " correlated (r = " << r
            << "): the data determine a combination of them, each one only loosely";
          out.flags.push_back({FlagKind::kCorrelated, f.str()});
        }
      }
    }
  }
  // Plausibility (calibration notes §7): implausible when the whole 2σ profile interval lies
  // outside the physical range (a fit at h = 6.5 [5.8, 7.3] W/m²K does not contradict Nu ≥ 2; one
  // at ε = 2.6 [2.2, 3.0] does contradict ε ≤ 1). A point estimate outside the range with an
  // interval reaching into it is noted (`point_plausible`), and loses ties to one inside.
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const ParamSpec& s = specs[i];
    const FittedEffectParameter& p = out.params[i];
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
  if (effect.find("camera_gain") != std::string::npos) {
    out.identifiable = false;
    out.flags.push_back({FlagKind::kAbsorbedByLambda,
                         "camera gain multiplies the rise exactly like lambda: indistinguishable in temperature data"});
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
      std::vector<double> res(d.rise_K.size());
      for (std::size_t i = 0; i < d.rise_K.size(); ++i) {
        res[i] = d.rise_K[i] - rh[0].offset_K[i] - f.lambda * rh[0].unit_K[i];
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

// Residual signature of one condition (calibration notes §2 item 5, §8 item 4).
ConditionWhere Where(const ConditionData& d, const std::vector<double>& model, double chi2) {
  ConditionWhere w;
  w.condition = d.condition.name;
  w.chi2 = chi2;
  const std::size_t n = d.rise_K.size();
  const double t_end = d.condition.time_s.empty() ? 1.0 : std::max(1e-9, d.condition.time_s.back());
  // Weighted regression r/σ ≈ α ŷ/σ + β τ(1-τ)/σ: α = a scale (source) error, β > 0 concave
  // data (a missing loss: curvature and asymptote), β < 0 convex data (late drift).
  Eigen::MatrixXd a(n, 2);
  Eigen::VectorXd b(n);
  int pts = 0;
  const double peak = std::max(1e-9, *std::max_element(model.begin(), model.end()));
  std::vector<double> hump(n), res(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double tau = d.condition.time_s[i] / t_end;
    hump[i] = tau * (1.0 - tau) * peak;
    res[i] = d.rise_K[i] - model[i];
    pts += d.condition.time_s[i] > 0.0;
  }
  const std::vector<double> wm = Whiten(d, model), wh = Whiten(d, hump), wr = Whiten(d, res);
  for (std::size_t i = 0; i < n; ++i) a(i, 0) = wm[i], a(i, 1) = wh[i], b(i) = wr[i];
  w.points = pts;
  w.chi2_p_value = Chi2PValue(chi2, std::max(1, pts));
  const Eigen::MatrixXd ata = a.transpose() * a;
  if (std::abs(ata.determinant()) > 1e-12 * ata.norm() * ata.norm()) {
    const Eigen::MatrixXd inv = ata.inverse();
    const Eigen::VectorXd coef = inv * a.transpose() * b;
    w.z_source = coef(0) / std::sqrt(std::max(1e-300, inv(0, 0)));
    w.z_curvature = coef(1) / std::sqrt(std::max(1e-300, inv(1, 1)));
  }
  if (w.chi2_p_value > 0.01) {
    w.signature = "consistent";
  } else if (std::abs(w.z_source) >= std::abs(w.z_curvature)) {
    w.signature = "early_slope";
  } else {
    w.signature = w.z_curvature > 0.0 ? "curvature_asymptote" : "late_drift";
  }
  // Worst window: consecutive measurement interval with the largest RMS of residual/σ.
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double z1 = b(i), z2 = b(i + 1);
    const double rms = std::sqrt(0.5 * (z1 * z1 + z2 * z2));
    if (rms > w.worst_window_rms_sigma) {
      w.worst_window_rms_sigma = rms;
      w.worst_window_start_s = d.condition.time_s[i];
      w.worst_window_end_s = d.condition.time_s[i + 1];
    }
  }
  return w;
}

// Integral-form sparse regression of the baseline residuals (SINDy with 5-minute sampling,
// calibration notes §6): d(t) = y - ŷ regressed on integrals of the measured rise, sequentially
// thresholded (|coef/std| < 3 dropped).
std::vector<SparseTerm> SparseRegression(const std::vector<ConditionData>& data,
                                         const std::vector<std::vector<double>>& model, std::string* verdict) {
  struct Term {
    const char* name;
    const char* effect;
  };
  const Term terms[] = {{"-(N/600) * int(dT dt)", "convection|radiation"},
                        {"-(N/600) * sqrt(rpm/35) * int(dT dt)", "convection"},
                        {"t", "ambient_drift"},
                        {"(N/600) * int(int(dT dt) dt)", "wall_heating"},
                        {"model rise (scale)", "camera_gain|lambda"}};
  const int nt = 5;
  std::vector<std::vector<double>> rows;
  std::vector<double> rhs;
  for (std::size_t c = 0; c < data.size(); ++c) {
    const ConditionData& d = data[c];
    const double nscale = d.condition.particles / 600.0;
    const double sscale = std::sqrt(std::max(0.0, d.condition.rpm) / 35.0);
    const std::size_t n = d.rise_K.size();
    double i1 = 0.0, i2 = 0.0;
    std::vector<std::vector<double>> cols(nt, std::vector<double>(n, 0.0));
    std::vector<double> res(n);
    for (std::size_t k = 0; k < n; ++k) {
      if (k > 0) {
        const double dt = d.condition.time_s[k] - d.condition.time_s[k - 1];
        const double prev_i1 = i1;
        i1 += 0.5 * dt * (d.rise_K[k] + d.rise_K[k - 1]);
        i2 += 0.5 * dt * (i1 + prev_i1);
      }
      cols[0][k] = -nscale * i1 / 3600.0;
      cols[1][k] = -nscale * sscale * i1 / 3600.0;
      cols[2][k] = d.condition.time_s[k] / 3600.0;
      cols[3][k] = nscale * i2 / (3600.0 * 3600.0);
      cols[4][k] = model[c][k];
      res[k] = d.rise_K[k] - model[c][k];
    }
    // Whitened with the curve's covariance, like every other fit here.
    for (auto& col : cols) col = Whiten(d, col);
    res = Whiten(d, res);
    for (std::size_t k = 0; k < n; ++k) {
      if (d.condition.time_s[k] <= 0.0) continue;
      rows.push_back({cols[0][k], cols[1][k], cols[2][k], cols[3][k], cols[4][k]});
      rhs.push_back(res[k]);
    }
  }
  std::vector<bool> active(nt, true);
  std::vector<SparseTerm> out(nt);
  for (int i = 0; i < nt; ++i) out[i] = SparseTerm{terms[i].name, terms[i].effect, 0.0, 0.0, false};
  for (int iter = 0; iter < nt; ++iter) {
    std::vector<int> cols;
    for (int i = 0; i < nt; ++i) {
      if (active[i]) cols.push_back(i);
    }
    if (cols.empty() || rows.size() <= cols.size()) break;
    Eigen::MatrixXd a(rows.size(), cols.size());
    Eigen::VectorXd b(rows.size());
    for (std::size_t r = 0; r < rows.size(); ++r) {
      for (std::size_t j = 0; j < cols.size(); ++j) a(r, j) = rows[r][cols[j]];
      b(r) = rhs[r];
    }
    const Eigen::MatrixXd ata = a.transpose() * a;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(ata, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::VectorXd sv = svd.singularValues();
    Eigen::VectorXd inv(cols.size());
    for (int j = 0; j < static_cast<int>(cols.size()); ++j) inv(j) = sv(j) > 1e-10 * sv(0) ? 1.0 / sv(j) : 0.0;
    const Eigen::MatrixXd cov = svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
    const Eigen::VectorXd coef = cov * a.transpose() * b;
    const double dof = std::max(1.0, static_cast<double>(rows.size() - cols.size()));
    const double s2 = std::max(1.0, (a * coef - b).squaredNorm() / dof);
    bool dropped = false;
    int weakest = -1;
    double weakest_z = 1e300;
    for (std::size_t j = 0; j < cols.size(); ++j) {
      const double sd = std::sqrt(std::max(1e-300, cov(j, j) * s2));
      out[cols[j]].coefficient = coef(j);
      out[cols[j]].std = sd;
      const double z = std::abs(coef(j)) / sd;
      if (z < weakest_z) weakest_z = z, weakest = cols[j];
    }
    // Drop the weakest term below the threshold, one at a time (stepwise STLSQ).
    if (weakest >= 0 && weakest_z < 3.0) {
      active[weakest] = false;
      out[weakest].coefficient = 0.0;
      dropped = true;
    }
    if (!dropped) break;
  }
  std::string v;
  for (int i = 0; i < nt; ++i) {
    out[i].active = active[i] && out[i].coefficient != 0.0;
    // A "loss" with a negative coefficient is a heat gain: not physical for these terms.
    if (out[i].active && i <= 1 && out[i].coefficient < 0.0) out[i].active = false;
    if (out[i].active && i != 4) v += (v.empty() ? "" : "+") + std::string(out[i].effect);
  }
  *verdict = v.empty() ? "none" : v;
  return out;
}


// Upper-tail quantile of the χ² distribution for a normal quantile z (Wilson–Hilferty).
double Chi2Quantile(double dof, double z) {
  const double a = 2.0 / (9.0 * dof);
  return dof * std::pow(std::max(0.0, 1.0 - a + z * std::sqrt(a)), 3);
}

// GLS λ of one condition without bounds, and its σ (1/|W u| for the whitened unit response u).
std::pair<double, double> ConditionLambda(const ConditionData& d, const ConditionResponse& r) {
  const double lambda = OptimalLambda({&d}, {&r}, -std::numeric_limits<double>::max(),
                                      std::numeric_limits<double>::max());
  double uu = 0.0;
  for (double z : Whiten(d, r.unit_K)) uu += z * z;
  return {lambda, uu > 0.0 ? 1.0 / std::sqrt(uu) : std::numeric_limits<double>::infinity()};
}

// The energy bound of every condition (empty when the model does not give drive power, dissipated
// power and heat capacity, e.g. a stand-in model). A condition exceeds it only beyond 2σ of its
// reading: λ_required − 2σ > 1, or the stored heat less 2σ more than the drive's work.
std::vector<EnergyBound> EnergyBounds(const std::vector<ConditionData>& data,
                                      const std::vector<ConditionResponse>& rs) {
  std::vector<EnergyBound> out;
  for (std::size_t c = 0; c < data.size(); ++c) {
    const ConditionData& d = data[c];
    const ConditionResponse& r = rs[c];
    const double t = d.condition.time_s.empty() ? 0.0 : d.condition.time_s.back();
    const bool known = std::isfinite(r.drive_power_W) && r.drive_power_W > 0.0 &&
                       std::isfinite(r.dissipated_power_W) && r.dissipated_power_W > 0.0 &&
                       std::isfinite(r.heat_capacity_J_K) && r.heat_capacity_J_K > 0.0 && t > 0.0;
    if (!known) return {};
    EnergyBound b;
    b.condition = d.condition.name;
    b.drive_power_W = r.drive_power_W;
    b.dissipated_power_W = r.dissipated_power_W;
    b.heat_capacity_J_K = r.heat_capacity_J_K;
    b.stored_heat_J = r.heat_capacity_J_K * d.rise_K.back();
    b.lambda_lossless = b.stored_heat_J / (r.dissipated_power_W * t);
    const auto [lambda, lambda_std] = ConditionLambda(d, r);
    b.lambda_required = lambda;
    b.drive_fraction = b.stored_heat_J / (r.drive_power_W * t);
    const double heat_low = r.heat_capacity_J_K * (d.rise_K.back() - 2.0 * d.sigma_K.back());
    b.exceeded = lambda - 2.0 * lambda_std > 1.0 || heat_low > r.drive_power_W * t;
    out.push_back(b);
  }
  return out;
}

// How the baseline's residual looks (for a gap no candidate explains): where, when, and whether one
// λ per condition removes it (a scale error across conditions) or not (a shape error).
ResidualSignature Signature(const std::vector<ConditionData>& data, const std::vector<ConditionResponse>& rs,
                            const std::vector<ConditionWhere>& where, double chi2_shared, int n_points) {
  ResidualSignature sig;
  sig.chi2_shared_lambda = chi2_shared;
  for (std::size_t c = 0; c < data.size(); ++c) {
    const ConditionData& d = data[c];
    const double lambda = ConditionLambda(d, rs[c]).first;
    sig.lambda_per_condition.push_back(lambda);
    std::vector<double> res(d.rise_K.size());
    for (std::size_t i = 0; i < res.size(); ++i) res[i] = d.rise_K[i] - rs[c].offset_K[i] - lambda * rs[c].unit_K[i];
    for (double z : Whiten(d, res)) sig.chi2_lambda_per_condition += z * z;
  }
  const auto& l = sig.lambda_per_condition;
  const double mean = std::accumulate(l.begin(), l.end(), 0.0) / static_cast<double>(l.size());
  double var = 0.0;
  for (double v : l) var += (v - mean) * (v - mean);
  sig.lambda_cv = mean > 0.0 && l.size() > 1 ? std::sqrt(var / static_cast<double>(l.size() - 1)) / mean : 0.0;
  std::set<std::string> timings;
  for (const ConditionWhere& w : where) {
    if (w.chi2_p_value >= 0.01) continue;
    sig.conditions.push_back(w.condition);
    timings.insert(w.signature == "early_slope" ? "early" : w.signature == "late_drift" ? "late" : "curvature");
  }
  sig.timing = timings.empty() ? "none" : timings.size() == 1 ? *timings.begin() : "mixed";
  const double nc = static_cast<double>(data.size());
  const double excess_shared = chi2_shared - std::max(1.0, n_points - 1.0);
  const double dof_per = std::max(1.0, n_points - nc);
  const double excess_per = sig.chi2_lambda_per_condition - dof_per;
  if (Chi2PValue(sig.chi2_lambda_per_condition, dof_per) > 0.01) {
    sig.kind = "scale";
  } else if (excess_per < 0.5 * excess_shared) {
    sig.kind = "mixed";
  } else {
    sig.kind = "shape";
  }
  std::ostringstream t;
  t.precision(3);
  if (sig.conditions.empty()) {
    t << "no condition alone misfits significantly, the misfit is spread over all";
  } else {
    t << "the misfit lies in ";
    for (std::size_t i = 0; i < sig.conditions.size(); ++i) t << (i ? ", " : "") << sig.conditions[i];
    t << " (" << (sig.timing == "early"       ? "early: the initial slope"
                  : sig.timing == "late"      ? "late: a drift that grows with time"
                  : sig.timing == "curvature" ? "a curvature or asymptote"
                                              : "different shapes in different conditions")
      << ")";
  }
  t << "; one lambda per condition leaves chi2 = " << sig.chi2_lambda_per_condition << " for " << dof_per
    << " degrees of freedom (one shared lambda: " << chi2_shared << "), ";
  if (sig.kind == "scale") {
    t << "so it is a scale error across conditions (the shapes are right, the conditions disagree on lambda";
  } else if (sig.kind == "mixed") {
    t << "so it is partly a scale error across conditions, partly a shape error within them (lambda";
  } else {
    t << "so it is a shape error within the conditions, not a scale error (lambda";
  }
  t << " per condition: ";
  for (std::size_t c = 0; c < data.size(); ++c) t << (c ? ", " : "") << data[c].condition.name << " " << l[c];
  t << "; CV " << 100.0 * sig.lambda_cv << " %)";
  sig.text = t.str();
  return sig;
}

}  // namespace

const char* ToString(FlagKind kind) {
  switch (kind) {
    case FlagKind::kFormNotDetermined: return "form_not_determined";
    case FlagKind::kNotIdentifiable: return "not_identifiable";
    case FlagKind::kCorrelated: return "correlated";
    case FlagKind::kOutsidePlausibleRange: return "outside_plausible_range";
    case FlagKind::kPointOutsidePlausibleRange: return "point_outside_plausible_range";
    case FlagKind::kAtSearchBound: return "at_search_bound";
    case FlagKind::kLambdaAtBound: return "lambda_at_bound";
    case FlagKind::kAbsorbedByLambda: return "absorbed_by_lambda";
  }
  return "unknown";
}

const char* ToString(VerdictKind kind) {
  switch (kind) {
    case VerdictKind::kEffect: return "effect";
    case VerdictKind::kNoGap: return "no_gap";
    case VerdictKind::kUnexplained: return "unexplained";
    case VerdictKind::kEnergy: return "energy_bound";
  }
  return "unknown";
}

bool CandidateResult::Has(FlagKind kind) const {
  return std::any_of(flags.begin(), flags.end(), [kind](const CandidateFlag& f) { return f.kind == kind; });
}

const std::vector<std::string>& CandidateEffects() {
  static const std::vector<std::string> c = {"convection", "wall_heating", "radiation", "camera_gain",
                                             "ambient_drift"};
  return c;
}

void SetEffectParameter(solver::EffectsConfig& fx, const std::string& key, double value) {
  if (key == "convection.h_W_m2K") {
    fx.convection.enabled = true;
    fx.convection.model = "fixed";
    fx.convection.h_W_m2K = value;
  } else if (key == "convection.exposed_fraction") {
    fx.convection.enabled = true;
    fx.convection.model = "ranz_marshall";
    fx.convection.exposed_fraction = value;
  } else if (key == "wall_heating.heat_capacity_J_K") {
    fx.wall_heating.enabled = true;
    fx.wall_heating.heat_capacity_J_K = value;
  } else if (key == "wall_heating.loss_W_K") {
    fx.wall_heating.enabled = true;
    fx.wall_heating.loss_W_K = value;
  } else if (key == "radiation.emissivity") {
    fx.radiation.enabled = true;
    fx.radiation.emissivity = value;
  } else if (key == "ambient_drift.K_per_h") {
    fx.ambient_drift.enabled = true;
    fx.ambient_drift.K_per_h = value;
  } else if (key == "camera_gain.factor") {
    fx.camera_gain.enabled = true;
    fx.camera_gain.factor = value;
  } else {
    throw UsageError("unknown effect parameter `" + key + "`");
  }
}

std::string DiagnosisOptions::Validate() const {
  for (const auto& c : candidates) {
    const auto& known = CandidateEffects();
    if (std::find(known.begin(), known.end(), c) == known.end()) return "unknown candidate effect `" + c + "`";
  }
  if (max_evaluations_per_fit < 10) return "max_evaluations_per_fit must be at least 10";
  return {};
}

DiagnosisOptions DiagnosisOptionsFromJob(const Job& job) {
  DiagnosisOptions o;
  o.candidates = job.spec.diagnosis.candidates;
  o.pairs = job.spec.diagnosis.pairs;
  o.max_evaluations_per_fit = job.spec.diagnosis.max_evaluations_per_fit;
  o.min_delta_aicc = job.spec.diagnosis.min_delta_aicc;
  o.min_holdout_gain = job.spec.diagnosis.min_holdout_gain;
  o.min_gap_shrink = job.spec.diagnosis.min_gap_shrink;
  o.threads = job.spec.algorithm.threads;
  return o;
}

void Diagnose(const DiagnosisOptions& options, const DiagnosisProblem& calibrated, DiagnosisSummary* summary) {
  if (summary == nullptr) throw UsageError("Diagnose: summary is null");
  if (const std::string why = options.Validate(); !why.empty()) throw UsageError("diagnosis: " + why);
  if (calibrated.model == nullptr || calibrated.data.empty()) throw UsageError("diagnosis: no model or no data");
  const auto start = std::chrono::steady_clock::now();
  // The model's packing spread at the calibrated mechanics, held for every candidate fit (one
  // covariance for all of them, so their χ² and AICc compare).
  DiagnosisProblem problem = calibrated;
  if (problem.model->Packings() > 1) {
    std::vector<ConditionResponse> at_theta;
    for (const ConditionData& d : problem.data)
      at_theta.push_back(problem.model->Evaluate(problem.theta, d.condition, problem.baseline));
    HoldModelVariance(problem.data, at_theta);
  }
  *summary = DiagnosisSummary{};
  DiagnosisSummary& s = *summary;
  for (const auto& d : problem.data) s.conditions.push_back(d.condition.name);
  const int n_points = InformativePoints(problem.data);
  s.points = n_points;
  Fitter fitter(problem, options.max_evaluations_per_fit);

  // Baseline: the calibrated model, one λ for all conditions.
  s.baseline = Evaluate(problem, fitter, "", n_points);
  s.baseline_lambda_per_condition = s.baseline.lambda_per_condition;
  s.baseline_lambda_cv = s.baseline.lambda_cv;
  const std::vector<ConditionResponse> base_rs = fitter.Responses({}, {}, AllConditions(problem.data.size()));
  {
    const auto& rs = base_rs;
    std::vector<std::vector<double>> model;
    for (std::size_t c = 0; c < problem.data.size(); ++c) {
      model.push_back(rs[c].RiseAt(s.baseline.lambda));
      s.where.push_back(Where(problem.data[c], model.back(), s.baseline.chi2_per_condition[c]));
    }
    s.sparse = SparseRegression(problem.data, model, &s.sparse_verdict);
  }

  // Candidates alone, then pairs (camera gain excluded from pairs: it only rescales λ).
  std::vector<std::string> effects = options.candidates;
  if (options.pairs) {
    for (std::size_t i = 0; i < options.candidates.size(); ++i) {
      for (std::size_t j = i + 1; j < options.candidates.size(); ++j) {
        if (options.candidates[i] == "camera_gain" || options.candidates[j] == "camera_gain") continue;
        effects.push_back(options.candidates[i] + "+" + options.candidates[j]);
      }
    }
  }
  std::vector<CandidateResult> results(effects.size());
  std::vector<std::string> errors(effects.size());
  const int threads = std::max(1, options.threads);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) if (threads > 1)
  for (int i = 0; i < static_cast<int>(effects.size()); ++i) {
    try {
      results[i] = Evaluate(problem, fitter, effects[i], n_points);
    } catch (const std::exception& e) {
      errors[i] = effects[i] + ": " + e.what();
    }
  }
  for (const auto& e : errors) {
    if (!e.empty()) throw RuntimeFailure("diagnosis: " + e);
  }
  const double base_rmse = s.baseline.rmse_K, base_hold = s.baseline.holdout_rmse_K;
  double min_aicc = s.baseline.aicc;
  // The RMSE a perfect model leaves (information; the shrink is taken on the whitened χ²).
  double noise2 = 0.0;
  int noise_n = 0;
  for (const auto& d : problem.data) {
    for (std::size_t k = 0; k < d.rise_K.size(); ++k) {
      if (d.condition.time_s[k] > 0.0) noise2 += d.sigma_K[k] * d.sigma_K[k], ++noise_n;
    }
  }
  s.noise_rms_K = std::sqrt(noise2 / std::max(1, noise_n));
  // The gap is the smooth misfit beyond the noise, in units of the measured σ (SmoothChi2): in
  // the m = 3 shapes per condition, noise alone leaves m, and a right model with k fitted numbers
  // (smooth shapes themselves) leaves m − k, so gap² = max(0, smooth χ² − (m − k)) estimates the
  // whitened squared distance of the model from the true curve. Held out, nothing is fitted to
  // the predicted condition and the floor is m.
  int shapes = 0;
  for (const auto& d : problem.data) shapes += GapShapes(d);
  auto gap = [&](double chi2, double floor) { return std::sqrt(std::max(0.0, chi2 - floor)); };
  auto shrink = [](double before, double after) { return before > 0.0 ? 100.0 * (1.0 - after / before) : 0.0; };
  s.baseline.gap_sigma = gap(s.baseline.smooth_chi2, shapes - 1.0);
  s.baseline.holdout_gap_sigma = gap(s.baseline.holdout_smooth_chi2, shapes);
  for (auto& r : results) {
    r.delta_aicc = r.aicc - s.baseline.aicc;
    r.rmse_shrink_percent = base_rmse > 0.0 ? 100.0 * (1.0 - r.rmse_K / base_rmse) : 0.0;
    r.gap_sigma = gap(r.smooth_chi2, shapes - 1.0 - static_cast<double>(r.params.size()));
    r.holdout_gap_sigma = gap(r.holdout_smooth_chi2, shapes);
    r.shrink_percent = shrink(s.baseline.gap_sigma, r.gap_sigma);
    r.holdout_shrink_percent = shrink(s.baseline.holdout_gap_sigma, r.holdout_gap_sigma);
    min_aicc = std::min(min_aicc, r.aicc);
  }
  // Akaike weights over the baseline and every candidate, relative to the best (no overflow).
  double wsum = std::exp(-0.5 * (s.baseline.aicc - min_aicc));
  for (const auto& r : results) wsum += std::exp(-0.5 * (r.aicc - min_aicc));
  for (auto& r : results) r.akaike_weight = std::exp(-0.5 * (r.aicc - min_aicc)) / wsum;
  s.baseline.akaike_weight = std::exp(-0.5 * (s.baseline.aicc - min_aicc)) / wsum;
  std::stable_sort(results.begin(), results.end(),
                   [](const CandidateResult& a, const CandidateResult& b) { return a.aicc < b.aicc; });
  s.ranking = results;

  // Verdict: a gap must exist, and the effect must earn its place by AICc, by held-out error,
  // and by being physically plausible; a second effect must earn its place again.
  const double dof = std::max(1, n_points - 1);
  const double p_base = Chi2PValue(s.baseline.chi2, dof);
  auto eligible = [&](const CandidateResult& r) {
    return r.identifiable && r.plausible && r.delta_aicc <= -options.min_delta_aicc &&
           r.holdout_shrink_percent >= 100.0 * options.min_holdout_gain;
  };
  const CandidateResult* single = nullptr;
  const CandidateResult* pair = nullptr;
  auto is_pair = [](const CandidateResult& r) { return r.effect.find('+') != std::string::npos; };
  for (const auto& r : s.ranking) {
    if (!eligible(r)) continue;
    if (!is_pair(r) && !single) single = &r;
    if (is_pair(r) && !pair) pair = &r;
  }
  // Within 2 in AICc the data do not choose; a candidate whose point estimates are physical is
  // then preferred to one that is physical only within its interval.
  auto prefer_physical = [&](const CandidateResult* best) {
    if (best == nullptr || best->point_plausible) return best;
    for (const auto& r : s.ranking) {
      if (eligible(r) && is_pair(r) == is_pair(*best) && r.point_plausible && r.aicc < best->aicc + 2.0) return &r;
    }
    return best;
  };
  single = prefer_physical(single);
  pair = prefer_physical(pair);
  std::ostringstream reason;
  reason.precision(3);
  s.energy = EnergyBounds(problem.data, base_rs);
  s.signature = Signature(problem.data, base_rs, s.where, s.baseline.chi2, n_points);
  // The smallest smooth gap these data would detect: the smooth χ² beyond its noise floor at p = 0.01.
  s.detectable_gap_sigma = std::sqrt(std::max(0.0, Chi2Quantile(shapes, 2.326) - (shapes - 1.0)));
  s.detectable_gap_K = s.detectable_gap_sigma * s.noise_rms_K;
  std::vector<const EnergyBound*> over;
  for (const EnergyBound& b : s.energy)
    if (b.exceeded) over.push_back(&b);
  auto unexplained = [&](const char* lead) {
    s.verdict = "none";
    s.verdict_kind = VerdictKind::kUnexplained;
    reason << "unexplained: " << lead << "; " << s.signature.text;
  };
  if (!over.empty()) {
    // No thermal effect can add heat the drive did not deliver: a loss only asks for more.
    s.verdict = "none";
    s.verdict_kind = VerdictKind::kEnergy;
    reason << "energy bound: the measured heating needs more heat than the drum delivers in ";
    for (std::size_t i = 0; i < over.size(); ++i) {
      const EnergyBound& b = *over[i];
      reason << (i ? "; " : "") << b.condition << " (lambda " << b.lambda_required << " of the bed's dissipation, "
             << 100.0 * b.drive_fraction << " % of the drive's work stored as heat even with no loss)";
    }
    reason << ": the gap is in the mechanics (too little dissipation: friction, restitution, speed, fill) or in the "
              "measurement (emissivity, reflected temperature, camera gain), not in the thermal model";
  } else if (p_base > 0.01 && !single && !pair) {
    // The overall χ² test of the baseline is weak against a specific alternative: a candidate that
    // clears min_delta_aicc is itself a likelihood-ratio test at the 0.1 % level or below.
    s.verdict = "none";
    s.verdict_kind = VerdictKind::kNoGap;
    reason << "no gap to explain: the baseline is consistent with the measured spread (chi2 = " << s.baseline.chi2
           << " for " << n_points << " points, p = " << p_base << ") and no candidate improves it by "
           << options.min_delta_aicc << " in AICc; an effect smaller than a smooth deviation of "
           << s.detectable_gap_sigma << " sigma of the mean curves (about " << s.detectable_gap_K
           << " K) is too small to see in these data";
  } else if (!single && !pair) {
    std::ostringstream lead;
    lead.precision(3);
    lead << "a gap exists (chi2 = " << s.baseline.chi2 << " for " << n_points << " points, p = " << p_base
         << ") and no candidate explains it: none is plausible, identifiable, better by " << options.min_delta_aicc
         << " in AICc and shrinks the held-out gap by " << 100.0 * options.min_holdout_gain << " %";
    unexplained(lead.str().c_str());
  } else {
    // A second effect is searched for when the first leaves a significant χ² excess of its own
    // (it explains part of the gap only); it must then be better by AICc. Without such an excess
    // a pair has to beat the single by min_delta_aicc, the same bar the single cleared.
    const double p_single =
        single ? Chi2PValue(single->chi2, std::max(1.0, n_points - 1.0 - static_cast<double>(single->params.size())))
               : 0.0;
    const bool excess_left = single && p_single <= 0.01;
    const bool take_pair = pair && (!single || pair->aicc < single->aicc - options.min_delta_aicc ||
                                    (excess_left && pair->aicc < single->aicc - 2.0));
    if (take_pair) {
      s.verdict = pair->effect;
      reason << pair->effect << ": delta AICc " << pair->delta_aicc << ", held-out RMSE " << pair->holdout_rmse_K
             << " K vs " << base_hold << " K, gap shrunk " << pair->shrink_percent << " %";
      if (single) {
        reason << "; better than " << single->effect << " alone by " << single->aicc - pair->aicc << " in AICc";
        if (excess_left) reason << " (which leaves chi2 = " << single->chi2 << ", p = " << p_single << ")";
      }
    } else {
      s.verdict = single->effect;
      reason << single->effect << ": delta AICc " << single->delta_aicc << ", held-out RMSE " << single->holdout_rmse_K
             << " K vs " << base_hold << " K, gap shrunk " << single->shrink_percent << " %";
      if (excess_left) {
        reason << "; it leaves a significant excess (chi2 = " << single->chi2 << ", p = " << p_single
               << ") that no plausible pair explains";
      }
    }
    // The chosen model must itself fit: one that the data still reject (p < 0.001) removes part of
    // the gap only, and naming it would attribute the rest of the gap to it.
    const CandidateResult& chosen = take_pair ? *pair : *single;
    const double p_chosen =
        Chi2PValue(chosen.chi2, std::max(1.0, n_points - 1.0 - static_cast<double>(chosen.params.size())));
    std::ostringstream why;
    why.precision(3);
    if (p_chosen < 1e-3) {
      why << "leaves a misfit the data reject (chi2 = " << chosen.chi2 << ", p = " << p_chosen << ")";
    } else if (chosen.shrink_percent < 100.0 * options.min_gap_shrink) {
      why << "removes only " << chosen.shrink_percent << " % of the gap (a cause removes at least "
          << 100.0 * options.min_gap_shrink << " %)";
    } else if (chosen.Has(FlagKind::kAtSearchBound)) {
      why << "needs a parameter at the bound of its search range to do so (it bends to mimic another shape)";
    } else if (chosen.lambda_homogeneity_p < 1e-3) {
      why << "still leaves the conditions disagreeing on lambda (one lambda per condition improves chi2 by "
          << chosen.chi2 - chosen.chi2_lambda_per_condition << " for " << s.conditions.size() - 1
          << " more parameters, p = " << chosen.lambda_homogeneity_p << ")";
    }
    if (!why.str().empty()) {
      // The best of the candidates explains part of the gap at most: it is named as partial, never
      // as the verdict, and the residual's signature says what the rest looks like.
      s.partial = chosen.effect;
      s.partial_shrink_percent = chosen.shrink_percent;
      const std::string lead = "the best candidate, " + chosen.effect + ", " + why.str() +
                               ", so the gap (or its rest) has a cause outside the candidates";
      reason.str("");
      unexplained(lead.c_str());
    } else {
      s.verdict_kind = VerdictKind::kEffect;
    }
  }
  if (s.verdict_kind == VerdictKind::kEffect) {
    const CandidateResult* chosen = nullptr;
    for (const auto& r : s.ranking) {
      if (r.effect == s.verdict) chosen = &r;
    }
    bool second_named = false;
    for (const auto& r : s.ranking) {
      if (!chosen || &r == chosen) continue;
      const bool contains = r.effect.find(s.verdict) != std::string::npos;
      const auto magnitude = std::find_if(r.flags.begin(), r.flags.end(), [](const CandidateFlag& f) {
        return f.kind == FlagKind::kOutsidePlausibleRange;
      });
      if (eligible(r) && std::abs(r.aicc - chosen->aicc) < 2.0 && !contains) {
        // A runner-up within 2 in AICc is as good an explanation: the data cannot tell them apart.
        reason << "; " << r.effect << " explains the data about as well (|dAICc| < 2): indistinguishable here";
      } else if (contains && !second_named && r.plausible && r.identifiable && r.aicc < chosen->aicc + 2.0) {
        second_named = true;
        reason << "; " << r.effect << " fits about as well (dAICc " << r.aicc - chosen->aicc
               << "): a second effect is neither required nor excluded";
      } else if (!contains && !is_pair(r) && std::abs(r.chi2 - chosen->chi2) < 1.0 && magnitude != r.flags.end()) {
        // Same curves (fixed-h convection and linearised radiation), told apart by magnitude only.
        reason << "; " << r.effect << " gives the same curves but is ruled out by magnitude (" << magnitude->text
               << ")";
      }
    }
  }
  s.verdict_reason = reason.str();
  s.notes.push_back(
      "camera_gain: a gain on the measured rise multiplies the curve exactly as lambda does, so temperature data "
      "cannot detect it (the fitted lambda absorbs it: lambda_fit = gain x lambda); check the emissivity setting or "
      "compare with a thermocouple");
  s.notes.push_back(
      "convection is fitted with a fixed h and with the Ranz-Marshall h of each particle's speed, and the better "
      "form is kept (convection_model). Fixed-h convection and linearised radiation are both losses proportional to "
      "T - T_ambient over the exposed surface: their curves differ only through the magnitude, and the ranking "
      "between them rests on the plausible ranges of h and emissivity. The Ranz-Marshall loss grows with the drum "
      "speed, so the rpm series separates it from radiation");
  {
    std::ostringstream n;
    n.precision(3);
    n << "lambda per condition (baseline) has CV " << 100.0 * s.baseline_lambda_cv
      << " %: a right model fits all conditions with one lambda";
    s.notes.push_back(n.str());
  }
  s.evaluations = fitter.evaluations();
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

namespace {

nlohmann::json CandidateJson(const CandidateResult& r, const std::vector<std::string>& conditions) {
  nlohmann::json j;
  j["effect"] = r.effect;
  j["delta_aicc"] = r.delta_aicc;
  j["aicc"] = r.aicc;
  j["akaike_weight"] = r.akaike_weight;
  j["holdout_rmse_K"] = r.holdout_rmse_K;
  j["rmse_K"] = r.rmse_K;
  j["chi2"] = r.chi2;
  j["shrink_percent"] = r.shrink_percent;
  j["rmse_shrink_percent"] = r.rmse_shrink_percent;
  j["holdout_shrink_percent"] = r.holdout_shrink_percent;
  j["gap_sigma"] = r.gap_sigma;
  j["smooth_chi2"] = r.smooth_chi2;
  j["holdout_smooth_chi2"] = r.holdout_smooth_chi2;
  j["holdout_chi2"] = r.holdout_chi2;
  j["holdout_gap_sigma"] = r.holdout_gap_sigma;
  j["chi2_lambda_per_condition"] = r.chi2_lambda_per_condition;
  j["lambda_homogeneity_p"] = r.lambda_homogeneity_p;
  nlohmann::json params = nlohmann::json::object();
  for (const auto& p : r.params) {
    params[p.key] = {{"value", p.value}, {"std", p.std}};
    if (p.log_scale) params[p.key]["std_ln"] = p.std_ln;
    params[p.key]["interval_2sigma"] = {p.lower_2sigma, p.upper_2sigma};
  }
  j["params"] = params;
  j["lambda"] = r.lambda;
  j["lambda_std"] = r.lambda_std;
  j["lambda_cv"] = r.lambda_cv;
  nlohmann::json per = nlohmann::json::object();
  for (std::size_t c = 0; c < conditions.size() && c < r.rmse_per_condition.size(); ++c) {
    per[conditions[c]] = {{"rmse_K", r.rmse_per_condition[c]},
                          {"chi2", r.chi2_per_condition[c]},
                          {"lambda", r.lambda_per_condition[c]},
                          {"holdout_rmse_K", c < r.holdout_rmse_per_condition.size() ? r.holdout_rmse_per_condition[c]
                                                                                      : 0.0}};
  }
  j["per_condition"] = per;
  j["plausible"] = r.plausible;
  j["point_plausible"] = r.point_plausible;
  j["identifiable"] = r.identifiable;
  nlohmann::json flags = nlohmann::json::array(), kinds = nlohmann::json::array();
  for (const CandidateFlag& f : r.flags) flags.push_back(f.text), kinds.push_back(ToString(f.kind));
  j["flags"] = flags;
  j["flag_kinds"] = kinds;
  j["evaluations"] = r.evaluations;
  if (!r.convection_model.empty()) j["convection_model"] = r.convection_model;
  return j;
}

}  // namespace

nlohmann::json DiagnosisSummary::ToJson() const {
  nlohmann::json j;
  j["conditions"] = conditions;
  j["points"] = points;
  nlohmann::json base;
  nlohmann::json rmse = nlohmann::json::object(), chi2 = nlohmann::json::object(), lam = nlohmann::json::object();
  for (std::size_t c = 0; c < conditions.size(); ++c) {
    rmse[conditions[c]] = baseline.rmse_per_condition[c];
    chi2[conditions[c]] = baseline.chi2_per_condition[c];
    lam[conditions[c]] = baseline_lambda_per_condition[c];
  }
  base["rmse_K"] = rmse;
  base["chi2"] = chi2;
  base["lambda"] = lam;
  base["lambda_shared"] = baseline.lambda;
  base["lambda_shared_std"] = baseline.lambda_std;
  base["lambda_cv"] = baseline_lambda_cv;
  base["rmse_total_K"] = baseline.rmse_K;
  base["chi2_total"] = baseline.chi2;
  base["aicc"] = baseline.aicc;
  base["holdout_rmse_K"] = baseline.holdout_rmse_K;
  base["noise_rms_K"] = noise_rms_K;
  base["gap_sigma"] = baseline.gap_sigma;
  base["holdout_chi2"] = baseline.holdout_chi2;
  base["holdout_gap_sigma"] = baseline.holdout_gap_sigma;
  base["smooth_chi2"] = baseline.smooth_chi2;
  base["holdout_smooth_chi2"] = baseline.holdout_smooth_chi2;
  nlohmann::json hold = nlohmann::json::object();
  for (std::size_t c = 0; c < conditions.size() && c < baseline.holdout_rmse_per_condition.size(); ++c) {
    hold[conditions[c]] = baseline.holdout_rmse_per_condition[c];
  }
  base["holdout_rmse_per_condition_K"] = hold;
  j["baseline"] = base;
  nlohmann::json where_j = nlohmann::json::object();
  for (const auto& w : where) {
    where_j[w.condition] = {{"signature", w.signature},
                            {"worst_window_s", {w.worst_window_start_s, w.worst_window_end_s}},
                            {"worst_window_rms_sigma", w.worst_window_rms_sigma},
                            {"chi2", w.chi2},
                            {"points", w.points},
                            {"p_value", w.chi2_p_value},
                            {"z_source", w.z_source},
                            {"z_curvature", w.z_curvature}};
  }
  j["where"] = where_j;
  nlohmann::json ranking_j = nlohmann::json::array();
  for (const auto& r : ranking) ranking_j.push_back(CandidateJson(r, conditions));
  j["ranking"] = ranking_j;
  j["verdict"] = verdict;
  j["verdict_kind"] = ToString(verdict_kind);
  j["verdict_reason"] = verdict_reason;
  if (!partial.empty()) j["partial"] = {{"effect", partial}, {"shrink_percent", partial_shrink_percent}};
  j["signature"] = {{"conditions", signature.conditions},
                    {"timing", signature.timing},
                    {"kind", signature.kind},
                    {"chi2_shared_lambda", signature.chi2_shared_lambda},
                    {"chi2_lambda_per_condition", signature.chi2_lambda_per_condition},
                    {"lambda_per_condition", signature.lambda_per_condition},
                    {"lambda_cv", signature.lambda_cv},
                    {"text", signature.text}};
  nlohmann::json energy_j = nlohmann::json::array();
  for (const EnergyBound& b : energy) {
    energy_j.push_back({{"condition", b.condition},
                        {"drive_power_W", b.drive_power_W},
                        {"dissipated_power_W", b.dissipated_power_W},
                        {"heat_capacity_J_K", b.heat_capacity_J_K},
                        {"stored_heat_J", b.stored_heat_J},
                        {"lambda_lossless", b.lambda_lossless},
                        {"lambda_required", b.lambda_required},
                        {"drive_fraction", b.drive_fraction},
                        {"exceeded", b.exceeded}});
  }
  j["energy_bound"] = energy_j;
  j["detectable_gap_sigma"] = detectable_gap_sigma;
  j["detectable_gap_K"] = detectable_gap_K;
  nlohmann::json sparse_j = nlohmann::json::array();
  for (const auto& t : sparse) {
    sparse_j.push_back({{"term", t.term}, {"effect", t.effect}, {"coefficient", t.coefficient}, {"std", t.std},
                        {"active", t.active}});
  }
  j["sparse_regression"] = {{"terms", sparse_j}, {"verdict", sparse_verdict}};
  j["notes"] = notes;
  j["evaluations"] = evaluations;
  j["wall_s"] = wall_s;
  return j;
}

std::string DiagnosisSummary::ToMarkdown() const {
  std::ostringstream o;
  o.precision(3);
  o << "## Sim-to-real gap diagnosis\n\n";
  o << "**Verdict: " << verdict << "** (" << ToString(verdict_kind) << ") — " << verdict_reason << "\n\n";
  if (!energy.empty()) {
    o << "Energy bound (heat stored at the last reading against the drum's dissipation and drive work):\n\n"
         "| condition | drive power [W] | dissipated at lambda = 1 [W] | stored heat [J] | lambda without loss | "
         "lambda required | share of the drive's work | exceeded |\n|---|---|---|---|---|---|---|---|\n";
    for (const EnergyBound& b : energy) {
      o << "| " << b.condition << " | " << b.drive_power_W << " | " << b.dissipated_power_W << " | " << b.stored_heat_J
        << " | " << b.lambda_lossless << " | " << b.lambda_required << " | " << 100.0 * b.drive_fraction << " % | "
        << (b.exceeded ? "yes" : "no") << " |\n";
    }
    o << "\n";
  }
  o << "Baseline (shared lambda " << baseline.lambda << "): RMSE " << baseline.rmse_K << " K, chi2 " << baseline.chi2
    << " over " << points << " points, held-out RMSE " << baseline.holdout_rmse_K << " K, lambda CV "
    << 100.0 * baseline_lambda_cv << " %.\n\n";
  o << "| condition | signature | chi2 | lambda alone | worst window [s] |\n|---|---|---|---|---|\n";
  for (std::size_t c = 0; c < where.size(); ++c) {
    o << "| " << where[c].condition << " | " << where[c].signature << " | " << where[c].chi2 << " | "
      << baseline_lambda_per_condition[c] << " | " << where[c].worst_window_start_s << "-" << where[c].worst_window_end_s
      << " |\n";
  }
  o << "\n| rank | effect | dAICc | RMSE [K] | held-out RMSE [K] | shrink % | parameters | flags |\n"
       "|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < ranking.size(); ++i) {
    const auto& r = ranking[i];
    o << "| " << i + 1 << " | " << r.effect << " | " << r.delta_aicc << " | " << r.rmse_K << " | " << r.holdout_rmse_K
      << " | " << r.shrink_percent << " | ";
    for (const auto& p : r.params) o << p.key << " = " << p.value << " ± " << p.std << "; ";
    o << " | ";
    for (const auto& f : r.flags) o << f.text << "; ";
    o << " |\n";
  }
  o << "\nSparse regression (second opinion): " << sparse_verdict << "\n\n";
  for (const auto& n : notes) o << "- " << n << "\n";
  return o.str();
}

}  // namespace drumlab::calibration
