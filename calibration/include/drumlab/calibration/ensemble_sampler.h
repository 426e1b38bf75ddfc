// The affine-invariant ensemble sampler of Goodman & Weare (2010, "Ensemble samplers with affine
// invariance", Comm. Appl. Math. Comput. Sci. 5, 65), with the stretch move and the two
// half-ensemble update of emcee (Foreman-Mackey et al. 2013, PASP 125, 306): each walker X_k of one
// half moves towards or away from a random walker X_j of the other,
//   Y = X_j + z (X_k − X_j),   g(z) ∝ 1/√z on [1/a, a],
// and is accepted with probability min(1, z^(dim−1) p(Y)/p(X_k)) (G&W eq. 7; a = 2).
//
// Deterministic for a seed: the random numbers of a half-ensemble are drawn (std::mt19937_64, fixed
// order) before its log-probabilities are evaluated, so evaluating them on several threads changes
// nothing but the time. The integrated autocorrelation time uses Sokal's automatic window (Sokal
// 1997, "Monte Carlo methods in statistical mechanics: foundations and new algorithms", §3; c = 5)
// on the walker-averaged autocorrelation function, as emcee does.
#ifndef DRUMLAB_CALIBRATION_ENSEMBLE_SAMPLER_H_
#define DRUMLAB_CALIBRATION_ENSEMBLE_SAMPLER_H_

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace drumlab::calibration {

// log p(x) up to a constant; −∞ outside the support (NaN is an error). Must be thread-safe when
// EnsembleOptions::threads > 1.
using LogProbability = std::function<double(std::span<const double> x)>;

struct EnsembleOptions {
  int walkers = 32;  // even, ≥ 2·dim
  int steps = 2000;  // per walker, burn-in included
  int burn_in = 500;
  int thin = 1;      // keep every thin-th step after the burn-in
  std::uint64_t seed = 1;
  double stretch = 2.0;  // a
  int threads = 1;       // log-probabilities of a half-ensemble side by side
  // Start: `initial` (walkers × dim), or, when it is empty, centre + scale ⊙ N(0, 1) per walker,
  // redrawn (up to 1000 times) until the log-probability is finite.
  std::vector<std::vector<double>> initial;
  std::vector<double> centre;
  std::vector<double> scale;
};

inline constexpr std::array<double, 5> kEnsembleQuantiles = {0.025, 0.16, 0.5, 0.84, 0.975};

struct EnsembleResult {
  int dims = 0;
  int walkers = 0;
  int kept_steps = 0;                        // steps after burn-in and thinning
  std::vector<std::vector<double>> samples;  // kept_steps × walkers rows (step-major), dims each
  std::vector<double> log_probability;       // per sample
  double acceptance_fraction = 0.0;          // over all steps and walkers
  // τ per parameter in steps (of the kept, thinned chain, times thin), walker-averaged ACF.
  std::vector<double> autocorrelation_time;
  std::vector<double> mean, std;             // over the samples
  std::vector<std::vector<double>> covariance;
  std::vector<std::array<double, 5>> quantiles;  // per parameter, at kEnsembleQuantiles (linear interpolation)
  std::string warning;  // set when the kept chain is shorter than 50 τ
};

// Throws UsageError for bad options (naming the field) and RuntimeFailure when the callback returns
// NaN or no finite starting point is found.
EnsembleResult SampleEnsemble(const LogProbability& log_probability, const EnsembleOptions& options);

// Sokal's integrated autocorrelation time of one parameter, `chains` (walkers × steps): the
// walker-averaged normalised autocorrelation ρ(t), τ(M) = 1 + 2 Σ_{t=1..M} ρ(t), and the smallest
// window M ≥ c τ(M). Infinite when no walker moves; UsageError for chains of unequal length.
double IntegratedAutocorrelationTime(const std::vector<std::vector<double>>& chains, double c = 5.0);

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_ENSEMBLE_SAMPLER_H_
