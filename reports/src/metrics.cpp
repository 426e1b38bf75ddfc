#include "drumlab/reports/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "drumlab/core/curves.h"

namespace drumlab::reports {

CurveMetrics CompareCurves(std::span<const double> measured_time_s,
                           std::span<const double> measured_K,
                           std::span<const double> simulated_time_s,
                           std::span<const double> simulated_K) {
  CurveMetrics m;
  const std::size_t n = std::min(measured_time_s.size(), measured_K.size());
  m.simulated_K.assign(n, std::numeric_limits<double>::quiet_NaN());
  m.residual_K.assign(n, std::numeric_limits<double>::quiet_NaN());
  double sum_sq = 0.0, sum_abs = 0.0, sum = 0.0, sum_measured = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double sim = InterpolateLinear(simulated_time_s, simulated_K, measured_time_s[k], OutsideRange::kNan);
    if (!std::isfinite(sim) || !std::isfinite(measured_K[k])) {
      ++m.outside;
      continue;
    }
    const double r = measured_K[k] - sim;
    m.simulated_K[k] = sim;
    m.residual_K[k] = r;
    ++m.points;
    sum_sq += r * r;
    sum_abs += std::abs(r);
    sum += r;
    sum_measured += measured_K[k];
    m.max_abs_K = std::max(m.max_abs_K, std::abs(r));
  }
  if (m.points == 0) return m;
  const double count = static_cast<double>(m.points);
  m.rmse_K = std::sqrt(sum_sq / count);
  m.mae_K = sum_abs / count;
  m.bias_K = sum / count;
  const double mean = sum_measured / count;
  double ss_tot = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(m.residual_K[k])) continue;
    ss_tot += (measured_K[k] - mean) * (measured_K[k] - mean);
  }
  // A flat measured curve has no variance to explain: R² is undefined.
  m.r2 = ss_tot > 0.0 ? 1.0 - sum_sq / ss_tot : std::numeric_limits<double>::quiet_NaN();
  return m;
}

HeatShares ComputeHeatShares(std::span<const double> time_s,
                             const std::array<std::vector<double>, kHeatSeries>& heat_J) {
  HeatShares shares;
  for (std::size_t k = 0; k < time_s.size(); ++k) {
    double total = 0.0;
    for (int s = 0; s < kHeatSeries; ++s) {
      const auto& series = heat_J[static_cast<std::size_t>(s)];
      if (k < series.size() && std::isfinite(series[k]) && series[k] > 0.0) total += series[k];
    }
    if (!(total > 0.0)) {
      ++shares.dropped;
      continue;
    }
    shares.time_s.push_back(time_s[k]);
    for (int s = 0; s < kHeatSeries; ++s) {
      const auto& series = heat_J[static_cast<std::size_t>(s)];
      const double v = (k < series.size() && std::isfinite(series[k]) && series[k] > 0.0) ? series[k] : 0.0;
      shares.share[static_cast<std::size_t>(s)].push_back(v / total);
    }
  }
  return shares;
}

}  // namespace drumlab::reports
