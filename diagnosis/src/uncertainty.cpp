// Uncertainty of a candidate's fit (calibration notes §6): σ from the Jacobian of the whitened
// residuals (λ included) and 2σ profile-likelihood intervals, which hold at a search bound and
// along curved valleys where the Jacobian σ does not.
#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <numeric>
#include <sstream>

#include <Eigen/Dense>

#include "internal.h"

namespace drumlab::diagnosis {

// Profile-likelihood interval of parameter `i` (calibration notes §6): the range of its search
// coordinate over which χ² minimised over the other parameters (and λ) stays within `delta` of
// the best fit `at`. Walked outwards from the fit in steps growing from 1/100 to 1/10 of the
// range, each inner fit started from the previous one's optimum; crossings interpolated in
// √Δχ² (linear in the distance for a quadratic profile). Unlike the Jacobian
// σ it holds at a search bound and along curved valleys. Returns {lower, upper} values.
std::pair<double, double> Fitter::ProfileInterval(const std::vector<ParamSpec>& specs, const Fit& at, int i,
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
        const double c = Chi2(specs, v, use);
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

// Uncertainty: Jacobian of the whitened residuals in (search coordinates z, λ), so log-scaled
// parameters get a multiplicative σ (std_ln) and the linear σ follows by dv/dz. A direction
// the data do not constrain (singular JᵀJ) has an infinite σ, not the pseudo-inverse's zero.
void EstimateUncertainty(const DiagnosisProblem& problem, const Fitter& fitter, const std::vector<ParamSpec>& specs,
                         const Fitter::Fit& fit, const std::vector<ConditionResponse>& rs, int n_points,
                         CandidateResult* out) {
  const std::size_t nc = problem.data.size();
  const std::vector<int> all = AllConditions(nc);
  auto residuals = [&](const std::vector<double>& values, double lambda) {
    const auto rr = fitter.Responses(specs, values, all);
    std::vector<double> r;
    for (std::size_t c = 0; c < nc; ++c) {
      const ConditionData& d = problem.data[c];
      for (double z : Whiten(d, RiseResidual(d, rr[c], lambda))) r.push_back(z);
    }
    return r;
  };
  const std::vector<double> r0 = residuals(fit.values, fit.lambda);
  // A prior is one more residual (v − prior)/σ, whose derivative in z is dv/dz / σ.
  std::vector<std::size_t> with_prior;
  for (std::size_t i = 0; i < specs.size(); ++i)
    if (specs[i].prior_std > 0.0) with_prior.push_back(i);
  const std::size_t m = r0.size() + with_prior.size(), q = specs.size() + 1;
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(m, q);
  for (std::size_t k = 0; k < with_prior.size(); ++k) {
    const std::size_t i = with_prior[k];
    jac(r0.size() + k, i) = UnitScale(specs[i], fit.values[i]) / specs[i].prior_std;
  }
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const double z0 = ToUnit(specs[i], fit.values[i]);
    const double zp = std::min(1.0, z0 + 1e-4), zm = std::max(0.0, z0 - 1e-4);
    std::vector<double> vp = fit.values, vm = fit.values;
    vp[i] = FromUnit(specs[i], zp);
    vm[i] = FromUnit(specs[i], zm);
    const auto rp = residuals(vp, fit.lambda), rm = residuals(vm, fit.lambda);
    for (std::size_t j = 0; j < r0.size(); ++j) jac(j, i) = (rp[j] - rm[j]) / (zp - zm);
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
    out->params.push_back(p);
  }
  out->lambda_std = std::sqrt(std::max(0.0, cov(q - 1, q - 1) * scale2));
  // 2σ profile intervals: Δχ² = 4, scaled like σ when the fit leaves χ²/dof > 1.
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const auto [lo, hi] = fitter.ProfileInterval(specs, fit, static_cast<int>(i), 4.0 * scale2);
    out->params[i].lower_2sigma = lo;
    out->params[i].upper_2sigma = hi;
  }
  if (singular && !specs.empty()) {
    out->identifiable = false;
    out->flags.push_back({FlagKind::kNotIdentifiable, "parameters not identifiable jointly with lambda (singular Jacobian)"});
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
        out->flags.push_back({FlagKind::kCorrelated, f.str()});
      }
    }
  }
}

}  // namespace drumlab::diagnosis
