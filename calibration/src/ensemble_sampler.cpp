#include "drumlab/calibration/ensemble_sampler.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <random>

#include <fmt/format.h>
#include <gsl/gsl_fft_halfcomplex.h>
#include <gsl/gsl_fft_real.h>

#include "drumlab/core/errors.h"
#include "draws.h"

namespace drumlab::calibration {
namespace {

constexpr int kStartDraws = 1000;
constexpr double kChainLengthInTaus = 50.0;

void Validate(const EnsembleOptions& o, int dims) {
  if (dims < 1) throw UsageError("ensemble sampler: initial or centre: no parameters");
  if (o.walkers < 2 * dims || o.walkers % 2 != 0) {
    throw UsageError(fmt::format("ensemble sampler: walkers = {}: expected an even number ≥ 2·dim = {}", o.walkers,
                                 2 * dims));
  }
  if (o.steps < 1) throw UsageError(fmt::format("ensemble sampler: steps = {}: expected at least 1", o.steps));
  if (o.burn_in < 0 || o.burn_in >= o.steps) {
    throw UsageError(fmt::format("ensemble sampler: burn_in = {}: expected 0 ≤ burn_in < steps = {}", o.burn_in, o.steps));
  }
  if (o.thin < 1) throw UsageError(fmt::format("ensemble sampler: thin = {}: expected at least 1", o.thin));
  if (!(o.stretch > 1.0 && std::isfinite(o.stretch))) {
    throw UsageError(fmt::format("ensemble sampler: stretch = {}: expected a > 1", o.stretch));
  }
  if (o.threads < 1) throw UsageError(fmt::format("ensemble sampler: threads = {}: expected at least 1", o.threads));
  if (!o.initial.empty()) {
    if (static_cast<int>(o.initial.size()) != o.walkers) {
      throw UsageError(fmt::format("ensemble sampler: initial: {} positions for {} walkers", o.initial.size(), o.walkers));
    }
    for (int k = 0; k < o.walkers; ++k) {
      if (static_cast<int>(o.initial[k].size()) != dims) {
        throw UsageError(fmt::format("ensemble sampler: initial[{}]: {} values, expected {}", k, o.initial[k].size(), dims));
      }
      for (int i = 0; i < dims; ++i) {
        if (!std::isfinite(o.initial[k][i])) {
          throw UsageError(fmt::format("ensemble sampler: initial[{}][{}] is not a finite number", k, i));
        }
      }
    }
    return;
  }
  if (static_cast<int>(o.scale.size()) != dims) {
    throw UsageError(fmt::format("ensemble sampler: scale: {} values for {} parameters", o.scale.size(), dims));
  }
  for (int i = 0; i < dims; ++i) {
    if (!std::isfinite(o.centre[i])) throw UsageError(fmt::format("ensemble sampler: centre[{}] is not a finite number", i));
    if (!(std::isfinite(o.scale[i]) && o.scale[i] > 0.0)) {
      throw UsageError(fmt::format("ensemble sampler: scale[{}] = {}: expected a positive number", i, o.scale[i]));
    }
  }
}

double Checked(double lp, const std::vector<double>& x) {
  if (std::isnan(lp)) {
    std::string at;
    for (double v : x) at += (at.empty() ? "" : ", ") + fmt::format("{:.17g}", v);
    throw RuntimeFailure("ensemble sampler: the log-probability is NaN at (" + at + ")");
  }
  return lp;
}

// log p at every point, side by side when threads > 1 (each point is independent of the others).
std::vector<double> Evaluate(const LogProbability& log_probability, const std::vector<std::vector<double>>& points,
                             int threads) {
  const int n = static_cast<int>(points.size());
  std::vector<double> lp(n);
  std::vector<std::exception_ptr> errors(n);
#pragma omp parallel for schedule(static) num_threads(std::max(1, std::min(threads, n))) if (threads > 1)
  for (int k = 0; k < n; ++k) {
    try {
      lp[k] = Checked(log_probability(points[k]), points[k]);
    } catch (...) {
      errors[k] = std::current_exception();
    }
  }
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  return lp;
}

std::vector<std::vector<double>> StartingPositions(const LogProbability& log_probability, const EnsembleOptions& o,
                                                   int dims, std::mt19937_64& rng, std::vector<double>* lp) {
  if (!o.initial.empty()) {
    *lp = Evaluate(log_probability, o.initial, o.threads);
    for (int k = 0; k < o.walkers; ++k) {
      if (!std::isfinite((*lp)[k])) {
        throw UsageError(fmt::format("ensemble sampler: initial[{}]: the log-probability is {} (outside the support)", k,
                                     (*lp)[k]));
      }
    }
    return o.initial;
  }
  std::vector<std::vector<double>> x(o.walkers, std::vector<double>(dims));
  lp->assign(o.walkers, 0.0);
  for (int k = 0; k < o.walkers; ++k) {
    int draw = 0;
    do {
      if (++draw > kStartDraws) {
        throw RuntimeFailure(fmt::format(
            "ensemble sampler: no finite log-probability in {} draws around the centre for walker {}", kStartDraws, k));
      }
      for (int i = 0; i < dims; ++i) x[k][i] = o.centre[i] + o.scale[i] * Normal(rng);
      (*lp)[k] = Checked(log_probability(x[k]), x[k]);
    } while (!std::isfinite((*lp)[k]));
  }
  return x;
}

// Linear interpolation between order statistics (the default of R and numpy).
double Quantile(const std::vector<double>& sorted, double q) {
  const double h = q * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  if (lo + 1 >= sorted.size()) return sorted.back();
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[lo + 1] - sorted[lo]);
}

}  // namespace

double IntegratedAutocorrelationTime(const std::vector<std::vector<double>>& chains, double c) {
  if (chains.empty() || chains[0].size() < 2) return std::numeric_limits<double>::infinity();
  const std::size_t n = chains[0].size();
  for (std::size_t w = 1; w < chains.size(); ++w) {
    if (chains[w].size() != n) {
      throw UsageError(fmt::format("autocorrelation time: chains[{}] has {} steps, chains[0] {}", w, chains[w].size(), n));
    }
  }
  std::size_t padded = 1;
  while (padded < 2 * n) padded *= 2;  // no wrap-around of lags < n
  std::vector<double> rho(n, 0.0), work(padded);
  int used = 0;
  for (const std::vector<double>& chain : chains) {
    double mean = 0.0;
    for (double v : chain) mean += v;
    mean /= static_cast<double>(n);
    std::fill(work.begin(), work.end(), 0.0);
    for (std::size_t t = 0; t < n; ++t) work[t] = chain[t] - mean;
    // Autocovariance by the Wiener–Khinchin theorem: the inverse transform of the power spectrum.
    gsl_fft_real_radix2_transform(work.data(), 1, padded);
    work[0] *= work[0];
    work[padded / 2] *= work[padded / 2];
    for (std::size_t k = 1; k < padded / 2; ++k) {
      work[k] = work[k] * work[k] + work[padded - k] * work[padded - k];
      work[padded - k] = 0.0;
    }
    gsl_fft_halfcomplex_radix2_inverse(work.data(), 1, padded);
    if (!(work[0] > 0.0)) continue;  // a walker that never moved carries no correlation information
    for (std::size_t t = 0; t < n; ++t) rho[t] += work[t] / work[0];
    ++used;
  }
  if (used == 0) return std::numeric_limits<double>::infinity();
  double tau = 1.0;
  for (std::size_t m = 1; m < n; ++m) {
    tau += 2.0 * rho[m] / used;
    if (static_cast<double>(m) >= c * tau) return tau;
  }
  return tau;  // no window fits: the chain is far too short, and the estimate says so by its size
}

EnsembleResult SampleEnsemble(const LogProbability& log_probability, const EnsembleOptions& options) {
  const int dims = static_cast<int>(!options.initial.empty() ? options.initial[0].size() : options.centre.size());
  Validate(options, dims);
  const int walkers = options.walkers, half = walkers / 2;
  const double a = options.stretch;
  std::mt19937_64 rng(options.seed);
  std::vector<double> lp;
  std::vector<std::vector<double>> x = StartingPositions(log_probability, options, dims, rng, &lp);
  for (int i = 0; i < dims; ++i) {
    // The stretch move keeps the ensemble inside the affine hull of its starting positions.
    const bool spread = std::any_of(x.begin(), x.end(), [&](const std::vector<double>& w) { return w[i] != x[0][i]; });
    if (!spread) throw UsageError(fmt::format("ensemble sampler: every walker starts with the same parameter {}", i));
  }

  EnsembleResult result;
  result.dims = dims;
  result.walkers = walkers;
  long long accepted = 0;
  std::vector<std::vector<double>> proposals(half, std::vector<double>(dims));
  std::vector<double> log_z(half), log_u(half);
  for (int step = 0; step < options.steps; ++step) {
    for (int h = 0; h < 2; ++h) {
      const int active = h * half, other = (1 - h) * half;
      // All draws of this half first (fixed order), then the evaluations, then the decisions.
      for (int k = 0; k < half; ++k) {
        const int j = other + static_cast<int>(rng() % static_cast<std::uint64_t>(half));
        const double s = (a - 1.0) * Uniform(rng) + 1.0;
        const double z = s * s / a;  // g(z) ∝ 1/√z on [1/a, a] (G&W eq. 9)
        log_z[k] = std::log(z);
        log_u[k] = std::log(Uniform(rng));
        for (int i = 0; i < dims; ++i) proposals[k][i] = x[j][i] + z * (x[active + k][i] - x[j][i]);
      }
      const std::vector<double> lp_new = Evaluate(log_probability, proposals, options.threads);
      for (int k = 0; k < half; ++k) {
        const int w = active + k;
        // G&W eq. 7: accept with probability min(1, z^(dim−1) p(Y)/p(X)).
        if (lp_new[k] > -std::numeric_limits<double>::infinity() &&
            log_u[k] < (dims - 1) * log_z[k] + lp_new[k] - lp[w]) {
          x[w] = proposals[k];
          lp[w] = lp_new[k];
          ++accepted;
        }
      }
    }
    if (step >= options.burn_in && (step - options.burn_in) % options.thin == 0) {
      for (int w = 0; w < walkers; ++w) {
        result.samples.push_back(x[w]);
        result.log_probability.push_back(lp[w]);
      }
      ++result.kept_steps;
    }
  }
  result.acceptance_fraction = static_cast<double>(accepted) / (static_cast<double>(options.steps) * walkers);

  const std::size_t n = result.samples.size();
  result.mean.assign(dims, 0.0);
  for (const auto& s : result.samples) {
    for (int i = 0; i < dims; ++i) result.mean[i] += s[i];
  }
  for (double& m : result.mean) m /= static_cast<double>(n);
  result.covariance.assign(dims, std::vector<double>(dims, 0.0));
  for (const auto& s : result.samples) {
    for (int i = 0; i < dims; ++i) {
      for (int j = 0; j < dims; ++j) result.covariance[i][j] += (s[i] - result.mean[i]) * (s[j] - result.mean[j]);
    }
  }
  const double denominator = n > 1 ? static_cast<double>(n - 1) : 1.0;
  for (auto& row : result.covariance) {
    for (double& v : row) v /= denominator;
  }
  result.std.resize(dims);
  result.quantiles.resize(dims);
  result.autocorrelation_time.resize(dims);
  std::vector<double> column(n);
  std::vector<std::vector<double>> chains(walkers, std::vector<double>(result.kept_steps));
  double tau_max = 0.0;
  for (int i = 0; i < dims; ++i) {
    result.std[i] = std::sqrt(result.covariance[i][i]);
    for (std::size_t r = 0; r < n; ++r) column[r] = result.samples[r][i];
    std::sort(column.begin(), column.end());
    for (std::size_t q = 0; q < kEnsembleQuantiles.size(); ++q) result.quantiles[i][q] = Quantile(column, kEnsembleQuantiles[q]);
    for (int t = 0; t < result.kept_steps; ++t) {
      for (int w = 0; w < walkers; ++w) chains[w][t] = result.samples[static_cast<std::size_t>(t) * walkers + w][i];
    }
    result.autocorrelation_time[i] = options.thin * IntegratedAutocorrelationTime(chains);
    tau_max = std::max(tau_max, result.autocorrelation_time[i]);
  }
  const double kept_span = static_cast<double>(result.kept_steps) * options.thin;
  if (!(kept_span >= kChainLengthInTaus * tau_max)) {
    result.warning = fmt::format(
        "the chain after burn-in ({:g} steps) is shorter than {:g} autocorrelation times (τ up to {:.3g} steps): "
        "τ and the posterior's summaries are unreliable; run at least {:.0f} steps after burn-in",
        kept_span, kChainLengthInTaus, tau_max, kChainLengthInTaus * tau_max);
  }
  return result;
}

}  // namespace drumlab::calibration
