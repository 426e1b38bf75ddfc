#include <algorithm>
#include <cmath>
#include <mutex>
#include <random>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/solver_model.h"
#include "standin.h"
#include "internal.h"  // HaltonDesign, ProfileFromEvaluations (calibration/src)

namespace drumlab::calibration {
namespace {

struct Case {
  std::vector<ConditionData> data;
  std::vector<ConditionResponse> responses;
};

Case MakeCase(double lambda_15, double lambda_55, std::uint64_t seed) {
  Case out;
  std::mt19937_64 rng(seed);
  testing::StandInModel model;
  solver::EffectsConfig fx;
  fx.ambient_drift.enabled = true;  // a non-zero offset part
  fx.ambient_drift.K_per_h = 0.4;
  for (auto [rpm, lambda] : {std::pair{15.0, lambda_15}, std::pair{55.0, lambda_55}}) {
    Condition c{ConditionName(rpm, 600), rpm, 600, testing::PaperTimes()};
    ExperimentCurve curve = testing::SynthCurve(testing::Mechanics({}, c), fx, lambda, c, rng);
    ConditionData d;
    d.condition = c;
    d.rise_K = curve.temperature_rise_K;
    for (double s : curve.std_K) d.sigma_K.push_back(std::hypot(s / std::sqrt(5.0), 0.02));
    out.data.push_back(d);
    out.responses.push_back(model.Evaluate({}, c, fx));
  }
  return out;
}

double Chi2(const Case& k, const std::vector<double>& lambda) {
  double chi2 = 0.0;
  for (std::size_t c = 0; c < k.data.size(); ++c) {
    for (std::size_t i = 0; i < k.data[c].rise_K.size(); ++i) {
      const double r = k.data[c].rise_K[i] - k.responses[c].offset_K[i] - lambda[c] * k.responses[c].unit_K[i];
      chi2 += r * r / (k.data[c].sigma_K[i] * k.data[c].sigma_K[i]);
    }
  }
  return chi2;
}

// The fit reports every flow observable it weighed (measured, model, both errors, z), and with
// `curves_inform_mechanics` off its objective is the observables' alone: the curves then give λ
// at each θ and nothing else (TargetsSpec).
TEST(CalibrationLambda, TheFitListsItsObservablesAndTheCutLeavesTheCurvesOutOfTheObjective) {
  Case k = MakeCase(0.30, 0.19, 11);
  k.data[0].observables = {{"dynamic_angle_deg", 41.0, 0.6}, {"centre_of_mass_angle_deg", 45.0, 0.8}};
  k.data[1].observables = {{"dynamic_angle_deg", 52.0, 1.0}};
  k.responses[0].observables = {{"dynamic_angle_deg", 40.0}, {"centre_of_mass_angle_deg", 45.4}};
  k.responses[0].observable_std = {{"dynamic_angle_deg", 0.8}};
  k.responses[1].observables = {{"dynamic_angle_deg", 54.0}};
  const LambdaOptions lambda{LambdaMode::kPerCondition};
  const ProjectedFit fit = ProjectLambda(k.data, k.responses, lambda, 2.0);
  ASSERT_EQ(fit.observables.size(), 3u);
  const ObservableFit& a = fit.observables[0];
  EXPECT_EQ(a.condition, k.data[0].condition.name);
  EXPECT_EQ(a.name, "dynamic_angle_deg");
  EXPECT_EQ(a.measured, 41.0);
  EXPECT_EQ(a.measured_std, 0.6);
  EXPECT_EQ(a.model, 40.0);
  EXPECT_EQ(a.model_std, 0.8);
  EXPECT_DOUBLE_EQ(a.z, 1.0);  // 1 / hypot(0.6, 0.8)
  EXPECT_NEAR(fit.observables[1].z, -0.5, 1e-12);
  EXPECT_EQ(fit.observables[2].condition, k.data[1].condition.name);
  EXPECT_DOUBLE_EQ(fit.observables[2].z, -2.0);
  EXPECT_NEAR(fit.chi2_observables, 1.0 + 0.25 + 4.0, 1e-12);
  EXPECT_NEAR(fit.objective, fit.chi2_temperature + 2.0 * 5.25, 1e-9);
  const ProjectedFit cut = ProjectLambda(k.data, k.responses, lambda, 2.0, /*curves_inform_mechanics=*/false);
  EXPECT_GT(cut.chi2_temperature, 0.0);
  EXPECT_EQ(cut.chi2_temperature, fit.chi2_temperature);
  EXPECT_EQ(cut.lambda, fit.lambda) << "the cut still fits λ to the curves";
  EXPECT_NEAR(cut.objective, 2.0 * 5.25, 1e-11);
}

TEST(CalibrationLambda, SharedClosedFormEqualsBruteForceScan) {
  const Case k = MakeCase(0.30, 0.19, 11);
  const ProjectedFit fit = ProjectLambda(k.data, k.responses, LambdaOptions{LambdaMode::kShared});
  double best = 0.0, best_chi2 = 1e300;
  for (int i = 0; i <= 100000; ++i) {
    const double l = i * 1e-5;
    const double chi2 = Chi2(k, {l, l});
    if (chi2 < best_chi2) best_chi2 = chi2, best = l;
  }
  EXPECT_NEAR(fit.lambda[0], best, 1e-5);
  EXPECT_DOUBLE_EQ(fit.lambda[0], fit.lambda[1]);
  EXPECT_NEAR(fit.chi2_temperature, best_chi2, 1e-6 * best_chi2 + 1e-9);
  EXPECT_LE(fit.chi2_temperature, best_chi2 + 1e-9);
  // Between the two conditions' own values.
  EXPECT_GT(fit.lambda[0], 0.19);
  EXPECT_LT(fit.lambda[0], 0.30);
}

TEST(CalibrationLambda, PerConditionClosedFormEqualsScanAndRecoversTruth) {
  const Case k = MakeCase(0.30, 0.19, 12);
  const ProjectedFit fit = ProjectLambda(k.data, k.responses, LambdaOptions{LambdaMode::kPerCondition});
  for (std::size_t c = 0; c < 2; ++c) {
    double best = 0.0, best_chi2 = 1e300;
    for (int i = 0; i <= 100000; ++i) {
      std::vector<double> l = fit.lambda;
      l[c] = i * 1e-5;
      const double chi2 = Chi2(k, l);
      if (chi2 < best_chi2) best_chi2 = chi2, best = l[c];
    }
    EXPECT_NEAR(fit.lambda[c], best, 1e-5) << c;
  }
  EXPECT_NEAR(fit.lambda[0], 0.30, 0.02);
  EXPECT_NEAR(fit.lambda[1], 0.19, 0.02);
  // Per-condition λ is never worse than shared.
  EXPECT_LE(fit.chi2_temperature,
            ProjectLambda(k.data, k.responses, LambdaOptions{LambdaMode::kShared}).chi2_temperature);
}

TEST(CalibrationLambda, ClampedToTheBoundsLikeTheConstrainedScan) {
  const Case k = MakeCase(1.4, 1.3, 13);  // data need λ > 1
  const ProjectedFit fit = ProjectLambda(k.data, k.responses, LambdaOptions{LambdaMode::kShared, 0.0, 0.0, 1.0});
  EXPECT_DOUBLE_EQ(fit.lambda[0], 1.0);
  const ProjectedFit low = ProjectLambda(k.data, k.responses, LambdaOptions{LambdaMode::kShared, 0.0, 0.0, 0.5});
  EXPECT_DOUBLE_EQ(low.lambda[0], 0.5);
  EXPECT_LT(fit.chi2_temperature, low.chi2_temperature);
  const ProjectedFit fixed = ProjectLambda(k.data, k.responses, LambdaOptions{LambdaMode::kFixed, 0.42});
  EXPECT_DOUBLE_EQ(fixed.lambda[1], 0.42);
  EXPECT_NEAR(fixed.chi2_temperature, Chi2(k, {0.42, 0.42}), 1e-9);
}

TEST(CalibrationLambda, HaltonDesignIsSeededAndSpaceFilling) {
  const auto a = HaltonDesign(64, 3, 1), b = HaltonDesign(64, 3, 1), c = HaltonDesign(64, 3, 2);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  for (int d = 0; d < 3; ++d) {
    int low = 0;
    for (const auto& p : a) {
      ASSERT_GE(p[d], 0.0);
      ASSERT_LT(p[d], 1.0);
      low += p[d] < 0.5;
    }
    EXPECT_NEAR(low, 32, 2) << "dimension " << d;  // a low-discrepancy design halves evenly
  }
}

// The whitening's χ² equals rᵀ Σ⁻¹ r with Σ built densely from its three parts.
TEST(CalibrationWhiten, EqualsTheDenseInverseOfTheCovariance) {
  ConditionData d;
  d.condition.time_s = {0, 60, 300, 600, 900, 1200, 1500, 1800};
  d.rise_K = {0.0, 0.1, 0.4, 0.7, 0.9, 1.1, 1.2, 1.3};
  d.white_sigma_K = {0.02, 0.03, 0.025, 0.03, 0.035, 0.03, 0.04, 0.03};
  d.sigma_K = d.white_sigma_K;
  const std::vector<double> r = {0.0, 0.02, -0.05, 0.03, 0.01, -0.02, 0.04, -0.01};
  const int n = static_cast<int>(r.size());
  const std::pair<double, double> parts[] = {{4e-4, 0.0}, {0.0, 3e-4}, {4e-4, 3e-4}, {1e-2, 1e-5}};
  for (auto [gain, offset] : parts) {
    d.gain_variance = gain;
    d.offset_variance = offset;
    Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd u(n), y(n), rv(n);
    for (int k = 0; k < n; ++k) {
      cov(k, k) = d.white_sigma_K[k] * d.white_sigma_K[k];
      u(k) = d.condition.time_s[k] > 0.0 ? 1.0 : 0.0;
      y(k) = d.rise_K[k];
      rv(k) = r[k];
    }
    cov += gain * y * y.transpose() + offset * u * u.transpose();
    const double dense = rv.dot(cov.ldlt().solve(rv));
    double chi2 = 0.0;
    for (double z : Whiten(d, r)) chi2 += z * z;
    EXPECT_NEAR(chi2, dense, 1e-9 * dense) << "gain " << gain << " offset " << offset;
  }
}

// The model's packing spread adds to the measured gain term (same shape), structured or not.
TEST(CalibrationWhiten, ModelGainVarianceAddsToTheMeasuredGainTerm) {
  ConditionData d;
  d.condition.time_s = {0, 300, 900, 1800};
  d.rise_K = {0.0, 0.5, 1.1, 1.5};
  d.white_sigma_K = {0.02, 0.03, 0.025, 0.03};
  d.sigma_K = d.white_sigma_K;
  const std::vector<double> r = {0.0, 0.03, -0.04, 0.05};
  d.gain_variance = 4e-4;
  d.model_gain_variance = 6e-4;
  ConditionData same = d;
  same.gain_variance = 1e-3;
  same.model_gain_variance = 0.0;
  EXPECT_EQ(Whiten(d, r), Whiten(same, r));
  d.white_sigma_K.clear();  // no structured split: the model term joins the diagonal
  const std::vector<double> z = Whiten(d, r);
  for (std::size_t k = 0; k < r.size(); ++k) {
    EXPECT_NEAR(z[k], r[k] / std::sqrt(d.sigma_K[k] * d.sigma_K[k] + 1e-3 * d.rise_K[k] * d.rise_K[k]), 1e-15);
  }
}

// particles.packings = K: the solver model averages K packings (seeds seed..seed+K-1, each its
// own stored mechanics) and reports the relative variance of that mean as model_gain_variance.
TEST(CalibrationEnsemble, SolverModelAveragesItsPackingsAndReportsTheirSpread) {
  solver::SimulationConfig base;
  base.particles.packings = 3;
  const std::uint64_t seed0 = base.particles.seed;
  std::vector<std::uint64_t> asked;
  std::mutex m;
  FunctionMechanicsSource source(
      [&](const solver::SimulationConfig& config, const MechanicalParameters&, const Condition&) {
        {
          std::lock_guard<std::mutex> lock(m);
          asked.push_back(config.particles.seed);
        }
        EXPECT_EQ(config.particles.packings, 1);
        StoredMechanics s;
        s.lumped.heat_capacity_J_K = 380.0;
        s.lumped.absorbed_power_W = 2.0 + 0.2 * static_cast<double>(config.particles.seed - seed0);
        s.observables["dynamic_angle_deg"] = 30.0 + static_cast<double>(config.particles.seed - seed0);
        s.observable_std["dynamic_angle_deg"] = 0.1;
        return s;
      },
      "three packings");
  SolverForwardModel model(base, &source, "lumped");
  EXPECT_EQ(model.Packings(), 3);
  const Condition c{"rpm55_n800", 55.0, 800, {0, 600, 1200, 1800}};
  const ConditionResponse r = model.Evaluate({}, c, {});
  ASSERT_EQ(asked.size(), 3u);
  for (std::uint64_t k = 0; k < 3; ++k) EXPECT_NE(std::find(asked.begin(), asked.end(), seed0 + k), asked.end());
  EXPECT_EQ(r.packings, 3);
  EXPECT_NEAR(r.dissipated_power_W, 2.2, 1e-12);
  // Without losses the unit rise is P t / C: relative spread 0.2 / 2.2, variance of the mean / 3.
  const double rel = 0.2 / 2.2;
  EXPECT_NEAR(r.model_gain_variance, rel * rel / 3.0, 1e-6 * rel * rel);
  EXPECT_NEAR(r.observables.at("dynamic_angle_deg"), 31.0, 1e-12);
  EXPECT_NEAR(r.observable_std.at("dynamic_angle_deg"), 1.0 / std::sqrt(3.0), 1e-12);
  model.Evaluate({}, c, {});
  EXPECT_EQ(asked.size(), 3u);  // cached per packing
}

// The model's window cache hands a window only to exactly its inputs: speeds and parameters that
// differ in the seventh significant digit (equal when printed with six) get windows of their own.
TEST(CalibrationSolverModel, WindowsAreReusedOnlyForExactlyTheSameInputs) {
  solver::SimulationConfig base;
  std::vector<std::pair<double, double>> asked;  // (rpm, friction) of each run
  FunctionMechanicsSource source(
      [&](const solver::SimulationConfig& config, const MechanicalParameters&, const Condition&) {
        asked.emplace_back(config.drum.rpm, config.contact.particle_particle.dynamic_friction);
        StoredMechanics s;
        s.lumped.heat_capacity_J_K = 380.0;
        s.lumped.absorbed_power_W = config.drum.rpm / 10.0;
        return s;
      },
      "counted");
  SolverForwardModel model(base, &source, "lumped");
  const Condition slow{"a", 55.0, 800, {0, 600}};
  const Condition fast{"b", 55.000001, 800, {0, 600}};
  MechanicalParameters mu;
  mu.values["contact.particle_particle.dynamic_friction"] = 0.5;
  MechanicalParameters mu_next = mu;
  mu_next.values["contact.particle_particle.dynamic_friction"] = 0.5000001;
  const double slow_power_W = model.Evaluate(mu, slow, {}).dissipated_power_W;
  EXPECT_NE(slow_power_W, model.Evaluate(mu, fast, {}).dissipated_power_W);
  model.Evaluate(mu_next, slow, {});
  ASSERT_EQ(asked.size(), 3u);
  EXPECT_EQ(asked[0], std::make_pair(55.0, 0.5));
  EXPECT_EQ(asked[1], std::make_pair(55.000001, 0.5));
  EXPECT_EQ(asked[2], std::make_pair(55.0, 0.5000001));
  model.Evaluate(mu, fast, {});
  model.Evaluate(mu_next, slow, {});
  EXPECT_EQ(asked.size(), 3u) << "the same inputs ran their window again";
}

// One packing: the model curve's scale is one window's realisation, so the solver model reports
// the window's sampling error of its mean absorbed power as model_gain_variance, by blocking over
// the window's blocks (correlated blocks: the error of 4-block means, not the naive s/√16).
TEST(CalibrationEnsemble, OnePackingCarriesItsWindowsSamplingErrorOfTheHeatSource) {
  // 16 blocks of 0.1 s: 1.8 W for four blocks, 2.2 W for the next four, and again.
  auto window = std::make_shared<solver::ThermalWindow>();
  window->geometry.radius_m = {0.001, 0.001};
  for (int b = 0; b < 16; ++b) {
    solver::ThermalWindow::Block block;
    block.covered_s = 0.1;
    const double power = (b / 4) % 2 == 0 ? 1.8 : 2.2;
    block.absorbed_J[0] = {0.25 * power * 0.1, 0.75 * power * 0.1};  // two particles, one mechanism
    window->blocks.push_back(block);
  }
  // Blocking by hand: levels of 16, 8 and 4 blocks give squared errors 0.04/15, 0.04/7 and 0.04/3
  // (mean 2 W, every block 0.2 W off it); the largest, relative to the 2 W mean.
  const double expected = (0.04 / 3.0) / (2.0 * 2.0);
  FunctionMechanicsSource source(
      [&](const solver::SimulationConfig&, const MechanicalParameters&, const Condition&) {
        StoredMechanics s;
        s.lumped.heat_capacity_J_K = 380.0;
        s.lumped.absorbed_power_W = 2.0;
        s.window = window;
        return s;
      },
      "one noisy window");
  SolverForwardModel model(solver::SimulationConfig{}, &source, "lumped");
  EXPECT_TRUE(model.HasSamplingError());
  const ConditionResponse r = model.Evaluate({}, Condition{"rpm55_n800", 55.0, 800, {0, 600, 1200, 1800}}, {});
  EXPECT_NEAR(r.model_gain_variance, expected, 1e-12 * expected);
}

// A rise is the difference to its repeat's first reading: the constant part of the measured
// variance is split into that reading's noise (common to the whole curve) and each reading's own.
TEST(CalibrationWhiten, ReferencedRiseSplitsTheConstantVarianceIntoOffsetAndWhite) {
  ExperimentCurve c;
  c.condition = "rpm35_n600";
  c.repeats = 5;
  c.time_s = {0, 300, 600, 900};
  c.temperature_rise_K = {0.0, 0.3, 0.5, 0.6};
  c.std_K = {0.0, 0.05, 0.05, 0.05};  // no gain part: the variance is constant
  TargetsSpec t;
  const ConditionData d = MakeConditionData(c, t);
  EXPECT_NEAR(d.gain_variance, 0.0, 1e-12);
  EXPECT_NEAR(d.offset_variance, 0.5 * 0.05 * 0.05 / 5.0, 1e-9);
  EXPECT_NEAR(d.white_sigma_K[1], std::sqrt(0.5 * 0.05 * 0.05 / 5.0 + t.std_floor_K * t.std_floor_K), 1e-9);
  // A reference known exactly (averaged over many frames, say) leaves only white noise.
  TargetsSpec exact = t;
  exact.reference_noise_share = 0.0;
  EXPECT_EQ(MakeConditionData(c, exact).offset_variance, 0.0);
  const double all_white = std::sqrt(0.05 * 0.05 / 5.0 + t.std_floor_K * t.std_floor_K);
  EXPECT_NEAR(MakeConditionData(c, exact).white_sigma_K[1], all_white, 1e-9);
  // A curve without its reference reading has no known common offset.
  ExperimentCurve late = c;
  late.time_s = {300, 600, 900};
  late.temperature_rise_K = {0.3, 0.5, 0.6};
  late.std_K = {0.05, 0.05, 0.05};
  EXPECT_EQ(MakeConditionData(late, t).offset_variance, 0.0);
}

}  // namespace
}  // namespace drumlab::calibration
