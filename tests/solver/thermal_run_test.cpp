// solver::Run end to end on a tiny bed: files, summary keys, heat = lambda x dissipated, reuse of
// the stored window without new mechanics, and option validation.
#include <gtest/gtest.h>

#include <filesystem>
#include <cmath>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/progress.h"
#include "drumlab/solver/dem.h"
#include "drumlab/solver/run.h"
#include "drumlab/solver/thermal.h"

namespace drumlab::solver {
namespace {

SimulationConfig Tiny(const std::string& mode) {
  SimulationConfig c;
  c.particles.count = 24;
  c.drum.rpm = 55.0;
  c.run.threads = 1;
  c.run.time_step_s = 2e-5;
  c.run.settle_max_s = 0.15;
  c.run.duration_s = 30.0;
  c.run.log_every_steps = 1000000;
  c.thermal.mode = mode;
  c.thermal.lambda = 0.19;
  c.thermal.window_start_s = 0.1;
  c.thermal.window_length_s = 0.1;
  c.thermal.sample_interval_s = 0.002;
  c.thermal.replay_step_s = 0.02;
  c.thermal.output_interval_s = 5.0;
  return c;
}

std::filesystem::path OutDir(const std::string& name) {
  const auto dir = std::filesystem::path(DRUMLAB_BINARY_DIR) / "tests" / ("thermal_run_" + name);
  std::filesystem::remove_all(dir);
  return dir;
}

nlohmann::json ReadJson(const std::filesystem::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

TEST(ThermalRun, ReplayWritesEverythingAndHeatIsLambdaTimesDissipation) {
  Progress::SetQuiet(true);
  RunOptions o;
  o.config = Tiny("replay");
  o.out_dir = OutDir("replay");
  RunSummary s;
  solver::Run(o, &s);
  EXPECT_TRUE(s.ran_mechanics);
  EXPECT_EQ(s.thermal_mode, "replay");
  for (const char* f : {"summary.json", "results.h5", "curve.csv", "config.toml"}) {
    EXPECT_TRUE(std::filesystem::exists(o.out_dir / f)) << f;
  }
  const nlohmann::json j = ReadJson(o.out_dir / "summary.json");
  EXPECT_EQ(j["thermal_mode"], "replay");
  ASSERT_TRUE(j.contains("dissipated_J"));
  ASSERT_TRUE(j.contains("heat_generated_J"));
  double total = 0.0;
  for (const char* m : kMechanismNames) {
    for (const char* p : kPartnerNames) {
      const double d = j["dissipated_J"][m][p];
      const double h = j["heat_generated_J"][m][p];
      EXPECT_NEAR(h, 0.19 * d, 1e-6 * std::abs(d) + 1e-15) << m << " " << p;
      total += d;
    }
  }
  ASSERT_GT(total, 0.0);
  EXPECT_GT(j["mean_temperature_rise_K"].get<double>(), 0.0);
  EXPECT_NEAR(j["thermal"]["duration_s"].get<double>(), 30.0, 1e-6);
  EXPECT_NEAR(j["thermal"]["heat_balance_J"]["residual_J"].get<double>(), 0.0, 1e-9);
  EXPECT_TRUE(j.contains("version"));
  const auto curves = ReadCurvesCsv(o.out_dir / "curve.csv");
  ASSERT_EQ(curves.size(), 1u);
  EXPECT_EQ(curves[0].condition, "rpm55_n24");
  EXPECT_NEAR(curves[0].temperature_rise_K.back(), s.mean_temperature_rise_K, 1e-8);
  EXPECT_NEAR(curves[0].time_s.back(), 30.0, 1e-6);

  // The stored window reproduces the replay without mechanics, and serves lumped mode.
  RunOptions again;
  again.config = Tiny("replay");
  again.window_from = o.out_dir / "results.h5";
  again.out_dir = OutDir("replay_again");
  RunSummary s2;
  solver::Run(again, &s2);
  EXPECT_FALSE(s2.ran_mechanics);
  EXPECT_NEAR(s2.mean_temperature_rise_K, s.mean_temperature_rise_K, 1e-12 + 1e-9 * s.mean_temperature_rise_K);
  again.config.thermal.mode = "lumped";
  again.out_dir = OutDir("lumped_again");
  RunSummary s3;
  solver::Run(again, &s3);
  EXPECT_EQ(s3.thermal_mode, "lumped");
  EXPECT_NEAR(s3.mean_temperature_rise_K / s.mean_temperature_rise_K, 1.0, 0.1);
  // lambda from the stored parts: the lambda = 1 part scales.
  EXPECT_NEAR(s.curve.MeanRise(s.curve.time_s.size() - 1, 1.0) * 0.19, s.mean_temperature_rise_K, 1e-12);
}

// The stored window keeps the bed as the DEM placed it: its bed frames are the particles'
// positions at the samples nearest the camera's times, in the drum's cross-section.
TEST(ThermalRun, TheWindowKeepsTheDemsParticlePositionsAtTheCameraRate) {
  Progress::SetQuiet(true);
  RunOptions o;
  o.config = Tiny("replay");
  o.out_dir = OutDir("bed_frames");
  RunSummary s;
  solver::Run(o, &s);
  const ThermalWindow w = ReadThermalWindow(o.out_dir / "results.h5");
  const ThermalConfig& th = o.config.thermal;
  ASSERT_EQ(w.bed.frame_rate_hz, 30.0);
  ASSERT_EQ(w.bed.frames(), 3u);  // 0.1 s of window at 30 Hz
  // The same DEM again, every particle's position kept at every sample.
  DemSimulation sim(o.config);
  sim.FillAndSettle();
  std::map<long long, std::vector<Vec3>> at_sample;
  sim.SetFrameSink(
      [&](const ContactFrame& f) {
        const ParticleView p = sim.particles();
        at_sample[std::llround(f.time_s / th.sample_interval_s)].assign(p.position_m.begin(), p.position_m.end());
      },
      th.sample_interval_s);
  sim.Advance(th.window_start_s + th.window_length_s);
  for (std::size_t k = 0; k < w.bed.frames(); ++k) {
    EXPECT_NEAR(w.bed.time_s[k], th.window_start_s + (k + 1) / 30.0, 0.5 * th.sample_interval_s + 1e-12) << k;
    const auto it = at_sample.find(std::llround(w.bed.time_s[k] / th.sample_interval_s));
    ASSERT_NE(it, at_sample.end()) << k;
    const std::span<const float> xy = w.bed.Positions(k), z = w.bed.Axial(k);
    ASSERT_EQ(it->second.size(), w.particles());
    for (std::size_t i = 0; i < w.particles(); ++i) {
      EXPECT_EQ(xy[2 * i], static_cast<float>(it->second[i].x)) << k << " " << i;
      EXPECT_EQ(xy[2 * i + 1], static_cast<float>(it->second[i].y)) << k << " " << i;
      EXPECT_EQ(z[i], static_cast<float>(it->second[i].z)) << k << " " << i;
    }
  }
  // The bed moves between camera frames.
  EXPECT_NE(std::vector<float>(w.bed.Positions(0).begin(), w.bed.Positions(0).end()),
            std::vector<float>(w.bed.Positions(2).begin(), w.bed.Positions(2).end()));
}

TEST(ThermalRun, DirectModeAndMechanicsOnly) {
  Progress::SetQuiet(true);
  RunOptions o;
  o.config = Tiny("direct");
  o.config.run.duration_s = 0.1;
  o.config.thermal.output_interval_s = 0.05;
  RunSummary s;
  solver::Run(o, &s);
  EXPECT_EQ(s.thermal_mode, "direct");
  EXPECT_NEAR(s.curve.time_s.back(), 0.1, 1e-9);
  EXPECT_NEAR(s.curve.Balance(1.0).generated_absorbed_J, [&] {
    double a = 0.0;
    for (double x : s.heat.absorbed_J) a += x;
    return a;
  }(), 1e-9);
  RunOptions m = o;
  m.config.thermal.enabled = false;
  RunSummary sm;
  solver::Run(m, &sm);
  EXPECT_EQ(sm.thermal_mode, "off");
  EXPECT_TRUE(sm.curve.time_s.empty());
}

TEST(ThermalRun, InvalidOptionsAreRefusedWithAReason) {
  RunOptions o;
  o.config = Tiny("replay");
  o.config.thermal.replay_step_s = 0.003;  // not a multiple of 0.002
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("replay_step_s"), std::string::npos) << why;
  o.config = Tiny("direct");
  o.window_from = "some.h5";
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("direct"), std::string::npos) << why;
  RunSummary s;
  EXPECT_THROW(solver::Run(o, &s), UsageError);
}

// particles.packings = K: K runs with seeds seed..seed+K-1, each a complete run in packing_<k>;
// the top level is their mean, with the spread over packings in curve.csv, and packing k is the
// single run of seed + k, bit for bit.
TEST(ThermalRun, PackingEnsembleIsTheMeanOfItsSingleRuns) {
  Progress::SetQuiet(true);
  RunOptions o;
  o.config = Tiny("replay");
  o.config.particles.packings = 3;
  o.out_dir = OutDir("ensemble");
  RunSummary s;
  solver::Run(o, &s);
  ASSERT_EQ(s.packings.size(), 3u);
  double mean = 0.0;
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(std::filesystem::exists(o.out_dir / ("packing_" + std::to_string(k)) / "summary.json"));
    EXPECT_EQ(s.packings[k].seed, o.config.particles.seed + k);
    mean += s.packings[k].mean_temperature_rise_K / 3.0;
  }
  EXPECT_NEAR(s.mean_temperature_rise_K, mean, 1e-12 * mean);
  EXPECT_NE(s.packings[0].mean_temperature_rise_K, s.packings[1].mean_temperature_rise_K);

  RunOptions single;
  single.config = Tiny("replay");
  single.config.particles.seed += 1;
  RunSummary one;
  solver::Run(single, &one);
  EXPECT_EQ(one.mean_temperature_rise_K, s.packings[1].mean_temperature_rise_K);

  const auto curves = ReadCurvesCsv(o.out_dir / "curve.csv");
  ASSERT_EQ(curves.size(), 1u);
  EXPECT_EQ(curves[0].repeats, 3);
  const std::size_t last = curves[0].time_s.size() - 1;
  double ss = 0.0;
  for (const PackingResult& p : s.packings) {
    const double d = p.measured_rise_K.back() - curves[0].temperature_rise_K[last];
    ss += d * d;
  }
  EXPECT_NEAR(curves[0].std_K[last], std::sqrt(ss / 2.0), 1e-6 * curves[0].std_K[last] + 1e-9);
  const nlohmann::json j = ReadJson(o.out_dir / "summary.json");
  EXPECT_EQ(j["ensemble"]["packings"], 3);
  EXPECT_EQ(j["ensemble"]["mean_temperature_rise_K"]["values"].size(), 3u);
  // No loss at all bounds the rise from above.
  const double bound = j["thermal"]["energy_bound_K"]["at_lambda"].get<double>();
  EXPECT_GT(bound, s.mean_temperature_rise_K);
  EXPECT_LT(bound, 1.5 * s.mean_temperature_rise_K);  // the walls keep their share of the heat

  o.config.run.restart_from = "settled.h5";
  EXPECT_THROW(solver::Run(o, &s), UsageError);
}

}  // namespace
}  // namespace drumlab::solver
