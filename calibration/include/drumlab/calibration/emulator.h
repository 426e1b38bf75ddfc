// Gaussian-process emulators of one scalar model output over the mechanical parameters, fitted to
// the outputs of a design (design.h) whose every point carries its known sampling noise (a DEM
// window's mean is one random realisation; its standard error² is that point's noise variance).
//
// Model (Rasmussen & Williams 2006, "Gaussian Processes for Machine Learning", R&W below):
//   y_i = h(u_i)ᵀβ + f(u_i) + ε_i,   ε_i ~ N(0, s_i² + σ_n²),   f ~ GP(0, k),
// u the inputs scaled to the unit box of the design's bounds, s_i² the known noise, σ_n² a fitted
// homoscedastic nugget, h = (1) or (1, u − ½) (MeanFunction) with β under a vague prior, i.e.
// generalised least squares (R&W §2.7, eqs. 2.41–2.42: the linear mean lets the emulator
// extrapolate to the edges of the box instead of falling back to a constant), and the Matérn 5/2
// kernel with ARD length scales ℓ_k (R&W eq. 4.17, r² = Σ_k (Δu_k/ℓ_k)²):
//   k(r) = σ_f² (1 + √5 r + 5r²/3) exp(−√5 r).
// Hyperparameters (ℓ, σ_f², σ_n²) maximise the restricted log marginal likelihood, the vague-prior
// limit of R&W eq. 2.43 (REML, β integrated out):
//   log L = −½ yᵀPy − ½ log|K| − ½ log|FᵀK⁻¹F| − (n − p)/2 log 2π,  P = K⁻¹ − K⁻¹F(FᵀK⁻¹F)⁻¹FᵀK⁻¹,
// with its analytic gradient ∂log L/∂θ = ½ tr((PyyᵀP − P) ∂K/∂θ), by NLopt's L-BFGS from seeded
// starts in log space.
#ifndef DRUMLAB_CALIBRATION_EMULATOR_H_
#define DRUMLAB_CALIBRATION_EMULATOR_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/design.h"

namespace drumlab::calibration {

enum class MeanFunction { kConstant, kLinear };

// One output at n design points.
struct TrainingData {
  ParameterBox box;                         // scales the inputs to the unit box
  std::vector<std::vector<double>> inputs;  // n × dims, box units
  std::vector<double> outputs;              // n, the output's units
  std::vector<double> noise_variance;       // n, known (sampling error²), output units²

  // What is wrong, with the field's path ("inputs[3]: 3 values for 2 parameters"); empty if fine.
  std::string Check() const;
};

struct Hyperparameters {
  std::vector<double> length_scales;  // one per parameter, in units of the unit box
  double signal_variance = 1.0;       // σ_f², output units²
  double nugget_variance = 0.0;       // σ_n², output units², on top of every point's known noise
};

struct GaussianProcessOptions {
  MeanFunction mean = MeanFunction::kLinear;
  int starts = 8;                  // L-BFGS starts: a central one, then seeded draws in the bounds
  std::uint64_t seed = 1;
  int max_evaluations_per_start = 400;
  double min_length_scale = 0.05;  // unit box
  double max_length_scale = 20.0;
  // Bounds of σ_f² and σ_n² relative to the outputs' sample variance.
  double min_relative_signal = 1e-8, max_relative_signal = 1e4;
  double min_relative_nugget = 1e-10, max_relative_nugget = 1.0;
};

struct FitReport {
  double log_marginal_likelihood = 0.0;  // restricted (R&W eq. 2.43, vague prior)
  double jitter_variance = 0.0;          // added to K's diagonal for a stable Cholesky (0: none)
  int starts = 0;                        // 0: hyperparameters given, not fitted
  int evaluations = 0;
  std::vector<std::string> warnings;     // length scales or nugget at a bound, jitter
};

struct Prediction {
  double mean = 0.0;
  double variance = 0.0;              // of the latent f, with the GLS mean's uncertainty (R&W eq. 2.42)
  double observation_variance = 0.0;  // variance + nugget: a new observation without its known noise
};

// Leave-one-out predictions from one factorisation (R&W eqs. 5.10–5.12, with P for K⁻¹ so that β
// is re-estimated without point i — Dubrule 1983, Math. Geol. 15, 687):
//   μ_−i = y_i − [Py]_i / P_ii,   σ²_−i = 1/P_ii − (s_i² + σ_n²)   (latent; 1/P_ii predicts y_i).
struct LeaveOneOut {
  std::vector<double> mean;          // μ_−i
  std::vector<double> variance;      // σ²_−i, latent
  std::vector<double> residual;      // y_i − μ_−i
  std::vector<double> standardised;  // z_i = (y_i − μ_−i) / √(σ²_−i + s_i² + σ_n²)
  double rmse = 0.0;                 // of the residuals (include each point's own noise)
  double rms_standardised = 0.0;     // ≈ 1 for a calibrated emulator
  double rms_latent_std = 0.0;       // √mean σ²_−i: the emulator's own error
  double mean_noise_std = 0.0;       // mean s_i: the design's sampling noise
};

class GaussianProcess {
 public:
  // Fits the hyperparameters (options) and factorises. Throws UsageError for bad data or options,
  // RuntimeFailure when K is not positive definite even with the largest jitter.
  static GaussianProcess Fit(TrainingData data, const GaussianProcessOptions& options = {});
  // The emulator with the given hyperparameters (no fit): for stored emulators and brute-force checks.
  static GaussianProcess WithHyperparameters(TrainingData data, MeanFunction mean, const Hyperparameters& h);
  // The restricted log marginal likelihood at h and, if gradient is not null, its gradient with
  // respect to (log ℓ_1 … log ℓ_d, log σ_f², log σ_n²).
  static double LogMarginalLikelihood(const TrainingData& data, MeanFunction mean, const Hyperparameters& h,
                                      std::vector<double>* gradient = nullptr);

  // At x (box units; outside the box the linear mean extrapolates). Thread-safe, as are all the
  // const members (an MCMC may call them from several threads).
  Prediction Predict(std::span<const double> x) const;
  // ∂mean/∂x_k in output units per box unit.
  std::vector<double> MeanGradient(std::span<const double> x) const;
  LeaveOneOut LeaveOneOutPredictions() const;

  const TrainingData& data() const;
  MeanFunction mean_function() const;
  const Hyperparameters& hyperparameters() const;
  const std::vector<double>& mean_coefficients() const;  // β over h = (1, u − ½)
  const FitReport& report() const;
  int dims() const { return data().box.dims(); }

  // Everything needed to rebuild it: a reloaded emulator predicts bit for bit the same.
  nlohmann::json ToJson() const;
  // Throws InputError "SOURCE: PATH: what is wrong" (`path` prefixes the JSON paths).
  static GaussianProcess FromJson(const nlohmann::json& json, std::string_view source, const std::string& path = "");

 private:
  struct Impl;
  static std::shared_ptr<Impl> MakeImpl(TrainingData data, MeanFunction mean, const Hyperparameters& h);
  explicit GaussianProcess(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<const Impl> impl_;  // immutable once built: copies share it
};

// One output's values over the design, for EmulatorSet::Fit.
struct OutputSamples {
  std::string name;                    // "dynamic_angle_deg", "absorbed_power_W.sliding", …
  std::vector<double> values;          // n
  std::vector<double> noise_variance;  // n
};

// One emulator per named output of one condition, all on the same design.
class EmulatorSet {
 public:
  EmulatorSet() = default;
  // Fits the outputs side by side (`threads` OpenMP threads); each fit is deterministic, so the set
  // does not depend on the thread count.
  static EmulatorSet Fit(std::string condition, const ParameterBox& box,
                         const std::vector<std::vector<double>>& inputs, const std::vector<OutputSamples>& outputs,
                         const GaussianProcessOptions& options = {}, int threads = 1);

  const std::string& condition() const { return condition_; }
  std::vector<std::string> output_names() const;
  // Throws UsageError for an output the set does not have.
  const GaussianProcess& at(const std::string& output) const;
  const std::map<std::string, GaussianProcess>& emulators() const { return emulators_; }
  std::map<std::string, Prediction> Predict(std::span<const double> x) const;

  nlohmann::json ToJson() const;
  static EmulatorSet FromJson(const nlohmann::json& json, std::string_view source);
  void Write(const std::filesystem::path& path) const;  // atomically
  static EmulatorSet Read(const std::filesystem::path& path);

 private:
  std::string condition_;
  std::map<std::string, GaussianProcess> emulators_;
};

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_EMULATOR_H_
