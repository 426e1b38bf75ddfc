// Where and how the baseline misses the data (calibration notes §2 item 5, §6, §8): the residual
// signature of each condition, the smooth part of χ² the gap is measured on, the energy bound,
// the signature of an unexplained gap, and the integral-form sparse regression (second opinion).
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include <Eigen/Dense>

#include "drumlab/solver/effects.h"
#include "internal.h"

namespace drumlab::diagnosis {

// Upper tail of the χ² distribution (Wilson–Hilferty; plenty for a flag).
double Chi2PValue(double chi2, double dof) {
  if (dof <= 0.0) return 1.0;
  const double z = (std::cbrt(chi2 / dof) - (1.0 - 2.0 / (9.0 * dof))) / std::sqrt(2.0 / (9.0 * dof));
  return 0.5 * std::erfc(z / std::sqrt(2.0));
}

// Upper-tail quantile of the χ² distribution for a normal quantile z (Wilson–Hilferty).
double Chi2Quantile(double dof, double z) {
  const double a = 2.0 / (9.0 * dof);
  return dof * std::pow(std::max(0.0, 1.0 - a + z * std::sqrt(a)), 3);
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
  // The effects each term stands for come from the effect headers (RegressionTerms()).
  auto effects_with = [](const std::string& term) {
    std::string names;
    solver::Effects::ForEach([&]<class E>() {
      for (const std::string& t : E::RegressionTerms())
        if (t == term) names += (names.empty() ? "" : "|") + std::string(E::kName);
    });
    return names;
  };
  struct Term {
    const char* name;
    std::string effect;
  };
  const Term terms[] = {{"-(N/600) * int(dT dt)", effects_with("loss")},
                        {"-(N/600) * sqrt(rpm/35) * int(dT dt)", effects_with("speed_loss")},
                        {"t", effects_with("drift")},
                        {"(N/600) * int(int(dT dt) dt)", effects_with("wall")},
                        {"model rise (scale)", effects_with("scale") + "|lambda"}};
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
    // The curve is the camera ROI's rise, roi_share of the bed's (CameraView::curve_roi).
    b.stored_heat_J = r.heat_capacity_J_K * d.rise_K.back() / r.roi_share;
    b.lambda_lossless = b.stored_heat_J / (r.dissipated_power_W * t);
    const auto [lambda, lambda_std] = ConditionLambda(d, r);
    b.lambda_required = lambda;
    b.drive_fraction = b.stored_heat_J / (r.drive_power_W * t);
    const double heat_low = r.heat_capacity_J_K * (d.rise_K.back() - 2.0 * d.sigma_K.back()) / r.roi_share;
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
  sig.chi2_lambda_per_condition = Chi2WithConditionLambdas(data, rs, &sig.lambda_per_condition);
  const auto& l = sig.lambda_per_condition;
  sig.lambda_cv = CoefficientOfVariation(l);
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

}  // namespace drumlab::diagnosis
