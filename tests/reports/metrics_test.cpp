#include "drumlab/reports/metrics.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "drumlab/reports/report.h"

namespace drumlab::reports {
namespace {

TEST(ReportsMetrics, CurveMetricsByHand) {
  // residuals measured - simulated = 0, 0, -1: RMSE sqrt(1/3), MAE 1/3, max 1,
  // SS_tot about the mean 2 = 2, so R² = 1 - 1/2.
  const std::vector<double> t = {0.0, 1.0, 2.0};
  const std::vector<double> measured = {1.0, 2.0, 3.0};
  const std::vector<double> simulated = {1.0, 2.0, 4.0};
  const CurveMetrics m = CompareCurves(t, measured, t, simulated);
  EXPECT_EQ(m.points, 3);
  EXPECT_EQ(m.outside, 0);
  EXPECT_NEAR(m.rmse_K, std::sqrt(1.0 / 3.0), 1e-15);
  EXPECT_NEAR(m.mae_K, 1.0 / 3.0, 1e-15);
  EXPECT_DOUBLE_EQ(m.max_abs_K, 1.0);
  EXPECT_NEAR(m.r2, 0.5, 1e-15);
  EXPECT_NEAR(m.bias_K, -1.0 / 3.0, 1e-15);
  EXPECT_DOUBLE_EQ(m.residual_K[2], -1.0);
}

TEST(ReportsMetrics, PointsOutsideTheSimulatedRangeAreNotCompared) {
  const std::vector<double> tm = {0.0, 5.0, 10.0, 15.0};
  const std::vector<double> measured = {0.0, 1.0, 2.0, 3.0};
  const std::vector<double> ts = {0.0, 10.0};
  const std::vector<double> simulated = {0.5, 2.5};  // interpolated: 0.5, 1.5, 2.5
  const CurveMetrics m = CompareCurves(tm, measured, ts, simulated);
  EXPECT_EQ(m.points, 3);
  EXPECT_EQ(m.outside, 1);
  EXPECT_NEAR(m.rmse_K, 0.5, 1e-15);
  EXPECT_TRUE(std::isnan(m.residual_K[3]));
  // No overlap at all: nothing compared, no made-up metric.
  const std::vector<double> late = {100.0, 200.0};
  const CurveMetrics none = CompareCurves(tm, measured, late, simulated);
  EXPECT_EQ(none.points, 0);
  EXPECT_EQ(none.rmse_K, 0.0);
}

TEST(ReportsMetrics, HeatSharesSumToOneAndDropEmptyIntervals) {
  const std::vector<double> t = {0.0, 1.0, 2.0, 3.0};
  std::array<std::vector<double>, kHeatSeries> heat;
  const double w[kHeatSeries] = {3.0, 1.0, 0.5, 0.25, 2.0, 0.25};  // sums to 7
  for (int s = 0; s < kHeatSeries; ++s)
    heat[static_cast<std::size_t>(s)] = {0.0, w[s], 2.0 * w[s], s == 0 ? 1.0 : 0.0};
  const HeatShares shares = ComputeHeatShares(t, heat);
  ASSERT_EQ(shares.time_s.size(), 3u);
  EXPECT_EQ(shares.dropped, 1);
  EXPECT_DOUBLE_EQ(shares.time_s[0], 1.0);
  for (std::size_t k = 0; k < shares.time_s.size(); ++k) {
    double sum = 0.0;
    for (const auto& s : shares.share) sum += s[k];
    EXPECT_NEAR(sum, 1.0, 1e-15);
  }
  EXPECT_NEAR(shares.share[0][0], 3.0 / 7.0, 1e-15);
  EXPECT_NEAR(shares.share[4][1], 2.0 / 7.0, 1e-15);
  EXPECT_DOUBLE_EQ(shares.share[0][2], 1.0);  // only sliding p-p in the last interval
}

TEST(ReportsMetrics, NumberFormatting) {
  EXPECT_EQ(FormatNumber(0.1234), "0.1234");
  EXPECT_EQ(FormatNumber(123.456), "123.456");
  EXPECT_EQ(FormatNumber(1.5e-7), "1.5e-07");
  EXPECT_EQ(FormatNumber(42.0), "42");
  EXPECT_EQ(FormatNumber(-0.0), "0");
  EXPECT_EQ(FormatNumber(std::sqrt(1.0 / 3.0), 4), "0.5774");
  EXPECT_EQ(FormatNumber(std::nan("")), "nan");
}

}  // namespace
}  // namespace drumlab::reports
