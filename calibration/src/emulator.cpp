#include "drumlab/calibration/emulator.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <set>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <nlopt.hpp>

#include "drumlab/core/errors.h"
#include "drumlab/core/record.h"
#include "draws.h"

namespace drumlab::calibration {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

const double kSqrt5 = std::sqrt(5.0);

// Matérn 5/2 correlation (R&W eq. 4.17) at the scaled distance r.
double Matern52(double r) { return (1.0 + kSqrt5 * r + 5.0 / 3.0 * r * r) * std::exp(-kSqrt5 * r); }
// s(r) = (5/3)(1 + √5 r) e^{−√5 r}: ∂k/∂r = −σ_f² r s(r), so ∂k/∂Δ_k = −σ_f² s(r) Δ_k/ℓ_k² and
// ∂k/∂log ℓ_k = σ_f² s(r) Δ_k²/ℓ_k², both regular at r = 0.
double Matern52Slope(double r) { return 5.0 / 3.0 * (1.0 + kSqrt5 * r) * std::exp(-kSqrt5 * r); }

int BasisSize(MeanFunction mean, int d) { return mean == MeanFunction::kLinear ? d + 1 : 1; }

// h(u) = (1) or (1, u − ½): centred so that β's columns are nearly orthogonal over the box.
void FillBasis(MeanFunction mean, const double* u, int d, double* h) {
  h[0] = 1.0;
  if (mean == MeanFunction::kLinear) {
    for (int k = 0; k < d; ++k) h[k + 1] = u[k] - 0.5;
  }
}

double ScaledDistance(const double* a, const double* b, const std::vector<double>& length_scales) {
  double r2 = 0.0;
  for (std::size_t k = 0; k < length_scales.size(); ++k) {
    const double t = (a[k] - b[k]) / length_scales[k];
    r2 += t * t;
  }
  return std::sqrt(r2);
}

// The data in the form the algebra uses; rows of `unit` are the inputs on the unit box.
struct Prepared {
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> unit;
  MatrixXd basis;   // F, n × p
  VectorXd y;
  VectorXd noise;   // known s_i²
};

std::vector<double> ToUnit(const ParameterBox& box, std::span<const double> x) {
  std::vector<double> u(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) u[k] = (x[k] - box.lower[k]) / (box.upper[k] - box.lower[k]);
  return u;
}

std::string CheckHyperparameters(const Hyperparameters& h, int d) {
  if (static_cast<int>(h.length_scales.size()) != d) {
    return fmt::format("length_scales: {} values for {} parameters", h.length_scales.size(), d);
  }
  for (int k = 0; k < d; ++k) {
    if (!(std::isfinite(h.length_scales[k]) && h.length_scales[k] > 0.0)) {
      return fmt::format("length_scales[{}] = {}: expected a positive number", k, h.length_scales[k]);
    }
  }
  if (!(std::isfinite(h.signal_variance) && h.signal_variance > 0.0)) {
    return fmt::format("signal_variance = {}: expected a positive number", h.signal_variance);
  }
  if (!(std::isfinite(h.nugget_variance) && h.nugget_variance >= 0.0)) {
    return fmt::format("nugget_variance = {}: expected a number ≥ 0", h.nugget_variance);
  }
  return "";
}

// Scales the data into `out`; returns what is wrong ("inputs: …") or "".
std::string Prepare(const TrainingData& data, MeanFunction mean, Prepared* out) {
  if (std::string why = data.Check(); !why.empty()) return why;
  const int n = static_cast<int>(data.outputs.size()), d = data.box.dims(), p = BasisSize(mean, d);
  if (n < p + 2) {
    return fmt::format("inputs: {} points for a {} mean in {} parameters: expected at least {}", n,
                       mean == MeanFunction::kLinear ? "linear" : "constant", d, p + 2);
  }
  out->unit.resize(n, d);
  out->basis.resize(n, p);
  for (int i = 0; i < n; ++i) {
    const std::vector<double> u = ToUnit(data.box, data.inputs[i]);
    for (int k = 0; k < d; ++k) out->unit(i, k) = u[k];
    Eigen::RowVectorXd h(p);
    FillBasis(mean, u.data(), d, h.data());
    out->basis.row(i) = h;
  }
  if (Eigen::ColPivHouseholderQR<MatrixXd>(out->basis).rank() < p) {
    return "inputs: the points do not determine the linear mean (a parameter is constant over them)";
  }
  out->y = Eigen::Map<const VectorXd>(data.outputs.data(), n);
  out->noise = Eigen::Map<const VectorXd>(data.noise_variance.data(), n);
  return "";
}

Prepared PrepareOrThrow(const TrainingData& data, MeanFunction mean, const Hyperparameters* h) {
  Prepared prepared;
  if (const std::string why = Prepare(data, mean, &prepared); !why.empty()) throw UsageError("emulator: " + why);
  if (h != nullptr) {
    if (const std::string why = CheckHyperparameters(*h, data.box.dims()); !why.empty()) {
      throw UsageError("emulator: " + why);
    }
  }
  return prepared;
}

// K, its Cholesky factor and the GLS mean (R&W eq. 2.42) at one set of hyperparameters.
struct Factorisation {
  MatrixXd kernel;  // σ_f² M, without the noise
  Eigen::LLT<MatrixXd> k_llt;
  MatrixXd kinv_f;  // K⁻¹F
  Eigen::LLT<MatrixXd> a_llt;  // of A = FᵀK⁻¹F
  VectorXd beta;    // A⁻¹FᵀK⁻¹y
  VectorXd alpha;   // K⁻¹(y − Fβ) = Py
  double jitter = 0.0;
  double log_likelihood = 0.0;  // restricted, R&W eq. 2.43 with a vague prior on β
};

// The jitter escalation: 0, then 10⁻¹² … 10⁻⁶ of K's mean diagonal.
constexpr double kFirstJitter = 1e-12, kLastJitter = 1e-6;

Factorisation Factorise(const Prepared& data, const Hyperparameters& h) {
  const int n = static_cast<int>(data.y.size());
  Factorisation f;
  f.kernel.resize(n, n);
  for (int a = 0; a < n; ++a) {
    f.kernel(a, a) = h.signal_variance;
    for (int b = a + 1; b < n; ++b) {
      const double k = h.signal_variance * Matern52(ScaledDistance(&data.unit(a, 0), &data.unit(b, 0), h.length_scales));
      f.kernel(a, b) = k;
      f.kernel(b, a) = k;
    }
  }
  MatrixXd k = f.kernel;
  k.diagonal() += data.noise + VectorXd::Constant(n, h.nugget_variance);
  const double mean_diagonal = k.diagonal().mean();
  f.k_llt.compute(k);
  for (double rel = kFirstJitter; f.k_llt.info() != Eigen::Success; rel *= 10.0) {
    if (rel > kLastJitter * 1.0001) {
      throw RuntimeFailure(fmt::format(
          "emulator: the covariance matrix is not positive definite even with a jitter of {:g} × its mean diagonal",
          kLastJitter));
    }
    f.jitter = rel * mean_diagonal;
    MatrixXd jittered = k;
    jittered.diagonal().array() += f.jitter;
    f.k_llt.compute(jittered);
  }
  f.kinv_f = f.k_llt.solve(data.basis);
  f.a_llt.compute(data.basis.transpose() * f.kinv_f);
  if (f.a_llt.info() != Eigen::Success) throw RuntimeFailure("emulator: FᵀK⁻¹F is not positive definite");
  f.beta = f.a_llt.solve(f.kinv_f.transpose() * data.y);
  const VectorXd residual = data.y - data.basis * f.beta;
  f.alpha = f.k_llt.solve(residual);
  const double log_det_k = 2.0 * f.k_llt.matrixLLT().diagonal().array().log().sum();
  const double log_det_a = 2.0 * f.a_llt.matrixLLT().diagonal().array().log().sum();
  const int p = static_cast<int>(data.basis.cols());
  f.log_likelihood = -0.5 * residual.dot(f.alpha) - 0.5 * log_det_k - 0.5 * log_det_a -
                     0.5 * (n - p) * std::log(2.0 * std::numbers::pi);
  return f;
}

// P = K⁻¹ − K⁻¹F A⁻¹ FᵀK⁻¹ (so Py = α): the inverse covariance of y with β integrated out.
MatrixXd Projection(const Factorisation& f) {
  const int n = static_cast<int>(f.alpha.size());
  MatrixXd p = f.k_llt.solve(MatrixXd::Identity(n, n));
  p -= f.kinv_f * f.a_llt.solve(f.kinv_f.transpose());
  return p;
}

// ∂log L/∂θ_j = ½ tr((ααᵀ − P) ∂K/∂θ_j) for θ = (log ℓ_1 … log ℓ_d, log σ_f², log σ_n²); the
// jitter is held fixed.
std::vector<double> LikelihoodGradient(const Prepared& data, const Hyperparameters& h, const Factorisation& f) {
  const int n = static_cast<int>(data.y.size()), d = static_cast<int>(h.length_scales.size());
  MatrixXd w = f.alpha * f.alpha.transpose() - Projection(f);
  std::vector<double> g(d + 2, 0.0);
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const double r = ScaledDistance(&data.unit(a, 0), &data.unit(b, 0), h.length_scales);
      // Both off-diagonal entries (a, b) and (b, a): the factor ½ cancels.
      const double common = w(a, b) * h.signal_variance * Matern52Slope(r);
      for (int k = 0; k < d; ++k) {
        const double t = (data.unit(a, k) - data.unit(b, k)) / h.length_scales[k];
        g[k] += common * t * t;
      }
    }
  }
  g[d] = 0.5 * (w.array() * f.kernel.array()).sum();
  g[d + 1] = 0.5 * h.nugget_variance * w.trace();
  return g;
}

std::span<const record::EnumName<MeanFunction>> EnumNamesOfMean() {
  static constexpr record::EnumName<MeanFunction> kNames[] = {{MeanFunction::kConstant, "constant"},
                                                              {MeanFunction::kLinear, "linear"}};
  return kNames;
}

}  // namespace

// Found by the record reader and writer through argument-dependent lookup.
std::span<const record::EnumName<MeanFunction>> EnumNames(MeanFunction) { return EnumNamesOfMean(); }

std::string TrainingData::Check() const {
  if (std::string why = box.Check(); !why.empty()) return why;
  const std::size_t n = outputs.size();
  const int d = box.dims();
  if (inputs.size() != n) return fmt::format("inputs: {} points for {} outputs", inputs.size(), n);
  if (noise_variance.size() != n) return fmt::format("noise_variance: {} values for {} outputs", noise_variance.size(), n);
  for (std::size_t i = 0; i < n; ++i) {
    if (static_cast<int>(inputs[i].size()) != d) {
      return fmt::format("inputs[{}]: {} values for {} parameters", i, inputs[i].size(), d);
    }
    for (int k = 0; k < d; ++k) {
      if (!std::isfinite(inputs[i][k])) return fmt::format("inputs[{}][{}] is not a finite number", i, k);
    }
    if (!std::isfinite(outputs[i])) return fmt::format("outputs[{}] is not a finite number", i);
    if (!(std::isfinite(noise_variance[i]) && noise_variance[i] >= 0.0)) {
      return fmt::format("noise_variance[{}] = {}: expected a finite number ≥ 0", i, noise_variance[i]);
    }
  }
  return "";
}

struct GaussianProcess::Impl {
  TrainingData data;
  MeanFunction mean = MeanFunction::kLinear;
  Hyperparameters hyper;
  FitReport report;
  Prepared prepared;
  Factorisation factors;
  std::vector<double> beta;
};

std::shared_ptr<GaussianProcess::Impl> GaussianProcess::MakeImpl(TrainingData data, MeanFunction mean,
                                                                  const Hyperparameters& h) {
  auto impl = std::make_shared<Impl>();
  impl->prepared = PrepareOrThrow(data, mean, &h);
  impl->data = std::move(data);
  impl->mean = mean;
  impl->hyper = h;
  impl->factors = Factorise(impl->prepared, h);
  impl->beta.assign(impl->factors.beta.data(), impl->factors.beta.data() + impl->factors.beta.size());
  impl->report.log_marginal_likelihood = impl->factors.log_likelihood;
  impl->report.jitter_variance = impl->factors.jitter;
  if (impl->factors.jitter > 0.0) {
    impl->report.warnings.push_back(fmt::format(
        "jitter {:.3g} added to the covariance diagonal (the covariance matrix is nearly singular)",
        impl->factors.jitter));
  }
  return impl;
}

GaussianProcess GaussianProcess::WithHyperparameters(TrainingData data, MeanFunction mean, const Hyperparameters& h) {
  return GaussianProcess(MakeImpl(std::move(data), mean, h));
}

double GaussianProcess::LogMarginalLikelihood(const TrainingData& data, MeanFunction mean, const Hyperparameters& h,
                                              std::vector<double>* gradient) {
  const Prepared prepared = PrepareOrThrow(data, mean, &h);
  const Factorisation f = Factorise(prepared, h);
  if (gradient != nullptr) *gradient = LikelihoodGradient(prepared, h, f);
  return f.log_likelihood;
}

GaussianProcess GaussianProcess::Fit(TrainingData data, const GaussianProcessOptions& options) {
  if (options.starts < 1 || options.max_evaluations_per_start < 1) {
    throw UsageError("emulator: starts and max_evaluations_per_start must be at least 1");
  }
  if (!(options.min_length_scale > 0.0 && options.min_length_scale < options.max_length_scale) ||
      !(options.min_relative_signal > 0.0 && options.min_relative_signal < options.max_relative_signal) ||
      !(options.min_relative_nugget > 0.0 && options.min_relative_nugget < options.max_relative_nugget)) {
    throw UsageError("emulator: hyperparameter bounds: expected 0 < min < max for the length scales, signal and nugget");
  }
  const Prepared prepared = PrepareOrThrow(data, options.mean, nullptr);
  const int d = data.box.dims(), n = static_cast<int>(prepared.y.size());
  // σ_f² and σ_n² are searched relative to the outputs' spread, so the bounds are dimensionless.
  const double mean_y = prepared.y.mean();
  double scale = (prepared.y.array() - mean_y).square().sum() / (n - 1);
  if (!(scale > 0.0)) scale = prepared.noise.mean();
  if (!(scale > 0.0)) scale = 1.0;

  std::vector<double> lo(d + 2), hi(d + 2);
  for (int k = 0; k < d; ++k) {
    lo[k] = std::log(options.min_length_scale);
    hi[k] = std::log(options.max_length_scale);
  }
  lo[d] = std::log(options.min_relative_signal);
  hi[d] = std::log(options.max_relative_signal);
  lo[d + 1] = std::log(options.min_relative_nugget);
  hi[d + 1] = std::log(options.max_relative_nugget);
  const auto hyper_of = [&](const std::vector<double>& theta) {
    Hyperparameters h;
    h.length_scales.resize(d);
    for (int k = 0; k < d; ++k) h.length_scales[k] = std::exp(theta[k]);
    h.signal_variance = scale * std::exp(theta[d]);
    h.nugget_variance = scale * std::exp(theta[d + 1]);
    return h;
  };

  // The best point any start visited (NLopt may stop on a round-off error after finding it).
  double best_value = -std::numeric_limits<double>::infinity();
  std::vector<double> best_theta;
  int evaluations = 0;
  const auto objective = [&](const std::vector<double>& theta, std::vector<double>& grad) {
    ++evaluations;
    const Hyperparameters h = hyper_of(theta);
    try {
      const Factorisation f = Factorise(prepared, h);
      if (!grad.empty()) grad = LikelihoodGradient(prepared, h, f);
      if (std::isfinite(f.log_likelihood) && f.log_likelihood > best_value) {
        best_value = f.log_likelihood;
        best_theta = theta;
      }
      return std::isfinite(f.log_likelihood) ? f.log_likelihood : -1e300;
    } catch (const RuntimeFailure&) {
      // K not positive definite even with jitter: the worst value, so the line search steps back.
      std::fill(grad.begin(), grad.end(), 0.0);
      return -1e300;
    }
  };
  using Objective = decltype(objective);
  const auto trampoline = [](const std::vector<double>& x, std::vector<double>& g, void* self) {
    return (*static_cast<const Objective*>(self))(x, g);
  };

  std::mt19937_64 rng(options.seed);
  for (int s = 0; s < options.starts; ++s) {
    std::vector<double> theta(d + 2);
    // Start 0: ℓ = ½, σ_f² = the outputs' variance, a small nugget; then draws where optima lie.
    for (int k = 0; k < d; ++k) {
      const double a = std::max(lo[k], std::log(0.1)), b = std::min(hi[k], std::log(2.0));
      theta[k] = s == 0 ? std::log(0.5) : a + Uniform(rng) * (b - a);
    }
    theta[d] = s == 0 ? 0.0 : std::log(1e-2) + Uniform(rng) * std::log(1e3);
    theta[d + 1] = s == 0 ? std::log(1e-4) : std::log(1e-8) + Uniform(rng) * std::log(1e7);
    for (int j = 0; j < d + 2; ++j) theta[j] = std::clamp(theta[j], lo[j], hi[j]);

    nlopt::opt opt(nlopt::LD_LBFGS, static_cast<unsigned>(d + 2));
    opt.set_lower_bounds(lo);
    opt.set_upper_bounds(hi);
    opt.set_max_objective(+trampoline, const_cast<void*>(static_cast<const void*>(&objective)));
    opt.set_maxeval(options.max_evaluations_per_start);
    opt.set_ftol_rel(1e-10);
    opt.set_xtol_rel(1e-8);
    double value = 0.0;
    try {
      opt.optimize(theta, value);
    } catch (const std::exception&) {
      // Round-off or a failed line search: the best point visited is kept.
    }
  }
  if (best_theta.empty()) {
    throw RuntimeFailure("emulator: no hyperparameters gave a positive-definite covariance matrix");
  }
  std::shared_ptr<Impl> impl = MakeImpl(std::move(data), options.mean, hyper_of(best_theta));
  impl->report.starts = options.starts;
  impl->report.evaluations = evaluations;
  const ParameterBox& box = impl->data.box;
  constexpr double kAtBound = 1e-3;  // in log space
  for (int k = 0; k < d; ++k) {
    if (best_theta[k] >= hi[k] - kAtBound) {
      impl->report.warnings.push_back(fmt::format(
          "length scale of {} at its upper bound ({:g}): beyond the linear mean, the output is smooth in it "
          "over the whole box", box.names[k],
          options.max_length_scale));
    } else if (best_theta[k] <= lo[k] + kAtBound) {
      impl->report.warnings.push_back(fmt::format(
          "length scale of {} at its lower bound ({:g}): the design may be too sparse to resolve it", box.names[k],
          options.min_length_scale));
    }
  }
  if (best_theta[d + 1] >= hi[d + 1] - kAtBound) {
    impl->report.warnings.push_back("nugget at its upper bound: noise beyond the known noise dominates the output");
  }
  return GaussianProcess(std::move(impl));
}

Prediction GaussianProcess::Predict(std::span<const double> x) const {
  const Impl& m = *impl_;
  const int d = dims(), n = static_cast<int>(m.prepared.y.size());
  if (static_cast<int>(x.size()) != d) {
    throw UsageError(fmt::format("emulator: Predict: {} values for {} parameters", x.size(), d));
  }
  const std::vector<double> u = ToUnit(m.data.box, x);
  VectorXd k_star(n);
  for (int i = 0; i < n; ++i) {
    k_star[i] = m.hyper.signal_variance * Matern52(ScaledDistance(u.data(), &m.prepared.unit(i, 0), m.hyper.length_scales));
  }
  VectorXd h(m.prepared.basis.cols());
  FillBasis(m.mean, u.data(), d, h.data());
  Prediction p;
  p.mean = h.dot(m.factors.beta) + k_star.dot(m.factors.alpha);
  // R&W eq. 2.42: cov(f*) + Rᵀ A⁻¹ R, R = h* − FᵀK⁻¹k*.
  const VectorXd v = m.factors.k_llt.matrixL().solve(k_star);
  const VectorXd r = h - m.factors.kinv_f.transpose() * k_star;
  p.variance = std::max(0.0, m.hyper.signal_variance - v.squaredNorm() + r.dot(m.factors.a_llt.solve(r)));
  p.observation_variance = p.variance + m.hyper.nugget_variance;
  return p;
}

std::vector<double> GaussianProcess::MeanGradient(std::span<const double> x) const {
  const Impl& m = *impl_;
  const int d = dims(), n = static_cast<int>(m.prepared.y.size());
  if (static_cast<int>(x.size()) != d) {
    throw UsageError(fmt::format("emulator: MeanGradient: {} values for {} parameters", x.size(), d));
  }
  const std::vector<double> u = ToUnit(m.data.box, x);
  std::vector<double> g(d, 0.0);
  for (int i = 0; i < n; ++i) {
    const double r = ScaledDistance(u.data(), &m.prepared.unit(i, 0), m.hyper.length_scales);
    const double common = -m.factors.alpha[i] * m.hyper.signal_variance * Matern52Slope(r);
    for (int k = 0; k < d; ++k) {
      const double ls = m.hyper.length_scales[k];
      g[k] += common * (u[k] - m.prepared.unit(i, k)) / (ls * ls);
    }
  }
  for (int k = 0; k < d; ++k) {
    if (m.mean == MeanFunction::kLinear) g[k] += m.factors.beta[k + 1];
    g[k] /= m.data.box.upper[k] - m.data.box.lower[k];
  }
  return g;
}

LeaveOneOut GaussianProcess::LeaveOneOutPredictions() const {
  const Impl& m = *impl_;
  const int n = static_cast<int>(m.prepared.y.size());
  const VectorXd p_diagonal = Projection(m.factors).diagonal();
  LeaveOneOut loo;
  loo.mean.resize(n);
  loo.variance.resize(n);
  loo.residual.resize(n);
  loo.standardised.resize(n);
  double sum_r2 = 0.0, sum_z2 = 0.0, sum_var = 0.0, sum_noise_std = 0.0;
  for (int i = 0; i < n; ++i) {
    const double noise = m.prepared.noise[i] + m.hyper.nugget_variance;
    // R&W eqs. 5.10–5.12 with P for K⁻¹ (Dubrule 1983): 1/P_ii predicts y_i, noise and jitter included.
    loo.residual[i] = m.factors.alpha[i] / p_diagonal[i];
    loo.mean[i] = m.prepared.y[i] - loo.residual[i];
    loo.variance[i] = std::max(0.0, 1.0 / p_diagonal[i] - noise - m.factors.jitter);
    loo.standardised[i] = loo.residual[i] / std::sqrt(loo.variance[i] + noise);
    sum_r2 += loo.residual[i] * loo.residual[i];
    sum_z2 += loo.standardised[i] * loo.standardised[i];
    sum_var += loo.variance[i];
    sum_noise_std += std::sqrt(m.prepared.noise[i]);
  }
  loo.rmse = std::sqrt(sum_r2 / n);
  loo.rms_standardised = std::sqrt(sum_z2 / n);
  loo.rms_latent_std = std::sqrt(sum_var / n);
  loo.mean_noise_std = sum_noise_std / n;
  return loo;
}

const TrainingData& GaussianProcess::data() const { return impl_->data; }
MeanFunction GaussianProcess::mean_function() const { return impl_->mean; }
const Hyperparameters& GaussianProcess::hyperparameters() const { return impl_->hyper; }
const std::vector<double>& GaussianProcess::mean_coefficients() const { return impl_->beta; }
const FitReport& GaussianProcess::report() const { return impl_->report; }

// ---- JSON -------------------------------------------------------------------------------------

namespace {

constexpr const char* kGaussianProcessFormat = "drumlab.gaussian_process";
constexpr const char* kEmulatorSetFormat = "drumlab.emulator_set";

struct FitRecord {
  double log_marginal_likelihood = 0.0;
  double jitter_variance = 0.0;
  int starts = 0;
  int evaluations = 0;
  std::vector<std::string> warnings;
  template <class V>
  void Visit(V& v) {
    v.Field("log_marginal_likelihood", log_marginal_likelihood);
    v.Field("jitter_variance", jitter_variance);
    v.Field("starts", starts);
    v.Field("evaluations", evaluations);
    v.Field("warnings", warnings);
  }
};

struct GaussianProcessRecord {
  std::string format = kGaussianProcessFormat;
  int version = 1;
  std::vector<std::string> names;
  std::vector<double> lower, upper;
  MeanFunction mean_function = MeanFunction::kLinear;
  std::vector<std::vector<double>> inputs;
  std::vector<double> outputs, noise_variance;
  std::vector<double> length_scales;
  double signal_variance = 0.0, nugget_variance = 0.0;
  FitRecord fit;
  template <class V>
  void Visit(V& v) {
    v.Field("format", format);
    v.Field("version", version);
    v.Field("names", names);
    v.Field("lower", lower);
    v.Field("upper", upper);
    v.Field("mean_function", mean_function);
    v.Field("inputs", inputs);
    v.Field("outputs", outputs);
    v.Field("noise_variance", noise_variance);
    v.Field("length_scales", length_scales);
    v.Field("signal_variance", signal_variance);
    v.Field("nugget_variance", nugget_variance);
    v.Field("fit", fit);
  }
};

// The set's own fields; "outputs" (name → GaussianProcess JSON) is read and written beside them.
struct EmulatorSetRecord {
  std::string format = kEmulatorSetFormat;
  int version = 1;
  std::string condition;
  template <class V>
  void Visit(V& v) {
    v.Field("format", format);
    v.Field("version", version);
    v.Field("condition", condition);
  }
};

[[noreturn]] void Malformed(std::string_view source, const std::string& path, const std::string& why) {
  throw InputError(fmt::format("{}: {}{}", source, path.empty() ? "" : path + ".", why));
}

void CheckFormat(std::string_view source, const std::string& path, const std::string& format, int version,
                 const char* expected) {
  if (format != expected) Malformed(source, path, fmt::format("format: expected \"{}\", got \"{}\"", expected, format));
  if (version != 1) Malformed(source, path, fmt::format("version: expected 1, got {}", version));
}

GaussianProcessRecord ToRecord(const GaussianProcess& gp) {
  GaussianProcessRecord r;
  r.names = gp.data().box.names;
  r.lower = gp.data().box.lower;
  r.upper = gp.data().box.upper;
  r.mean_function = gp.mean_function();
  r.inputs = gp.data().inputs;
  r.outputs = gp.data().outputs;
  r.noise_variance = gp.data().noise_variance;
  r.length_scales = gp.hyperparameters().length_scales;
  r.signal_variance = gp.hyperparameters().signal_variance;
  r.nugget_variance = gp.hyperparameters().nugget_variance;
  const FitReport& report = gp.report();
  r.fit = {report.log_marginal_likelihood, report.jitter_variance, report.starts, report.evaluations, report.warnings};
  return r;
}

}  // namespace

nlohmann::json GaussianProcess::ToJson() const { return record::ToJson(ToRecord(*this)); }

GaussianProcess GaussianProcess::FromJson(const nlohmann::json& json, std::string_view source, const std::string& path) {
  GaussianProcessRecord r;
  record::JsonReader::Read(json, source, path, r);
  CheckFormat(source, path, r.format, r.version, kGaussianProcessFormat);
  TrainingData data{{r.names, r.lower, r.upper}, r.inputs, r.outputs, r.noise_variance};
  Prepared prepared;
  if (const std::string why = Prepare(data, r.mean_function, &prepared); !why.empty()) Malformed(source, path, why);
  const Hyperparameters h{r.length_scales, r.signal_variance, r.nugget_variance};
  if (const std::string why = CheckHyperparameters(h, data.box.dims()); !why.empty()) Malformed(source, path, why);
  std::shared_ptr<Impl> impl;
  try {
    impl = MakeImpl(std::move(data), r.mean_function, h);
  } catch (const RuntimeFailure& e) {
    throw InputError(fmt::format("{}: {}", source, e.what()));
  }
  // The fit's own record (the factorisation above reproduces its likelihood and jitter).
  impl->report = {r.fit.log_marginal_likelihood, r.fit.jitter_variance, r.fit.starts, r.fit.evaluations,
                  r.fit.warnings};
  return GaussianProcess(std::move(impl));
}

EmulatorSet EmulatorSet::Fit(std::string condition, const ParameterBox& box,
                             const std::vector<std::vector<double>>& inputs, const std::vector<OutputSamples>& outputs,
                             const GaussianProcessOptions& options, int threads) {
  std::set<std::string> names;
  for (std::size_t j = 0; j < outputs.size(); ++j) {
    if (outputs[j].name.empty()) throw UsageError(fmt::format("emulator set: outputs[{}] has no name", j));
    if (!names.insert(outputs[j].name).second) {
      throw UsageError(fmt::format("emulator set: outputs[{}] ({}) repeats", j, outputs[j].name));
    }
  }
  const int m = static_cast<int>(outputs.size());
  std::vector<std::optional<GaussianProcess>> fitted(m);
  std::vector<std::exception_ptr> errors(m);
  // Each fit is deterministic by itself; an exception escaping the region would terminate.
#pragma omp parallel for schedule(dynamic, 1) num_threads(std::max(1, std::min(threads, m))) if (threads > 1 && m > 1)
  for (int j = 0; j < m; ++j) {
    try {
      fitted[j] = GaussianProcess::Fit({box, inputs, outputs[j].values, outputs[j].noise_variance}, options);
    } catch (...) {
      errors[j] = std::current_exception();
    }
  }
  EmulatorSet set;
  set.condition_ = std::move(condition);
  for (int j = 0; j < m; ++j) {
    if (errors[j]) {
      const std::string where = fmt::format("{}: {}: ", set.condition_, outputs[j].name);
      try {
        std::rethrow_exception(errors[j]);
      } catch (const UsageError& e) {
        throw UsageError(where + e.what());
      } catch (const RuntimeFailure& e) {
        throw RuntimeFailure(where + e.what());
      }
    }
    set.emulators_.emplace(outputs[j].name, std::move(*fitted[j]));
  }
  return set;
}

std::vector<std::string> EmulatorSet::output_names() const {
  std::vector<std::string> names;
  for (const auto& [name, gp] : emulators_) names.push_back(name);
  return names;
}

const GaussianProcess& EmulatorSet::at(const std::string& output) const {
  const auto it = emulators_.find(output);
  if (it == emulators_.end()) {
    throw UsageError(fmt::format("emulator set {}: no output `{}`", condition_, output));
  }
  return it->second;
}

std::map<std::string, Prediction> EmulatorSet::Predict(std::span<const double> x) const {
  std::map<std::string, Prediction> predictions;
  for (const auto& [name, gp] : emulators_) predictions.emplace(name, gp.Predict(x));
  return predictions;
}

nlohmann::json EmulatorSet::ToJson() const {
  EmulatorSetRecord r;
  r.condition = condition_;
  nlohmann::json json = record::ToJson(r);
  nlohmann::json& outputs = json["outputs"] = nlohmann::json::object();
  for (const auto& [name, gp] : emulators_) outputs[name] = gp.ToJson();
  return json;
}

EmulatorSet EmulatorSet::FromJson(const nlohmann::json& json, std::string_view source) {
  EmulatorSetRecord r;
  record::FromJson(json, source, &r);
  CheckFormat(source, "", r.format, r.version, kEmulatorSetFormat);
  const auto outputs = json.find("outputs");
  if (outputs == json.end()) record::internal::Missing(source, "outputs");
  if (!outputs->is_object()) record::internal::Mismatch(source, "outputs", "an object", *outputs);
  EmulatorSet set;
  set.condition_ = r.condition;
  for (const auto& [name, gp] : outputs->items()) {
    set.emulators_.emplace(name, GaussianProcess::FromJson(gp, source, record::internal::JoinKey("outputs", name)));
  }
  return set;
}

void EmulatorSet::Write(const std::filesystem::path& path) const { record::internal::WriteFile(path, ToJson()); }

EmulatorSet EmulatorSet::Read(const std::filesystem::path& path) {
  return FromJson(record::internal::ParseFile(path), path.string());
}

}  // namespace drumlab::calibration
