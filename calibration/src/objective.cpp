// The variable-projection objective (calibration notes §5.3): for a θ the forward model gives
// offset and unit responses; λ follows in closed form, (generalised) least squares with the
// covariance of the mean curve (Whiten).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <random>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/core/errors.h"
#include "internal.h"

namespace drumlab::calibration {

LambdaMode ParseLambdaMode(const std::string& mode) {
  if (mode == "shared") return LambdaMode::kShared;
  if (mode == "per_condition") return LambdaMode::kPerCondition;
  if (mode == "fixed") return LambdaMode::kFixed;
  throw UsageError("lambda mode `" + mode + "`: expected shared, per_condition or fixed");
}

std::vector<double> Whiten(const ConditionData& d, const std::vector<double>& r) {
  const std::size_t n = r.size();
  const double gain_variance = d.gain_variance + d.model_gain_variance;
  const bool structured = d.white_sigma_K.size() == n && (gain_variance > 0.0 || d.offset_variance > 0.0);
  std::vector<double> z(n);
  if (!structured) {
    // No structured split of the measured spread: the model's scale term goes on the diagonal.
    for (std::size_t k = 0; k < n; ++k) {
      z[k] = r[k] / std::sqrt(d.sigma_K[k] * d.sigma_K[k] + gain_variance * d.rise_K[k] * d.rise_K[k]);
    }
    return z;
  }
  // With D = diag(white_sigma²) and A = D^-½ [√g y, √o u], D^-½ Σ D^-½ = I + A Aᵀ. Its
  // eigenvectors outside span(A) have eigenvalue 1; inside, p_i = A e_i/√λ_i with AᵀA = E Λ Eᵀ
  // (2×2), eigenvalue 1 + λ_i. The symmetric W = (I + Σ_i ((1 + λ_i)^-½ − 1) p_i p_iᵀ) D^-½
  // then has WᵀW = Σ⁻¹, at O(n) per call.
  std::vector<double> a0(n), a1(n);
  const double sg = std::sqrt(gain_variance), so = std::sqrt(d.offset_variance);
  for (std::size_t k = 0; k < n; ++k) {
    z[k] = r[k] / d.white_sigma_K[k];
    a0[k] = sg * d.rise_K[k] / d.white_sigma_K[k];
    a1[k] = (d.condition.time_s[k] > 0.0 ? so : 0.0) / d.white_sigma_K[k];
  }
  double g00 = 0.0, g01 = 0.0, g11 = 0.0;
  for (std::size_t k = 0; k < n; ++k) g00 += a0[k] * a0[k], g01 += a0[k] * a1[k], g11 += a1[k] * a1[k];
  // Eigen-decomposition of the symmetric 2×2 Gram matrix.
  const double mean = 0.5 * (g00 + g11), diff = 0.5 * (g00 - g11);
  const double radius = std::hypot(diff, g01);
  const double lambdas[2] = {mean + radius, mean - radius};
  // Eigenvector of the larger eigenvalue at angle phi; the other is orthogonal to it.
  const double phi = 0.5 * std::atan2(2.0 * g01, g00 - g11);
  const double e[2][2] = {{std::cos(phi), std::sin(phi)}, {-std::sin(phi), std::cos(phi)}};
  const double scale = std::max(g00, g11);
  std::vector<double> zp = z;
  for (int i = 0; i < 2; ++i) {
    if (!(lambdas[i] > 1e-12 * scale) || !(lambdas[i] > 0.0)) continue;
    const double norm = std::sqrt(lambdas[i]);
    double pz = 0.0;
    for (std::size_t k = 0; k < n; ++k) pz += (e[i][0] * a0[k] + e[i][1] * a1[k]) / norm * z[k];
    const double f = (1.0 / std::sqrt(1.0 + lambdas[i]) - 1.0) * pz;
    for (std::size_t k = 0; k < n; ++k) zp[k] += f * (e[i][0] * a0[k] + e[i][1] * a1[k]) / norm;
  }
  return zp;
}

double OptimalLambda(const std::vector<const ConditionData*>& data,
                     const std::vector<const ConditionResponse*>& responses, double lower,
                     double upper) {
  // minimise Σ w (y - o - λu)²  =>  λ* = Σ w u (y - o) / Σ w u²; the parabola's constrained
  // minimum on [lower, upper] is the clamped value.
  double num = 0.0, den = 0.0;
  for (std::size_t c = 0; c < data.size(); ++c) {
    const ConditionData& d = *data[c];
    const ConditionResponse& r = *responses[c];
    std::vector<double> y(d.rise_K.size());
    for (std::size_t k = 0; k < y.size(); ++k) y[k] = d.rise_K[k] - r.offset_K[k];
    const std::vector<double> wu = Whiten(d, r.unit_K), wy = Whiten(d, y);
    for (std::size_t k = 0; k < y.size(); ++k) {
      num += wu[k] * wy[k];
      den += wu[k] * wu[k];
    }
  }
  if (!(den > 0.0)) return lower;  // no sensitivity to λ: any value fits equally; take the bound
  return std::clamp(num / den, lower, upper);
}

namespace {

// The model's value of a measured observable and its own error (0 when it states none).
std::pair<double, double> ModelObservable(const Observable& measured, const ConditionResponse& model,
                                          const std::string& condition) {
  auto it = model.observables.find(measured.name);
  if (it == model.observables.end()) {
    throw RuntimeFailure("the forward model gives no observable `" + measured.name + "` for " + condition);
  }
  auto s = model.observable_std.find(measured.name);
  return {it->second, s == model.observable_std.end() ? 0.0 : s->second};
}

double Whitened(double measured, double measured_std, double model, double model_std) {
  return (measured - model) / std::hypot(measured_std, model_std);
}

}  // namespace

// Kept free of strings: the sampler calls it for every observable at every step.
double ObservableResidual(const Observable& measured, const ConditionResponse& model, const std::string& condition) {
  const auto [value, value_std] = ModelObservable(measured, model, condition);
  return Whitened(measured.value, measured.std, value, value_std);
}

ObservableFit FitOfObservable(const Observable& measured, const ConditionResponse& model, const std::string& condition) {
  const auto [value, value_std] = ModelObservable(measured, model, condition);
  return {condition, measured.name, measured.value, measured.std, value, value_std,
          Whitened(measured.value, measured.std, value, value_std)};
}

ProjectedFit ProjectLambda(const std::vector<ConditionData>& data,
                           const std::vector<ConditionResponse>& responses,
                           const LambdaOptions& lambda, double observable_weight, bool curves_inform_mechanics) {
  const std::size_t n = data.size();
  ProjectedFit fit;
  fit.lambda.assign(n, lambda.fixed_value);
  if (lambda.mode == LambdaMode::kShared) {
    std::vector<const ConditionData*> d;
    std::vector<const ConditionResponse*> r;
    for (std::size_t c = 0; c < n; ++c) {
      d.push_back(&data[c]);
      r.push_back(&responses[c]);
    }
    fit.lambda.assign(n, OptimalLambda(d, r, lambda.lower, lambda.upper));
  } else if (lambda.mode == LambdaMode::kPerCondition) {
    for (std::size_t c = 0; c < n; ++c) {
      fit.lambda[c] = OptimalLambda({&data[c]}, {&responses[c]}, lambda.lower, lambda.upper);
    }
  }
  for (std::size_t c = 0; c < n; ++c) {
    const ConditionData& d = data[c];
    std::vector<double> model = responses[c].RiseAt(fit.lambda[c]);
    std::vector<double> residual(model.size());
    double chi2 = 0.0, sq = 0.0;
    for (std::size_t k = 0; k < model.size(); ++k) {
      residual[k] = d.rise_K[k] - model[k];
      sq += residual[k] * residual[k];
    }
    for (double z : Whiten(d, residual)) chi2 += z * z;
    fit.points += static_cast<int>(model.size());
    fit.chi2_per_condition.push_back(chi2);
    fit.rmse_per_condition.push_back(model.empty() ? 0.0 : std::sqrt(sq / model.size()));
    fit.chi2_temperature += chi2;
    for (const Observable& o : d.observables) {
      fit.observables.push_back(FitOfObservable(o, responses[c], d.condition.name));
      fit.chi2_observables += fit.observables.back().z * fit.observables.back().z;
    }
    fit.model_K.push_back(std::move(model));
    fit.residual_K.push_back(std::move(residual));
  }
  fit.objective = (curves_inform_mechanics ? fit.chi2_temperature : 0.0) + observable_weight * fit.chi2_observables;
  return fit;
}

void HoldModelVariance(std::vector<ConditionData>& data, const std::vector<ConditionResponse>& responses) {
  if (responses.size() != data.size()) return;
  for (std::size_t c = 0; c < data.size(); ++c) {
    // A recording made from one DEM window (ConditionData::recording_is_window) differs from the
    // model's mean by that window's sampling error as well as by the model's own.
    data[c].model_gain_variance = responses[c].model_gain_variance +
                                  (data[c].recording_is_window ? responses[c].window_gain_variance : 0.0);
  }
}

std::string HoldModelVarianceAt(Problem* problem, const std::vector<double>& x, int threads, double failure_penalty) {
  const auto [record, responses] = EvaluatePointWithResponses(*problem, x, threads, failure_penalty);
  if (!record.ok) return record.error;
  HoldModelVariance(problem->data, responses);
  return "";
}

MechanicalParameters Problem::Theta(const std::vector<double>& x) const { return ThetaOf(parameters, x); }

std::vector<std::string> Problem::ConditionNames() const {
  std::vector<std::string> names;
  for (const ConditionData& d : data) names.push_back(d.condition.name);
  return names;
}

EvaluationRecord EvaluatePoint(const Problem& problem, const std::vector<double>& x, int threads,
                               double failure_penalty) {
  return EvaluatePointWithResponses(problem, x, threads, failure_penalty).first;
}

std::pair<EvaluationRecord, std::vector<ConditionResponse>> EvaluatePointWithResponses(
    const Problem& problem, const std::vector<double>& x, int threads, double failure_penalty) {
  const auto start = std::chrono::steady_clock::now();
  const MechanicalParameters theta = problem.Theta(x);
  const int n = static_cast<int>(problem.data.size());
  std::vector<ConditionResponse> responses(n);
  std::vector<std::string> errors(n);
  // Conditions are independent drum runs: run them side by side. Every exception is caught
  // inside the parallel region (one escaping it would terminate the process).
#pragma omp parallel for schedule(dynamic, 1) num_threads(std::max(1, std::min(threads, n))) if (threads > 1)
  for (int c = 0; c < n; ++c) {
    try {
      responses[c] = problem.model->Evaluate(theta, problem.data[c].condition, problem.effects);
      errors[c] = responses[c].Validate(problem.data[c].condition);
    } catch (const std::exception& e) {
      errors[c] = e.what();
    } catch (...) {
      errors[c] = "unknown failure";
    }
  }
  EvaluationRecord record = ProjectedRecord(problem, x, responses, errors, failure_penalty);
  record.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!record.ok) responses.clear();
  return {std::move(record), std::move(responses)};
}

EvaluationRecord ProjectedRecord(const Problem& problem, const std::vector<double>& x,
                                 const std::vector<ConditionResponse>& responses,
                                 const std::vector<std::string>& errors, double failure_penalty) {
  EvaluationRecord record;
  record.x = x;
  record.hash = problem.Theta(x).Hash();
  for (std::size_t c = 0; c < errors.size(); ++c) {
    if (!errors[c].empty()) {
      record.error += (record.error.empty() ? "" : "; ") + problem.data[c].condition.name + ": " + errors[c];
    }
  }
  if (record.error.empty()) {
    try {
      const ProjectedFit fit = ProjectLambda(problem.data, responses, problem.lambda, problem.observable_weight,
                                             problem.curves_inform_mechanics);
      record.ok = std::isfinite(fit.objective);
      if (!record.ok) record.error = "objective is not finite";
      record.objective = fit.objective;
      record.lambda = fit.lambda;
      record.chi2_per_condition = fit.chi2_per_condition;
      record.rmse_per_condition = fit.rmse_per_condition;
      record.chi2_observables = fit.chi2_observables;
    } catch (const std::exception& e) {
      record.error = e.what();
    }
  }
  if (!record.ok) record.objective = failure_penalty;
  return record;
}

std::vector<EvaluationRecord> BatchRunner::Run(const Problem& problem, const std::vector<std::vector<double>>& points,
                                               double failure_penalty,
                                               std::vector<std::vector<ConditionResponse>>* responses_out) {
  const std::vector<std::vector<TaskOutcome>> outcomes = RunTasks(problem, points);
  std::vector<EvaluationRecord> out(points.size());
  std::vector<std::vector<ConditionResponse>> responses(points.size());
  for (std::size_t p = 0; p < points.size(); ++p) {
    std::vector<std::string> errors(problem.data.size());
    responses[p].resize(problem.data.size());
    double wall = 0.0;
    for (std::size_t c = 0; c < problem.data.size(); ++c) {
      const TaskOutcome* o = p < outcomes.size() && c < outcomes[p].size() ? &outcomes[p][c] : nullptr;
      if (o == nullptr) errors[c] = "not evaluated";
      else if (!o->ok) errors[c] = o->error.empty() ? "failed" : o->error;
      else responses[p][c] = o->response;
      if (o != nullptr) wall = std::max(wall, o->wall_s);
    }
    out[p] = ProjectedRecord(problem, points[p], responses[p], errors, failure_penalty);
    out[p].wall_s = wall;
    if (!out[p].ok) responses[p].clear();
  }
  if (responses_out != nullptr) *responses_out = std::move(responses);
  return out;
}

std::vector<std::vector<double>> HaltonDesign(int points, int dims, std::uint64_t seed) {
  static const int primes[] = {2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53};
  if (dims > static_cast<int>(std::size(primes))) throw UsageError("Halton design supports at most 16 dimensions");
  // Cranley–Patterson rotation: one seeded uniform shift per dimension, modulo 1, keeps the
  // low discrepancy and makes the design depend on the seed.
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<double> shift(dims);
  for (double& s : shift) s = uniform(rng);
  std::vector<std::vector<double>> design(points, std::vector<double>(dims));
  for (int i = 0; i < points; ++i) {
    for (int d = 0; d < dims; ++d) {
      double f = 1.0, r = 0.0;
      for (int k = i + 1; k > 0; k /= primes[d]) {  // radical inverse of i+1 (skip the origin)
        f /= primes[d];
        r += f * (k % primes[d]);
      }
      design[i][d] = std::fmod(r + shift[d], 1.0);
    }
  }
  return design;
}

}  // namespace drumlab::calibration
