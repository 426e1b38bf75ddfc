#include "drumlab/core/blocking.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace drumlab {

BlockedMean BlockedMeanAndError(std::span<const double> series) {
  BlockedMean out;
  out.samples = series.size();
  if (series.empty()) return out;
  for (double v : series) out.mean += v;
  out.mean /= static_cast<double>(series.size());
  // The deviations at every level are taken from the whole series' mean (a dropped odd sample
  // moves the block means' own mean a little; the series' mean is the estimate being judged).
  std::vector<double> x(series.begin(), series.end());
  while (x.size() >= 4) {
    double ss = 0.0;
    for (double v : x) ss += (v - out.mean) * (v - out.mean);
    const double n = static_cast<double>(x.size());
    out.standard_error = std::max(out.standard_error, std::sqrt(ss / (n - 1.0) / n));
    std::vector<double> half(x.size() / 2);
    for (std::size_t k = 0; k < half.size(); ++k) half[k] = 0.5 * (x[2 * k] + x[2 * k + 1]);
    x = std::move(half);
  }
  return out;
}

}  // namespace drumlab
