#include "drumlab/core/blocking.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace drumlab {
namespace {

TEST(Blocking, ShortSeriesGiveThePlainStandardErrorOrNone) {
  const std::vector<double> four = {1, 2, 3, 4};
  const BlockedMean b = BlockedMeanAndError(four);
  EXPECT_DOUBLE_EQ(b.mean, 2.5);
  EXPECT_DOUBLE_EQ(b.standard_error, std::sqrt(5.0 / 3.0 / 4.0));  // s/√n, no second level
  EXPECT_EQ(b.samples, 4u);
  const std::vector<double> three = {1, 2, 6};
  EXPECT_DOUBLE_EQ(BlockedMeanAndError(three).mean, 3.0);
  EXPECT_EQ(BlockedMeanAndError(three).standard_error, 0.0);
  EXPECT_EQ(BlockedMeanAndError({}).samples, 0u);
}

// AR(1) with φ = 0.9: the error of the mean is √((1+φ)/(1−φ)) ≈ 4.4 times the plain s/√n; blocking
// recovers it, the plain estimate does not.
TEST(Blocking, CorrelatedSeriesGetTheirLargerError) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double phi = 0.9;
  std::vector<double> x(1 << 14);
  double v = 0.0;
  for (double& s : x) s = v = phi * v + gauss(rng);
  double mean = 0.0, ss = 0.0;
  for (double s : x) mean += s / x.size();
  for (double s : x) ss += (s - mean) * (s - mean);
  const double plain = std::sqrt(ss / (x.size() - 1.0) / x.size());
  const double blocked = BlockedMeanAndError(x).standard_error;
  EXPECT_GT(blocked, 3.0 * plain);
  EXPECT_NEAR(blocked / plain, std::sqrt((1 + phi) / (1 - phi)), 1.5);
  // Independent samples: blocking stays near the plain error (the largest level's noise aside).
  for (double& s : x) s = gauss(rng);
  const double white = BlockedMeanAndError(x).standard_error;
  EXPECT_NEAR(white * std::sqrt(x.size()), 1.0, 0.35);
}

}  // namespace
}  // namespace drumlab
