// The uncertainty of the best point: the Jacobian's in (θ, λ), the response surface's profile from
// every logged evaluation, λ by the delta method with its windows' scatter (calibration notes
// §5.2, §8 item 7), and the identifiability warnings.
#include "uncertainty.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Dense>

#include "drumlab/calibration/residual.h"
#include "internal.h"

namespace drumlab::calibration {

namespace {

// Correlation matrix of an n×n covariance given as cov(i, j); 1 on the diagonal of a zero variance.
template <class Covariance>
std::vector<std::vector<double>> CorrelationOf(std::size_t n, const Covariance& cov) {
  std::vector<std::vector<double>> r(n, std::vector<double>(n, 0.0));
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const double d = std::sqrt(std::max(0.0, cov(i, i)) * std::max(0.0, cov(j, j)));
      r[i][j] = d > 0.0 ? cov(i, j) / d : (i == j ? 1.0 : 0.0);
    }
  }
  return r;
}

// The design of a quadratic in v = (x − best)/range/spread at `points`: per row 1, v_i and
// v_i v_j (i ≤ j); `pairs` receives the (i, j) of each quadratic column.
Eigen::MatrixXd QuadraticDesign(const std::vector<const EvaluationRecord*>& points, const std::vector<double>& best_x,
                                const std::vector<double>& range, const std::vector<double>& spread,
                                std::vector<std::pair<std::size_t, std::size_t>>* pairs = nullptr) {
  const std::size_t p = best_x.size(), m = points.size();
  Eigen::MatrixXd design(m, 1 + p + p * (p + 1) / 2);
  for (std::size_t k = 0; k < m; ++k) {
    std::size_t col = 0;
    design(k, col++) = 1.0;
    for (std::size_t i = 0; i < p; ++i, ++col) design(k, col) = (points[k]->x[i] - best_x[i]) / range[i] / spread[i];
    for (std::size_t i = 0; i < p; ++i) {
      for (std::size_t j = i; j < p; ++j, ++col) {
        design(k, col) = design(k, 1 + i) * design(k, 1 + j);
        if (k == 0 && pairs != nullptr) pairs->emplace_back(i, j);
      }
    }
  }
  return design;
}

// A quadratic response surface f ≈ c + gᵀv + Σ_{i≤j} q_ij v_i v_j in v = (x − best)/range,
// fitted to `points`, and the profile covariance it implies (see ProfileEstimate).
struct Surface {
  bool fitted = false;  // the points span a quadratic
  bool flat = false;
  Eigen::MatrixXd cov_v;          // range-normalised
  Eigen::VectorXd minimum_offset; // surface minimum − best, range-normalised (0 when not convex)
  std::vector<double> flat_direction;
};

Surface FitSurface(const std::vector<FittedParameter>& parameters, const std::vector<const EvaluationRecord*>& points,
                   const std::vector<double>& best_x) {
  const std::size_t p = parameters.size(), m = points.size();
  const std::size_t coefficients = 1 + p + p * (p + 1) / 2;
  Surface out;
  if (m < coefficients + 2) return out;
  // Columns scaled by the points' spread w for the conditioning of the fit (a converged search
  // clusters them tightly).
  std::vector<double> range(p), spread(p, 0.0);
  for (std::size_t i = 0; i < p; ++i) {
    range[i] = parameters[i].upper - parameters[i].lower;
    for (const EvaluationRecord* r : points) spread[i] = std::max(spread[i], std::abs(r->x[i] - best_x[i]) / range[i]);
    if (!(spread[i] > 0.0)) return out;  // no evaluation off the best point along this parameter
  }
  std::vector<std::pair<std::size_t, std::size_t>> quadratic;  // q coefficients -> (i, j)
  const Eigen::MatrixXd design = QuadraticDesign(points, best_x, range, spread, &quadratic);
  Eigen::VectorXd f(m), column_scale(coefficients);
  column_scale(0) = 1.0;
  for (std::size_t i = 0; i < p; ++i) column_scale(1 + i) = spread[i];
  for (std::size_t c = 0; c < quadratic.size(); ++c) {
    column_scale(1 + p + c) = spread[quadratic[c].first] * spread[quadratic[c].second];
  }
  for (std::size_t k = 0; k < m; ++k) f(k) = points[k]->objective;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(design, Eigen::ComputeThinU | Eigen::ComputeThinV);
  svd.setThreshold(1e-8);
  if (svd.rank() < static_cast<Eigen::Index>(coefficients)) return out;  // e.g. all points on one line
  out.fitted = true;
  const Eigen::VectorXd beta_scaled = svd.solve(f);
  const Eigen::VectorXd beta = (beta_scaled.array() / column_scale.array()).matrix();
  const double s2 = (f - design * beta_scaled).squaredNorm() / static_cast<double>(m - coefficients);
  const Eigen::MatrixXd beta_cov = s2 * column_scale.cwiseInverse().asDiagonal() *
                                   (design.transpose() * design).inverse() * column_scale.cwiseInverse().asDiagonal();
  Eigen::VectorXd g(p);
  Eigen::MatrixXd hessian(p, p);
  for (std::size_t i = 0; i < p; ++i) g(i) = beta(1 + i);
  for (std::size_t c = 0; c < quadratic.size(); ++c) {
    const auto [i, j] = quadratic[c];
    hessian(i, j) = hessian(j, i) = (i == j ? 2.0 : 1.0) * beta(1 + p + c);
  }
  const double box_variance = 1.0 / 12.0;  // a uniform spread over the whole range
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(hessian);
  out.cov_v = Eigen::MatrixXd::Zero(p, p);
  out.minimum_offset = Eigen::VectorXd::Zero(p);
  bool convex = true;
  for (std::size_t k = 0; k < p; ++k) {
    const Eigen::VectorXd v = eig.eigenvectors().col(k);
    // vᵀHv = Σ_{i≤j} a_ij q_ij with a_ii = 2 v_i², a_ij = 2 v_i v_j: its regression variance.
    Eigen::VectorXd a = Eigen::VectorXd::Zero(coefficients);
    for (std::size_t c = 0; c < quadratic.size(); ++c) {
      a(1 + p + c) = 2.0 * v(quadratic[c].first) * v(quadratic[c].second);
    }
    const double curvature = eig.eigenvalues()(k) - std::sqrt(std::max(0.0, a.dot(beta_cov * a)));
    convex = convex && eig.eigenvalues()(k) > 0.0;
    double variance = curvature > 0.0 ? 2.0 / curvature : box_variance;
    if (variance >= box_variance) {
      variance = box_variance;
      if (!out.flat) out.flat_direction.assign(v.data(), v.data() + p);
      out.flat = true;
    }
    out.cov_v += variance * v * v.transpose();
  }
  // The best evaluation is the surface's minimum plus noise: that offset is uncertainty too.
  if (convex) {
    out.minimum_offset = -eig.eigenvectors() * eig.eigenvalues().cwiseInverse().asDiagonal() *
                         eig.eigenvectors().transpose() * g;
  }
  return out;
}

}  // namespace

// Weighted residual vector r = (y - model)/σ (and the observables), and its Jacobian in
// (θ, λ), from responses at θ and at θ ± h (calibration notes §5.2, §8 item 7); then the profile
// from every evaluation (ProfileFromEvaluations). The larger σ of the two is reported.
void ComputeUncertainty(const Options& options, const Problem& problem, Evaluator& evaluator,
                        const std::vector<double>& x, const std::vector<double>& lambda, double objective,
                        Summary* summary, int threads) {
  const std::size_t p = problem.parameters.size();
  const std::size_t nc = problem.data.size();
  std::vector<std::string> names;
  for (const auto& par : problem.parameters) names.push_back(par.name);
  const bool shared = problem.lambda.mode == LambdaMode::kShared;
  const bool fixed = problem.lambda.mode == LambdaMode::kFixed;
  const std::size_t nl = fixed ? 0 : (shared ? 1 : nc);
  if (p + nl == 0) return;  // nothing fitted (fixed λ, no parameter): no uncertainty to give
  if (!fixed) {
    if (shared) names.push_back("lambda");
    for (std::size_t c = 0; !shared && c < nc; ++c) names.push_back("lambda_" + problem.data[c].condition.name);
  }
  // Residual vector at x with λ given (not re-projected: the joint Jacobian).
  auto residuals = [&](const std::vector<ConditionResponse>& rs) {
    std::vector<double> r;
    for (std::size_t c = 0; c < nc; ++c) {
      const auto& d = problem.data[c];
      for (double z : Whiten(d, RiseResidual(d, rs[c], lambda[c]))) r.push_back(z);
      for (const Observable& o : d.observables) {
        r.push_back(std::sqrt(problem.observable_weight) * ObservableResidual(o, rs[c], d.condition.name));
      }
    }
    return r;
  };
  auto responses_at = [&](const std::vector<double>& xx) -> std::vector<ConditionResponse> {
    auto e = evaluator.Get(xx, "jacobian", threads);
    if (!e || !e->record.ok) return {};
    if (e->responses.size() == nc) return e->responses;
    // Records without stored responses (MPI farm): ask the model directly (its mechanics cache
    // makes this cheap for points it has seen).
    return EvaluateEntry(problem, xx, threads, options.failure_penalty).responses;
  };
  const auto base = responses_at(x);
  if (base.empty()) {
    summary->warnings.push_back("uncertainty: the best point could not be re-evaluated");
    return;
  }
  const std::vector<double> r0 = residuals(base);
  const std::size_t m = r0.size();
  Eigen::MatrixXd jac(m, p + nl);
  for (std::size_t i = 0; i < p; ++i) {
    const auto& par = problem.parameters[i];
    const double h = options.uncertainty_step * (par.upper - par.lower);
    std::vector<double> xp = x, xm = x;
    xp[i] = std::min(par.upper, x[i] + h);
    xm[i] = std::max(par.lower, x[i] - h);
    const auto rp_resp = responses_at(xp);
    const auto rm_resp = responses_at(xm);
    if (rp_resp.empty() || rm_resp.empty()) {
      summary->warnings.push_back("uncertainty: a finite-difference point for " + par.name + " failed");
      return;
    }
    const auto rp = residuals(rp_resp);
    const auto rm = residuals(rm_resp);
    for (std::size_t k = 0; k < m; ++k) jac(k, i) = (rp[k] - rm[k]) / (xp[i] - xm[i]);
  }
  // λ columns are analytic: ∂r/∂λ_c = -u/σ on condition c, 0 on the observables. Without
  // `with_model`, σ leaves out the model's held sampling error (the measurement's part alone).
  auto lambda_columns = [&](bool with_model) {
    Eigen::MatrixXd cols = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(nl));
    std::size_t row = 0;
    for (std::size_t c = 0; c < nc; ++c) {
      ConditionData measurement_only;
      const ConditionData* d = &problem.data[c];
      if (!with_model) {
        measurement_only = *d;
        measurement_only.model_gain_variance = 0.0;
        d = &measurement_only;
      }
      const std::vector<double> wu = Whiten(*d, base[c].unit_K);
      for (std::size_t k = 0; k < d->rise_K.size(); ++k, ++row) {
        if (nl > 0) cols(static_cast<Eigen::Index>(row), static_cast<Eigen::Index>(shared ? 0 : c)) = -wu[k];
      }
      row += d->observables.size();
    }
    return cols;
  };
  jac.rightCols(static_cast<Eigen::Index>(nl)) = lambda_columns(true);
  const Eigen::MatrixXd jtj = jac.transpose() * jac;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(jtj, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd s = svd.singularValues();
  const std::size_t q = p + nl;
  Eigen::VectorXd inv(q);
  bool rank_deficient = false;
  for (std::size_t i = 0; i < q; ++i) {
    if (s(i) > 1e-12 * s(0) && s(i) > 0.0) {
      inv(i) = 1.0 / s(i);
    } else {
      inv(i) = 0.0;
      rank_deficient = true;
    }
  }
  const Eigen::MatrixXd cov = svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
  double chi2 = 0.0;
  for (double v : r0) chi2 += v * v;
  const double dof = std::max(1.0, static_cast<double>(m) - static_cast<double>(q));
  const double scale = std::sqrt(std::max(1.0, chi2 / dof));
  ParameterUncertainty& u = summary->uncertainty;
  u.names = names;
  u.value.assign(x.begin(), x.end());
  if (!fixed) {
    if (shared) u.value.push_back(lambda[0]);
    for (std::size_t c = 0; !shared && c < nc; ++c) u.value.push_back(lambda[c]);
  }
  for (std::size_t i = 0; i < q; ++i) u.std_jacobian.push_back(std::sqrt(std::max(0.0, cov(i, i))));
  u.correlation = CorrelationOf(q, [&](std::size_t i, std::size_t j) { return cov(i, j); });
  // The profile from every evaluation so far (screen, searches, the Jacobian's points).
  std::vector<EvaluationRecord> records;
  for (const auto& e : evaluator.All()) records.push_back(e->record);
  const ProfileEstimate profile = ProfileFromEvaluations(problem.parameters, records, x, objective);
  u.profile_points = profile.points;
  u.profile_flat = profile.flat;
  u.std_profile = profile.std;
  u.profile_correlation =
      CorrelationOf(p, [&](std::size_t i, std::size_t j) { return profile.covariance[i][j]; });
  // λ by the delta method: its error with θ fixed (the analytic λ column) plus the spread of the
  // closed-form λ*(θ) over the profile's θ covariance (job-unit std, surface correlation). The
  // error with θ fixed holds the model window's sampling error, estimated two ways, the larger
  // taken: within the best point's windows (model_gain_variance in the covariance) and across the
  // evaluations' windows (λ*'s scatter about the surface).
  const Eigen::MatrixXd measurement_only = lambda_columns(false);
  for (std::size_t l = 0; l < nl; ++l) {
    const double with_model = 1.0 / std::max(1e-300, jac.col(p + l).squaredNorm());
    const double measurement = 1.0 / std::max(1e-300, measurement_only.col(l).squaredNorm());
    const std::size_t c = shared ? 0 : l;
    const double scatter = c < profile.lambda_scatter.size() ? profile.lambda_scatter[c] : 0.0;
    const double window = std::max(with_model - measurement, scatter * scatter);
    u.lambda_window_std.push_back(std::sqrt(std::max(0.0, window)));
    u.lambda_scatter.push_back(scatter);
    const double conditional = measurement + std::max(0.0, window);
    double spread = 0.0;
    if (c < profile.lambda_gradient.size()) {
      const auto& g = profile.lambda_gradient[c];
      for (std::size_t i = 0; i < p; ++i) {
        for (std::size_t j = 0; j < p; ++j) {
          spread += g[i] * g[j] * profile.std[i] * profile.std[j] * u.profile_correlation[i][j];
        }
      }
    }
    u.std_profile.push_back(std::sqrt(conditional + std::max(0.0, spread)));
  }
  for (std::size_t i = 0; i < q; ++i) {
    u.std.push_back(std::max(u.std_jacobian[i], u.std_profile[i]));
    u.std_scaled.push_back(u.std.back() * scale);
  }
  u.valid = !rank_deficient && !profile.flat;
  // Identifiability (calibration notes §2 item 2).
  if (rank_deficient) {
    Eigen::VectorXd v = svd.matrixV().col(q - 1);
    std::ostringstream combo;
    combo.precision(3);
    for (std::size_t i = 0; i < q; ++i) {
      if (std::abs(v(i)) > 0.1) combo << (combo.tellp() > 0 ? " " : "") << std::showpos << v(i) << "*" << names[i];
    }
    summary->warnings.push_back("not identifiable: the data do not constrain the combination " + combo.str() +
                                " (singular Jacobian)");
  }
  if (profile.flat) {
    std::ostringstream combo;
    combo.precision(3);
    for (std::size_t i = 0; i < p && i < profile.flat_direction.size(); ++i) {
      if (std::abs(profile.flat_direction[i]) > 0.1) {
        combo << (combo.tellp() > 0 ? " " : "") << std::showpos << profile.flat_direction[i] << "*" << names[i];
      }
    }
    summary->warnings.push_back("not identifiable: the objective's profile is flat along " +
                                (combo.tellp() > 0 ? combo.str() : std::string("every direction")) +
                                " (range-normalised; response surface of " + std::to_string(profile.points) +
                                " evaluations)");
  }
  for (std::size_t i = 0; i < p; ++i) {
    const auto& par = problem.parameters[i];
    if (u.std[i] > 0.5 * (par.upper - par.lower) || (rank_deficient && u.std_jacobian[i] == 0.0)) {
      summary->warnings.push_back("parameter " + par.name + " is not identifiable from the targets given (std " +
                                  std::to_string(u.std[i]) + " vs range " +
                                  std::to_string(par.upper - par.lower) + ")");
    }
  }
  // Correlations: the response surface's for the mechanical parameters when it has one (the
  // Jacobian's follows the local noise), the Jacobian's for λ.
  for (std::size_t i = 0; i < q; ++i) {
    for (std::size_t j = i + 1; j < q; ++j) {
      const double r = (j < p && profile.points > 0) ? u.profile_correlation[i][j] : u.correlation[i][j];
      if (std::abs(r) > 0.95) {
        std::ostringstream w;
        w.precision(3);
        w << names[i] << " and " << names[j] << " are strongly correlated (r = " << r
          << "): the data determine a combination of them, not each";
        summary->warnings.push_back(w.str());
      }
    }
  }
}

ProfileEstimate ProfileFromEvaluations(const std::vector<FittedParameter>& parameters,
                                       const std::vector<EvaluationRecord>& evaluations,
                                       const std::vector<double>& best_x, double best_objective) {
  const std::size_t p = parameters.size();
  ProfileEstimate out;
  out.std.assign(p, 0.0);
  out.likelihood_ratio_half_width.assign(p, 0.0);
  out.covariance.assign(p, std::vector<double>(p, 0.0));
  if (p == 0 || best_x.size() != p) return out;
  std::vector<const EvaluationRecord*> points;
  for (const EvaluationRecord& r : evaluations) {
    if (!r.ok || !std::isfinite(r.objective) || r.x.size() != p) continue;
    bool seen = false;
    for (const EvaluationRecord* q : points) seen = seen || q->x == r.x;
    if (!seen) points.push_back(&r);
  }
  for (const EvaluationRecord* r : points) {
    if (r->objective > best_objective + 1.0) continue;
    for (std::size_t i = 0; i < p; ++i) {
      out.likelihood_ratio_half_width[i] = std::max(out.likelihood_ratio_half_width[i], std::abs(r->x[i] - best_x[i]));
    }
  }
  out.std = out.likelihood_ratio_half_width;
  // The surface is fitted where a quadratic is asked to hold, within Δχ² = 25 of the best (5σ of
  // one parameter); when the noise of the evaluations there hides a curvature, over a wider
  // region (a quadratic that fits worse there has a larger residual, so it claims no more).
  Surface surface;
  std::vector<const EvaluationRecord*> near;
  for (const double region : {25.0, 100.0, 400.0, std::numeric_limits<double>::infinity()}) {
    std::vector<const EvaluationRecord*> in;
    for (const EvaluationRecord* r : points) {
      if (r->objective <= best_objective + region) in.push_back(r);
    }
    Surface trial = FitSurface(parameters, in, best_x);
    if (!trial.fitted) continue;
    surface = std::move(trial);
    near = std::move(in);
    if (!surface.flat) break;
  }
  if (!surface.fitted) return out;
  out.points = static_cast<int>(near.size());
  out.flat = surface.flat;
  out.flat_direction = surface.flat_direction;
  for (std::size_t i = 0; i < p; ++i) {
    const double range = parameters[i].upper - parameters[i].lower;
    // The offset is bounded by the box (the surface's minimum may lie outside it).
    const double offset = std::clamp(surface.minimum_offset(i), (parameters[i].lower - best_x[i]) / range,
                                     (parameters[i].upper - best_x[i]) / range);
    for (std::size_t j = 0; j < p; ++j) {
      out.covariance[i][j] = surface.cov_v(i, j) * range * (parameters[j].upper - parameters[j].lower);
    }
    out.std[i] = std::max(out.std[i], range * std::sqrt(surface.cov_v(i, i) + offset * offset));
  }
  // dλ/dx over the same points (linear least squares), for the delta method on λ.
  const std::size_t m = near.size();
  Eigen::MatrixXd linear(m, p + 1);
  for (std::size_t k = 0; k < m; ++k) {
    linear(k, 0) = 1.0;
    for (std::size_t i = 0; i < p; ++i) linear(k, 1 + i) = near[k]->x[i] - best_x[i];
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(linear, Eigen::ComputeThinU | Eigen::ComputeThinV);
  // And λ*(θ)'s scatter about a quadratic in θ over the same points: every evaluation runs its own
  // window, whose sampling error in the heat source λ* inherits 1 : 1, so the residual measures
  // that error across windows (0 with too few points for a quadratic).
  const std::size_t coefficients = 1 + p + p * (p + 1) / 2;
  std::vector<double> range(p);
  for (std::size_t i = 0; i < p; ++i) range[i] = parameters[i].upper - parameters[i].lower;
  const Eigen::MatrixXd quadratic = QuadraticDesign(near, best_x, range, std::vector<double>(p, 1.0));
  Eigen::JacobiSVD<Eigen::MatrixXd> qsvd(quadratic, Eigen::ComputeThinU | Eigen::ComputeThinV);
  qsvd.setThreshold(1e-8);
  const bool scatter = m >= coefficients + 2 && qsvd.rank() == static_cast<Eigen::Index>(coefficients);
  for (std::size_t c = 0; c < near[0]->lambda.size(); ++c) {
    Eigen::VectorXd y(m);
    for (std::size_t k = 0; k < m; ++k) y(k) = c < near[k]->lambda.size() ? near[k]->lambda[c] : 0.0;
    const Eigen::VectorXd b = svd.solve(y);
    out.lambda_gradient.emplace_back(b.data() + 1, b.data() + 1 + p);
    out.lambda_scatter.push_back(
        scatter ? std::sqrt((y - quadratic * qsvd.solve(y)).squaredNorm() / static_cast<double>(m - coefficients)) : 0.0);
  }
  return out;
}

}  // namespace drumlab::calibration
