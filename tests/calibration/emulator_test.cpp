// The numerical core of the emulator-based calibration: Sobol' designs, Gaussian-process
// emulators (fit, prediction, leave-one-out, JSON) and the ensemble MCMC sampler.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "drumlab/calibration/design.h"
#include "drumlab/calibration/emulator.h"
#include "drumlab/calibration/ensemble_sampler.h"
#include "drumlab/core/errors.h"

namespace drumlab::calibration {
namespace {

ParameterBox UnitBox(int d) {
  ParameterBox box;
  for (int k = 0; k < d; ++k) {
    box.names.push_back(std::string(1, 'p').append(std::to_string(k)));  // not "p" + …: GCC 12's -Wrestrict misfires
    box.lower.push_back(0.0);
    box.upper.push_back(1.0);
  }
  return box;
}

template <class F>
std::string MessageOf(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

// ---- Sobol' designs -------------------------------------------------------------------------

TEST(SobolDesign, UnshiftedPointsAreTheSobolSequenceFromTheOrigin) {
  const Design design = SobolDesign(UnitBox(2), 6, std::nullopt);
  const std::vector<std::vector<double>> expected = {{0.0, 0.0},   {0.5, 0.5},     {0.75, 0.25},
                                                     {0.25, 0.75}, {0.375, 0.375}, {0.875, 0.875}};
  EXPECT_EQ(design.points, expected);
  const Design one = SobolDesign(UnitBox(1), 4, std::nullopt);
  EXPECT_EQ(one.points, (std::vector<std::vector<double>>{{0.0}, {0.5}, {0.75}, {0.25}}));
}

// One point in every elementary interval [i/2^a, (i+1)/2^a) × [j/2^b, (j+1)/2^b), a + b = k.
bool IsNet2D(const std::vector<std::vector<double>>& points, int k) {
  for (int a = 0; a <= k; ++a) {
    const int b = k - a;
    std::vector<int> count(std::size_t{1} << k, 0);
    for (const auto& p : points) {
      const int i = static_cast<int>(std::floor(p[0] * (1 << a))), j = static_cast<int>(std::floor(p[1] * (1 << b)));
      ++count[(static_cast<std::size_t>(i) << b) + j];
    }
    if (std::any_of(count.begin(), count.end(), [](int c) { return c != 1; })) return false;
  }
  return true;
}

TEST(SobolDesign, DigitalShiftKeepsTheNetProperty) {
  for (const std::uint64_t seed : {1u, 2u, 99u}) {
    const Design design = SobolDesign(UnitBox(2), 64, seed);
    EXPECT_TRUE(IsNet2D(design.points, 6)) << "seed " << seed;
    EXPECT_NE(design.points[0], (std::vector<double>{0.0, 0.0}));  // the origin moved off the corner
  }
  // Every coordinate of a 40-dimensional design is stratified: one point in each of 128 intervals.
  const Design wide = SobolDesign(UnitBox(40), 128, 5);
  for (int k = 0; k < 40; ++k) {
    std::vector<int> count(128, 0);
    for (const auto& p : wide.points) ++count[static_cast<int>(std::floor(p[k] * 128))];
    EXPECT_TRUE(std::all_of(count.begin(), count.end(), [](int c) { return c == 1; })) << "dimension " << k;
  }
  // Without the origin (GSL's own start) the first 2^k points are no net.
  std::vector<std::vector<double>> from_one = SobolDesign(UnitBox(2), 65, std::nullopt).points;
  from_one.erase(from_one.begin());
  EXPECT_FALSE(IsNet2D(from_one, 6));
}

TEST(SobolDesign, SeedsGiveDifferentDesignsAndExtensionContinuesTheSequence) {
  ParameterBox box{{"friction", "rolling"}, {-1.0, 10.0}, {2.0, 20.0}};
  EXPECT_NE(SobolDesign(box, 8, 1).points, SobolDesign(box, 8, 2).points);
  EXPECT_EQ(SobolDesign(box, 8, 1).points, SobolDesign(box, 8, 1).points);
  const Design longer = SobolDesign(box, 17, 3);
  const Design extension = ExtendDesign(SobolDesign(box, 10, 3), 7);
  EXPECT_EQ(extension.first_index, 10);
  EXPECT_EQ(extension.points, std::vector<std::vector<double>>(longer.points.begin() + 10, longer.points.end()));
  for (const auto& p : longer.points) {
    EXPECT_TRUE(p[0] >= -1.0 && p[0] < 2.0 && p[1] >= 10.0 && p[1] < 20.0);
  }
}

TEST(SobolDesign, RefinementFillsASubBoxThatStaysInside) {
  const ParameterBox box{{"a", "b"}, {0.0, 0.0}, {10.0, 1.0}};
  const std::vector<double> centre = {5.0, 0.95};  // near b's upper edge: the sub-box moves inward
  const Design refined = RefinementDesign(box, centre, 0.2, 16, 11);
  EXPECT_DOUBLE_EQ(refined.box.lower[0], 4.0);
  EXPECT_DOUBLE_EQ(refined.box.upper[0], 6.0);
  EXPECT_DOUBLE_EQ(refined.box.lower[1], 0.8);
  EXPECT_DOUBLE_EQ(refined.box.upper[1], 1.0);
  for (const auto& p : refined.points) {
    EXPECT_TRUE(p[0] >= 4.0 && p[0] < 6.0 && p[1] >= 0.8 && p[1] < 1.0);
  }
  EXPECT_NE(MessageOf([&] { RefinementDesign(box, std::vector<double>{5.0, 1.5}, 0.2, 4, 1); }).find("centre[1] (b)"),
            std::string::npos);
}

TEST(SobolDesign, BadRequestsNameTheField) {
  ParameterBox box{{"a", "b"}, {0.0, 0.5}, {1.0, 0.2}};
  EXPECT_NE(MessageOf([&] { SobolDesign(box, 4, 1); }).find("upper[1] (b)"), std::string::npos);
  box.upper[1] = 1.0;
  box.lower[0] = std::nan("");
  EXPECT_NE(MessageOf([&] { SobolDesign(box, 4, 1); }).find("lower[0] (a)"), std::string::npos);
  EXPECT_NE(MessageOf([&] { SobolDesign(UnitBox(41), 4, 1); }).find("names: 41 parameters"), std::string::npos);
  EXPECT_NE(MessageOf([&] { SobolDesign(UnitBox(2), 0, 1); }).find("n = 0"), std::string::npos);
  EXPECT_THROW(SobolDesign(UnitBox(2), kMaxDesignPoints + 1, 1), UsageError);
  EXPECT_THROW(ExtendDesign(SobolDesign(UnitBox(2), kMaxDesignPoints, 1), 1), UsageError);
}

// ---- Gaussian-process emulator ----------------------------------------------------------------

double Smooth3(const std::vector<double>& x) { return std::sin(2.0 * x[0]) + 0.5 * x[1] * x[1] + 0.3 * x[0] * x[2]; }
double Smooth2(const std::vector<double>& x) { return std::sin(3.0 * x[0]) * std::cos(2.0 * x[1]) + x[1]; }

TrainingData Sample(const ParameterBox& box, int n, std::uint64_t seed, double (*f)(const std::vector<double>&),
                    double noise_std_lo, double noise_std_hi, std::uint64_t noise_seed) {
  TrainingData data{box, SobolDesign(box, n, seed).points, {}, {}};
  std::mt19937_64 rng(noise_seed);
  std::normal_distribution<double> normal;
  for (int i = 0; i < n; ++i) {
    const double s = noise_std_lo + (noise_std_hi - noise_std_lo) * (i % 5) / 4.0;
    data.outputs.push_back(f(data.inputs[i]) + s * normal(rng));
    data.noise_variance.push_back(s * s);
  }
  return data;
}

TEST(GaussianProcess, InterpolatesASmoothFunctionFromThirtyPoints) {
  const ParameterBox box{{"a", "b", "c"}, {0.0, -1.0, 0.0}, {2.0, 1.0, 1.0}};
  const GaussianProcess gp = GaussianProcess::Fit(Sample(box, 30, 1, Smooth3, 0.0, 0.0, 0));
  const Design held_out = SobolDesign(box, 200, 77);
  double sum_sq = 0.0, sum_f = 0.0, sum_f2 = 0.0;
  for (const auto& x : held_out.points) {
    const double e = gp.Predict(x).mean - Smooth3(x);
    sum_sq += e * e;
    sum_f += Smooth3(x);
    sum_f2 += Smooth3(x) * Smooth3(x);
  }
  const double rmse = std::sqrt(sum_sq / 200), spread = std::sqrt(sum_f2 / 200 - (sum_f / 200) * (sum_f / 200));
  EXPECT_LT(rmse, 0.03 * spread) << "rmse " << rmse << " spread " << spread;
  // Noise-free data: the emulator goes through its points.
  EXPECT_NEAR(gp.Predict(gp.data().inputs[7]).mean, gp.data().outputs[7], 1e-4 * spread);
}

TEST(GaussianProcess, TwoSigmaBandCoversTheTruthWithKnownNoise) {
  const ParameterBox box{{"a", "b"}, {0.0, 0.0}, {1.0, 1.0}};
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    const GaussianProcess gp = GaussianProcess::Fit(Sample(box, 40, seed, Smooth2, 0.02, 0.1, 100 + seed));
    const Design held_out = SobolDesign(box, 200, 1000 + seed);
    int covered = 0;
    for (const auto& x : held_out.points) {
      const Prediction p = gp.Predict(x);
      covered += std::abs(p.mean - Smooth2(x)) <= 2.0 * std::sqrt(p.variance);
    }
    // 95 % expected; GP errors are correlated in space, so the count scatters: 180–200 over 30 seeds.
    EXPECT_GE(covered, 170) << "seed " << seed;
    // The known noise (mean variance 4.4e-3) explains the scatter: the fitted nugget stays well below it.
    EXPECT_LT(gp.hyperparameters().nugget_variance, 1e-3) << "seed " << seed;
  }
}

TEST(GaussianProcess, ClosedFormLeaveOneOutEqualsRefittingFreeBruteForce) {
  const ParameterBox box{{"a", "b"}, {0.0, 0.0}, {1.0, 1.0}};
  for (const MeanFunction mean : {MeanFunction::kLinear, MeanFunction::kConstant}) {
    GaussianProcessOptions options;
    options.mean = mean;
    const GaussianProcess gp = GaussianProcess::Fit(Sample(box, 25, 4, Smooth2, 0.01, 0.05, 9), options);
    const LeaveOneOut loo = gp.LeaveOneOutPredictions();
    const TrainingData& all = gp.data();
    double sum_sq = 0.0;
    for (std::size_t i = 0; i < all.outputs.size(); ++i) {
      TrainingData rest = all;
      rest.inputs.erase(rest.inputs.begin() + i);
      rest.outputs.erase(rest.outputs.begin() + i);
      rest.noise_variance.erase(rest.noise_variance.begin() + i);
      const Prediction p = GaussianProcess::WithHyperparameters(rest, mean, gp.hyperparameters()).Predict(all.inputs[i]);
      EXPECT_NEAR(loo.mean[i], p.mean, 1e-8) << i;
      EXPECT_NEAR(loo.variance[i], p.variance, 1e-8 * (1.0 + p.variance)) << i;
      const double noise = all.noise_variance[i] + gp.hyperparameters().nugget_variance;
      EXPECT_NEAR(loo.standardised[i], (all.outputs[i] - p.mean) / std::sqrt(p.variance + noise), 1e-6) << i;
      sum_sq += (all.outputs[i] - p.mean) * (all.outputs[i] - p.mean);
    }
    EXPECT_NEAR(loo.rmse, std::sqrt(sum_sq / all.outputs.size()), 1e-9);
    EXPECT_GT(loo.rms_standardised, 0.5);
    EXPECT_LT(loo.rms_standardised, 2.0);
    EXPECT_GT(loo.mean_noise_std, 0.01);
    EXPECT_LT(loo.mean_noise_std, 0.05);
  }
}

TEST(GaussianProcess, AnalyticGradientsMatchFiniteDifferences) {
  const ParameterBox box{{"a", "b"}, {0.0, -2.0}, {1.0, 3.0}};
  const TrainingData data = Sample(box, 20, 5, Smooth2, 0.01, 0.05, 3);
  const Hyperparameters h{{0.4, 0.7}, 0.8, 1e-3};
  std::vector<double> gradient;
  GaussianProcess::LogMarginalLikelihood(data, MeanFunction::kLinear, h, &gradient);
  const double step = 1e-5;
  for (int j = 0; j < 4; ++j) {
    Hyperparameters up = h, down = h;
    const auto scale = [&](Hyperparameters& g, double f) {
      if (j < 2) g.length_scales[j] *= f;
      else if (j == 2) g.signal_variance *= f;
      else g.nugget_variance *= f;
    };
    scale(up, std::exp(step));
    scale(down, std::exp(-step));
    const double fd = (GaussianProcess::LogMarginalLikelihood(data, MeanFunction::kLinear, up) -
                       GaussianProcess::LogMarginalLikelihood(data, MeanFunction::kLinear, down)) / (2 * step);
    EXPECT_NEAR(gradient[j], fd, 1e-5 * (1.0 + std::abs(fd))) << "θ_" << j;
  }
  const GaussianProcess gp = GaussianProcess::WithHyperparameters(data, MeanFunction::kLinear, h);
  const std::vector<double> x = {0.3, 2.5};
  const std::vector<double> g = gp.MeanGradient(x);
  for (int k = 0; k < 2; ++k) {
    std::vector<double> up = x, down = x;
    up[k] += 1e-6;
    down[k] -= 1e-6;
    EXPECT_NEAR(g[k], (gp.Predict(up).mean - gp.Predict(down).mean) / 2e-6, 1e-5 * (1.0 + std::abs(g[k]))) << k;
  }
}

TEST(GaussianProcess, SingularCovarianceGetsAReportedJitter) {
  TrainingData data{UnitBox(1), {}, {}, {}};
  for (int i = 0; i < 8; ++i) {
    data.inputs.push_back({i < 6 ? 0.5 : 0.1 * i});  // six copies of one point, no noise, no nugget
    data.outputs.push_back(std::sin(data.inputs.back()[0]));
    data.noise_variance.push_back(0.0);
  }
  const GaussianProcess gp = GaussianProcess::WithHyperparameters(data, MeanFunction::kLinear, {{2.0}, 1.0, 0.0});
  EXPECT_GT(gp.report().jitter_variance, 0.0);
  ASSERT_FALSE(gp.report().warnings.empty());
  EXPECT_NE(gp.report().warnings[0].find("jitter"), std::string::npos);
  EXPECT_TRUE(std::isfinite(gp.Predict(std::vector<double>{0.3}).mean));
}

TEST(GaussianProcess, JsonRoundTripPredictsBitForBit) {
  const ParameterBox box{{"a", "b"}, {0.0, 0.0}, {1.0, 1.0}};
  const GaussianProcess gp = GaussianProcess::Fit(Sample(box, 20, 6, Smooth2, 0.01, 0.05, 1));
  const GaussianProcess back = GaussianProcess::FromJson(nlohmann::json::parse(gp.ToJson().dump()), "gp.json");
  for (const auto& x : SobolDesign(box, 20, 8).points) {
    const Prediction p = gp.Predict(x), q = back.Predict(x);
    EXPECT_EQ(p.mean, q.mean);
    EXPECT_EQ(p.variance, q.variance);
    EXPECT_EQ(gp.MeanGradient(x), back.MeanGradient(x));
  }
  EXPECT_EQ(gp.LeaveOneOutPredictions().mean, back.LeaveOneOutPredictions().mean);
  EXPECT_EQ(gp.report().evaluations, back.report().evaluations);
  EXPECT_EQ(gp.ToJson(), back.ToJson());
}

TEST(GaussianProcess, MalformedJsonIsRefusedNamingThePath) {
  const ParameterBox box{{"a", "b"}, {0.0, 0.0}, {1.0, 1.0}};
  const nlohmann::json good = GaussianProcess::Fit(Sample(box, 12, 6, Smooth2, 0.01, 0.05, 1)).ToJson();
  const auto refused = [&](const std::function<void(nlohmann::json&)>& spoil) {
    nlohmann::json j = good;
    spoil(j);
    try {
      GaussianProcess::FromJson(j, "gp.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(refused([](auto& j) { j["inputs"][3] = {0.5}; }).find("gp.json: inputs[3]: 1 values for 2"), std::string::npos);
  EXPECT_NE(refused([](auto& j) { j["length_scales"] = "long"; }).find("gp.json: length_scales: expected a list"),
            std::string::npos);
  EXPECT_NE(refused([](auto& j) { j.erase("signal_variance"); }).find("signal_variance"), std::string::npos);
  EXPECT_NE(refused([](auto& j) { j["nugget_variance"] = -1.0; }).find("nugget_variance = -1"), std::string::npos);
  EXPECT_NE(refused([](auto& j) { j["outputs"][2] = nullptr; }).find("outputs[2] is not a finite number"),
            std::string::npos);
  EXPECT_NE(refused([](auto& j) { j["mean_function"] = "cubic"; }).find("mean_function: expected one of"),
            std::string::npos);
  EXPECT_NE(refused([](auto& j) { j["format"] = "other"; }).find("format"), std::string::npos);
}

TEST(EmulatorSet, FitsEveryOutputAndRoundTripsThroughAFile) {
  const ParameterBox box{{"a", "b"}, {0.0, 0.0}, {1.0, 1.0}};
  const TrainingData smooth = Sample(box, 20, 2, Smooth2, 0.01, 0.05, 4);
  std::vector<OutputSamples> outputs = {{"dynamic_angle_deg", smooth.outputs, smooth.noise_variance},
                                        {"absorbed_power_W.sliding", {}, {}}};
  for (const auto& x : smooth.inputs) {
    outputs[1].values.push_back(2.0 + x[0] - 0.5 * x[1]);
    outputs[1].noise_variance.push_back(1e-4);
  }
  const EmulatorSet set = EmulatorSet::Fit("15rpm", box, smooth.inputs, outputs, {}, 2);
  const EmulatorSet serial = EmulatorSet::Fit("15rpm", box, smooth.inputs, outputs, {}, 1);
  EXPECT_EQ(set.ToJson(), serial.ToJson());  // independent of the thread count
  EXPECT_EQ(set.output_names(), (std::vector<std::string>{"absorbed_power_W.sliding", "dynamic_angle_deg"}));
  EXPECT_NEAR(set.at("absorbed_power_W.sliding").Predict(std::vector<double>{0.3, 0.6}).mean, 2.0, 0.02);
  EXPECT_THROW(set.at("missing"), UsageError);

  const std::filesystem::path path = std::filesystem::temp_directory_path() / "drumlab_emulator_set_test.json";
  set.Write(path);
  const EmulatorSet back = EmulatorSet::Read(path);
  EXPECT_EQ(back.condition(), "15rpm");
  EXPECT_EQ(back.Predict(std::vector<double>{0.3, 0.6}).at("dynamic_angle_deg").mean,
            set.Predict(std::vector<double>{0.3, 0.6}).at("dynamic_angle_deg").mean);
  std::filesystem::remove(path);

  nlohmann::json spoiled = set.ToJson();
  spoiled["outputs"]["dynamic_angle_deg"]["noise_variance"][2] = -1.0;
  EXPECT_NE(MessageOf([&] { EmulatorSet::FromJson(spoiled, "set.json"); })
                .find("set.json: outputs.dynamic_angle_deg.noise_variance[2]"),
            std::string::npos);
  outputs[1].values.pop_back();
  EXPECT_NE(MessageOf([&] { EmulatorSet::Fit("15rpm", box, smooth.inputs, outputs, {}, 2); })
                .find("absorbed_power_W.sliding"),
            std::string::npos);
}

// ---- Ensemble sampler ------------------------------------------------------------------------

// A Gaussian with σ = (1, 2), ρ = 0.9 and mean (1, −2).
double CorrelatedGaussian(std::span<const double> x) {
  constexpr double rho = 0.9, s0 = 1.0, s1 = 2.0;
  const double a = (x[0] - 1.0) / s0, b = (x[1] + 2.0) / s1;
  return -0.5 * (a * a - 2.0 * rho * a * b + b * b) / (1.0 - rho * rho);
}

EnsembleOptions GaussianOptions() {
  EnsembleOptions o;
  o.walkers = 16;
  o.steps = 4000;
  o.burn_in = 500;
  o.seed = 42;
  o.centre = {0.0, 0.0};
  o.scale = {0.5, 0.5};
  return o;
}

TEST(EnsembleSampler, RecoversACorrelatedGaussian) {
  const EnsembleResult r = SampleEnsemble(CorrelatedGaussian, GaussianOptions());
  ASSERT_EQ(r.samples.size(), std::size_t{3500 * 16});
  const double n = static_cast<double>(r.samples.size());
  const double sigma[2] = {1.0, 2.0}, mu[2] = {1.0, -2.0};
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(std::isfinite(r.autocorrelation_time[i]));
    EXPECT_GT(r.autocorrelation_time[i], 1.0);
    const double ess = n / r.autocorrelation_time[i];
    EXPECT_NEAR(r.mean[i], mu[i], 4.0 * sigma[i] / std::sqrt(ess)) << i;
    EXPECT_NEAR(r.std[i], sigma[i], 4.0 * sigma[i] / std::sqrt(2.0 * ess)) << i;
    EXPECT_NEAR(r.quantiles[i][2], mu[i], 5.0 * sigma[i] / std::sqrt(ess)) << i;
    EXPECT_NEAR(r.quantiles[i][3] - r.quantiles[i][1], 2.0 * sigma[i], 8.0 * sigma[i] / std::sqrt(ess)) << i;
  }
  const double ess = n / std::max(r.autocorrelation_time[0], r.autocorrelation_time[1]);
  const double correlation = r.covariance[0][1] / (r.std[0] * r.std[1]);
  EXPECT_NEAR(correlation, 0.9, 4.0 * (1.0 - 0.81) / std::sqrt(ess));
  EXPECT_GT(r.acceptance_fraction, 0.3);
  EXPECT_LT(r.acceptance_fraction, 0.9);
  EXPECT_TRUE(r.warning.empty()) << r.warning;
}

TEST(EnsembleSampler, RespectsABoundedSupport) {
  EnsembleOptions o = GaussianOptions();
  o.steps = 3000;
  o.centre = {0.5, 0.0};
  // A standard normal in x₀ truncated to x₀ > 0, uniform in x₁ on [−1, 1].
  const EnsembleResult r = SampleEnsemble(
      [](std::span<const double> x) {
        if (x[0] <= 0.0 || std::abs(x[1]) > 1.0) return -std::numeric_limits<double>::infinity();
        return -0.5 * x[0] * x[0];
      },
      o);
  for (const auto& s : r.samples) ASSERT_TRUE(s[0] > 0.0 && std::abs(s[1]) <= 1.0);
  const double ess = static_cast<double>(r.samples.size()) / r.autocorrelation_time[0];
  EXPECT_NEAR(r.mean[0], std::sqrt(2.0 / std::numbers::pi), 4.0 * 0.6 / std::sqrt(ess));
  EXPECT_NEAR(r.mean[1], 0.0, 4.0 * 0.58 / std::sqrt(static_cast<double>(r.samples.size()) / r.autocorrelation_time[1]));
  EXPECT_TRUE(r.warning.empty()) << r.warning;
}

TEST(EnsembleSampler, SameSeedSameChainOnAnyThreadCount) {
  EnsembleOptions o = GaussianOptions();
  o.steps = 300;
  o.burn_in = 50;
  o.thin = 5;
  const EnsembleResult a = SampleEnsemble(CorrelatedGaussian, o);
  o.threads = 2;
  const EnsembleResult b = SampleEnsemble(CorrelatedGaussian, o);
  EXPECT_EQ(a.samples, b.samples);
  EXPECT_EQ(a.log_probability, b.log_probability);
  EXPECT_EQ(a.kept_steps, 50);
  o.seed = 43;
  EXPECT_NE(SampleEnsemble(CorrelatedGaussian, o).samples, a.samples);
  // 250 steps of a chain with τ ≈ 20–40 are far fewer than 50 τ.
  EXPECT_NE(a.warning.find("shorter than 50 autocorrelation times"), std::string::npos) << a.warning;
}

TEST(EnsembleSampler, AutocorrelationTimeOfAnAr1Process) {
  // x_t = φ x_{t−1} + ε_t has τ = (1 + φ)/(1 − φ) = 19 for φ = 0.9.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  std::vector<std::vector<double>> chains(32, std::vector<double>(20000));
  for (auto& chain : chains) {
    double x = normal(rng) / std::sqrt(1.0 - 0.81);
    for (double& v : chain) v = x = 0.9 * x + normal(rng);
  }
  EXPECT_NEAR(IntegratedAutocorrelationTime(chains), 19.0, 1.5);
  chains[3].pop_back();
  EXPECT_THROW(IntegratedAutocorrelationTime(chains), UsageError);
}

TEST(EnsembleSampler, BadOptionsNameTheField) {
  EnsembleOptions o = GaussianOptions();
  o.walkers = 3;
  EXPECT_NE(MessageOf([&] { SampleEnsemble(CorrelatedGaussian, o); }).find("walkers = 3"), std::string::npos);
  o = GaussianOptions();
  o.burn_in = o.steps;
  EXPECT_NE(MessageOf([&] { SampleEnsemble(CorrelatedGaussian, o); }).find("burn_in"), std::string::npos);
  o = GaussianOptions();
  o.initial.assign(16, {0.0, 0.0});
  EXPECT_NE(MessageOf([&] { SampleEnsemble(CorrelatedGaussian, o); }).find("same parameter 0"), std::string::npos);
  o = GaussianOptions();
  EXPECT_THROW(SampleEnsemble([](std::span<const double>) { return std::nan(""); }, o), RuntimeFailure);
}

}  // namespace
}  // namespace drumlab::calibration
