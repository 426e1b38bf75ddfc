#include "drumlab/core/curves.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"

namespace drumlab {
namespace {

std::filesystem::path TempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("drumlab_curves_" + std::to_string(::getpid()) + "_" + name);
}

TEST(Curves, CsvRoundTripKeepsEveryValue) {
  ExperimentCurve a;
  a.condition = ConditionName(55, 800);
  a.rpm = 55;
  a.particles = 800;
  a.repeats_K = {{0.0, 1.1, 2.05}, {0.0, 1.3, 2.15}, {0.0, 1.2, 2.10}};
  a.time_s = {0, 300, 600};
  a.AggregateRepeats(1);
  EXPECT_EQ(a.condition, "rpm55_n800");
  EXPECT_NEAR(a.temperature_rise_K[1], 1.2, 1e-12);
  EXPECT_NEAR(a.std_K[1], 0.1, 1e-12);  // sample std, ddof = 1
  ExperimentCurve b = a;
  b.condition = ConditionName(15, 600);
  b.rpm = 15;
  b.particles = 600;
  const auto path = TempPath("roundtrip.csv");
  WriteCurvesCsv(path, {a, b});
  const std::string text = ReadFile(path);
  EXPECT_NE(text.find("condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n"), std::string::npos);
  const auto back = ReadCurvesCsv(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].condition, "rpm55_n800");
  EXPECT_EQ(back[1].particles, 600);
  EXPECT_EQ(back[0].repeats, 3);
  EXPECT_EQ(back[0].ddof, 1);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_DOUBLE_EQ(back[0].time_s[k], a.time_s[k]);
    EXPECT_NEAR(back[0].temperature_rise_K[k], a.temperature_rise_K[k], 1e-9);
    EXPECT_NEAR(back[0].std_K[k], a.std_K[k], 1e-9);
  }
  std::filesystem::remove(path);
}

void ExpectRejected(const std::string& body, const std::string& fragment) {
  const auto path = TempPath("bad.csv");
  { std::ofstream(path) << body; }
  try {
    ReadCurvesCsv(path);
    ADD_FAILURE() << "accepted: " << body;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(Curves, MalformedRowsNameLineAndColumn) {
  const std::string header = "condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n";
  ExpectRejected("time,T\n", ":1: expected the header");
  ExpectRejected(header + "c,55,800,0,0.1,0.0,5\nc,55,800,abc,0.2,0.1,5\n", ":3: column `time_s`: expected a number");
  ExpectRejected(header + "c,55,800,0,0.1,0.0\n", ":2: expected 7 comma-separated fields, got 6");
  ExpectRejected(header + "c,55,800,10,0.1,0.0,5\nc,55,800,5,0.2,0.1,5\n", ":3: column `time_s`: times");
  ExpectRejected(header + "c,55,800,0,0.1,-1,5\n", "column `std_K`: expected >= 0");
  ExpectRejected(header + "c,55,80.5,0,0.1,0.1,5\n", "column `particles`: expected a positive integer");
  ExpectRejected("", "empty file");
}

TEST(Curves, LinearInterpolationClampsOrRefusesOutsideTheRange) {
  const std::vector<double> x = {0.0, 10.0, 20.0};
  const std::vector<double> y = {1.0, 3.0, 2.0};
  for (OutsideRange outside : {OutsideRange::kClamp, OutsideRange::kNan}) {
    EXPECT_DOUBLE_EQ(InterpolateLinear(x, y, 0.0, outside), 1.0);
    EXPECT_DOUBLE_EQ(InterpolateLinear(x, y, 5.0, outside), 2.0);
    EXPECT_DOUBLE_EQ(InterpolateLinear(x, y, 15.0, outside), 2.5);
    EXPECT_DOUBLE_EQ(InterpolateLinear(x, y, 20.0, outside), 2.0);
    EXPECT_TRUE(std::isnan(InterpolateLinear({}, {}, 1.0, outside)));
    EXPECT_TRUE(std::isnan(InterpolateLinear(x, y, std::nan(""), outside)));
  }
  EXPECT_TRUE(std::isnan(InterpolateLinear(x, y, -0.1, OutsideRange::kNan)));
  EXPECT_TRUE(std::isnan(InterpolateLinear(x, y, 20.1, OutsideRange::kNan)));
  EXPECT_DOUBLE_EQ(InterpolateLinear(x, y, -0.1, OutsideRange::kClamp), 1.0);
  EXPECT_DOUBLE_EQ(InterpolateLinear(x, y, 20.1, OutsideRange::kClamp), 2.0);
}

}  // namespace
}  // namespace drumlab
