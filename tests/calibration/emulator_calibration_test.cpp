// The emulator-based calibration on stand-ins of the DEM: a design of noisy windows, emulators,
// NLopt and the ensemble sampler on them, the confirmation run and the refinement.
#include <atomic>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "drumlab/calibration/emulator_calibration.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "standin.h"
#include "twin.h"

namespace drumlab::calibration {
namespace {

namespace fs = std::filesystem;
using testing::MakeNoisyTwin;
using testing::NoisyHeatModel;
using testing::Twin;

fs::path TestDir() {
  const fs::path d = fs::path(DRUMLAB_BINARY_DIR) / "tests" / ("calibration_emulator_" + std::to_string(getpid())) /
                     ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Counts the inner model's evaluations (the DEM windows a real design would run). It can fail
// like a killed run (every call after `fail_after`), or on `condition` at one θ like a blow-up
// (SimulationFailure) or like a full disk (RuntimeFailure).
class Counting : public ForwardModel {
 public:
  explicit Counting(ForwardModel* inner) : inner_(inner) {}
  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& c,
                             const solver::EffectsConfig& effects) override {
    ++calls;
    if (fail_after >= 0 && calls > fail_after) throw std::runtime_error("killed (stand-in)");
    if (c.name == condition && theta.Hash() == blow_up.Hash()) throw SimulationFailure("DEM blow-up (stand-in)");
    if (c.name == condition && theta.Hash() == transient.Hash()) throw RuntimeFailure("cannot write (stand-in)");
    return inner_->Evaluate(theta, c, effects);
  }
  std::string Describe() const override { return "counting " + inner_->Describe(); }
  std::string Identity() const override { return inner_->Identity(); }  // counting changes no result
  bool HasSamplingError() const override { return true; }
  std::atomic<int> calls{0};
  int fail_after = -1;
  std::string condition;  // where blow_up and transient fail
  MechanicalParameters blow_up, transient;

 private:
  ForwardModel* inner_;
};

Job TwinJob(const Twin& twin) {
  Job job;
  job.data = twin.data;
  job.parameters = {FittedParameter{"dynamic_friction", {"contact.particle_particle.dynamic_friction"}, 0.1, 0.9, 0.5},
                    FittedParameter{"restitution", {"contact.particle_particle.restitution"}, 0.2, 0.95, 0.5}};
  job.fingerprint = 7;
  job.spec.algorithm.screen_points = 16;
  job.spec.algorithm.max_evaluations = 150;
  job.spec.algorithm.threads = 2;
  return job;
}

EmulatorOptions TwinEmulator(const fs::path& dir) {
  EmulatorOptions o;
  o.design_points = 16;
  o.refine_points = 6;
  o.steps = 600;
  o.burn_in = 200;
  o.threads = 2;
  o.store = dir / "store";
  o.out_dir = dir / "out";
  fs::create_directories(o.out_dir);
  return o;
}

Options NloptFor(const Job& job) {
  Options o = OptionsFromJob(job, {});
  o.log_path.clear();
  return o;
}

// Most tests here start from the same noisy twin (4 % window noise, 3 beds of scatter, seed 11),
// its job and the emulator's options in a fresh folder of the test.
class CalibrationEmulatorNoisyTwin : public ::testing::Test {
 protected:
  const fs::path dir = TestDir();
  NoisyHeatModel noisy{0.04, 3};
  const Twin twin = MakeNoisyTwin(noisy, true, 11);
  const Job job = TwinJob(twin);
  EmulatorOptions o = TwinEmulator(dir);
};

// A twin whose windows are noisy like the DEM's (observables ± window error, heat source ± 4 %):
// the posterior from 16 design windows per condition covers the truth, and the run costs the
// design, one reference evaluation and the confirmation, not an NLopt search on the model.
TEST_F(CalibrationEmulatorNoisyTwin, NoisyTwinIsFittedBackWithinTwoSigmaFromSixteenWindowsPerCondition) {
  Counting model(&noisy);
  EmulatorRun run;
  CalibrateWithEmulator(o, NloptFor(job), job, &model, {}, &run);
  ASSERT_FALSE(run.posterior.mean.empty());
  ASSERT_EQ(run.posterior.names.size(), 3u);
  EXPECT_EQ(run.posterior.names[2], "lambda");
  const double truth[] = {twin.mu_k, twin.e, twin.lambda};
  for (int i = 0; i < 3; ++i) {
    const double sd = run.posterior.std[i];
    EXPECT_GT(sd, 0.0) << run.posterior.names[i];
    EXPECT_LT(sd, 0.2) << run.posterior.names[i];  // constrained, not the box
    EXPECT_LT(std::abs(run.posterior.mean[i] - truth[i]), 2.0 * sd)
        << run.posterior.names[i] << " = " << run.posterior.mean[i] << " ± " << sd << ", truth " << truth[i];
    // The summary reports the posterior's mean and σ (the optimum stays `best`).
    EXPECT_DOUBLE_EQ(run.summary.uncertainty.std[i], sd);
    EXPECT_DOUBLE_EQ(run.summary.uncertainty.value[i], run.posterior.mean[i]);
  }
  EXPECT_GT(run.posterior.acceptance, 0.1);
  EXPECT_LT(run.posterior.acceptance, 0.9);
  // Inner evaluations: the design (and refinements), the references and the confirmations only.
  const int per_condition = run.design_points;
  EXPECT_LE(per_condition, 16 + 2 * (6 + 1));
  EXPECT_LE(model.calls.load(), 2 * per_condition + 2 * run.rounds * 2);
  ASSERT_FALSE(run.confirmations.empty());
  EXPECT_FALSE(run.confirmations.back().rows.empty());
  // The emulator's leave-one-out error is stated against the windows' noise, per output.
  const auto& outs = run.emulator.at("conditions").at("rpm15_n800").at("outputs");
  for (const char* name : {"log_unit_rise", "dynamic_angle_deg", "fraction_in_flight"}) {
    ASSERT_TRUE(outs.contains(name)) << name;
    EXPECT_GT(outs.at(name).at("noise_std").get<double>(), 0.0) << name;
    EXPECT_TRUE(std::isfinite(outs.at(name).at("loo_rms_standardised").get<double>())) << name;
  }
}

// A killed design resumes from its stored points: nothing done is run again.
TEST_F(CalibrationEmulatorNoisyTwin, AKilledDesignResumesWithNoWindowRunTwice) {
  const auto points = DesignPoints(o, job.parameters, 0, {});
  ASSERT_EQ(points.size(), 16u);
  Counting killed(&noisy);
  killed.fail_after = 11;
  std::vector<ConditionDesign> partial;
  EvaluateDesign(o, job.data, job.parameters, &killed, {}, points, &partial);
  ASSERT_EQ(partial.size(), 2u);
  const std::size_t done = partial[0].x.size() + partial[1].x.size();
  EXPECT_EQ(done, 11u);
  Counting resumed(&noisy);
  std::vector<ConditionDesign> full;
  EvaluateDesign(o, job.data, job.parameters, &resumed, {}, points, &full);
  EXPECT_EQ(resumed.calls.load(), static_cast<int>(2 * points.size() - done));
  EXPECT_EQ(full[0].x.size() + full[1].x.size(), 2 * points.size());
  // The stored responses are the model's, bit for bit.
  Counting fresh(&noisy);
  std::vector<ConditionDesign> again;
  EvaluateDesign(o, job.data, job.parameters, &fresh, {}, points, &again);
  EXPECT_EQ(fresh.calls.load(), 0);
  for (std::size_t c = 0; c < 2; ++c) {
    for (std::size_t k = 0; k < points.size(); ++k) {
      EXPECT_EQ(again[c].responses[k].unit_K, full[c].responses[k].unit_K);
      EXPECT_EQ(again[c].responses[k].observables, full[c].responses[k].observables);
      EXPECT_EQ(again[c].responses[k].model_gain_variance, full[c].responses[k].model_gain_variance);
    }
  }
}

// A stored point of other inputs is never reused: its file is refused, naming it.
TEST_F(CalibrationEmulatorNoisyTwin, AStoredPointOfOtherInputsIsRefused) {
  const auto points = DesignPoints(o, job.parameters, 0, {});
  std::vector<ConditionDesign> designs;
  EvaluateDesign(o, job.data, job.parameters, &noisy, {}, {points[0]}, &designs);
  fs::path file;
  for (const auto& e : fs::directory_iterator(o.store.dir / "design")) file = e.path();
  ASSERT_FALSE(file.empty());
  nlohmann::json j = nlohmann::json::parse(ReadFile(file));
  j["theta"]["contact.particle_particle.restitution"] = 0.123;
  WriteJsonAtomically(file, j);
  std::vector<ConditionDesign> again;
  try {
    EvaluateDesign(o, job.data, job.parameters, &noisy, {}, {points[0]}, &again);
    FAIL() << "a point of other inputs was reused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("other inputs"), std::string::npos) << e.what();
  }
}

// A point whose simulation failed for its inputs (a blow-up) is stored with its error and left out
// again without a run; any other failure (a killed run, a full disk) is tried again.
TEST_F(CalibrationEmulatorNoisyTwin, APointThatBlewUpIsStoredAndNotRunAgain) {
  const auto points = DesignPoints(o, job.parameters, 0, {});
  const std::vector<std::vector<double>> three(points.begin(), points.begin() + 3);
  Counting failing(&noisy);
  failing.blow_up = ThetaOf(job.parameters, three[0]);
  failing.transient = ThetaOf(job.parameters, three[1]);
  failing.condition = job.data[0].condition.name;
  std::vector<ConditionDesign> first;
  EvaluateDesign(o, job.data, job.parameters, &failing, {}, three, &first);
  EXPECT_EQ(failing.calls.load(), 6);
  EXPECT_EQ(first[0].x.size(), 1u);  // two of three points failed on the first condition
  EXPECT_EQ(first[1].x.size(), 3u);
  Counting again(&noisy);
  again.blow_up = failing.blow_up;
  again.transient = failing.transient;
  again.condition = failing.condition;
  std::vector<ConditionDesign> second;
  EvaluateDesign(o, job.data, job.parameters, &again, {}, three, &second);
  EXPECT_EQ(again.calls.load(), 1) << "only the point that failed without a SimulationFailure is tried again";
  EXPECT_EQ(second[0].x.size(), 1u);
}

// A design shipped in a read-only folder of the store is read from there; nothing is run, and the
// store's own folder gets nothing.
TEST_F(CalibrationEmulatorNoisyTwin, ADesignInAReadOnlyFolderIsReadAndNotWritten) {
  const auto points = DesignPoints(o, job.parameters, 0, {});
  std::vector<ConditionDesign> made;
  EvaluateDesign(o, job.data, job.parameters, &noisy, {}, points, &made);
  o.store = WindowStore(dir / "own", {dir / "store"});
  Counting counting(&noisy);
  std::vector<ConditionDesign> read;
  EvaluateDesign(o, job.data, job.parameters, &counting, {}, points, &read);
  EXPECT_EQ(counting.calls.load(), 0);
  EXPECT_EQ(read[0].x.size(), points.size());
  EXPECT_FALSE(fs::exists(dir / "own"));
}

// A stochastic model whose beds differ: packing b shifts the angle by kBedOffset[b] degrees and
// scales the heat source by 1 + 0.05 b (a recording shows one bed, the design another).
constexpr double kBedOffset[] = {0.0, 2.0, -1.0, 3.0};
class Bedded : public ForwardModel {
 public:
  explicit Bedded(ForwardModel* inner) : inner_(inner) {}
  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& c,
                             const solver::EffectsConfig& effects) override {
    return inner_->Evaluate(theta, c, effects);
  }
  ConditionResponse EvaluateOnePacking(const MechanicalParameters& theta, const Condition& c,
                                       const solver::EffectsConfig& effects, int packing) override {
    ++calls;
    ConditionResponse r = inner_->Evaluate(theta, c, effects);
    r.observables["dynamic_angle_deg"] += kBedOffset[packing];
    for (double& u : r.unit_K) u *= 1.0 + 0.05 * packing;
    return r;
  }
  std::string Describe() const override { return "bedded " + inner_->Describe(); }
  std::string Identity() const override { return inner_->Identity(); }
  bool HasSamplingError() const override { return true; }
  std::atomic<int> calls{0};

 private:
  ForwardModel* inner_;
};

// The reference point on three more beds (EvaluateBeds): stored beside the design and read back
// without a run; the emulated model moves each output by the beds' mean less the design bed's
// and adds (1 + 1/K) times their spread beyond their own noise to its error against a recording,
// while its predictions (what a confirmation on the design's bed is held to) stay.
TEST_F(CalibrationEmulatorNoisyTwin, TheReferencePointOnMoreBedsShiftsAndWidensTheModelsError) {
  ASSERT_EQ(o.beds, 4);
  const auto points = DesignPoints(o, job.parameters, 0, {});
  Bedded bedded(&noisy);
  std::vector<ConditionDesign> designs;
  EvaluateDesign(o, job.data, job.parameters, &bedded, {}, points, &designs);
  EvaluateBeds(o, job.data, job.parameters, &bedded, {}, &designs);
  EXPECT_EQ(bedded.calls.load(), 2 * 3);
  ASSERT_EQ(designs[0].beds.size(), 4u);
  const std::size_t ref = ReferencePoint(job.parameters, designs[0].x);
  EXPECT_EQ(designs[0].bed_x, designs[0].x[ref]);
  EXPECT_EQ(designs[0].beds[0].observables, designs[0].responses[ref].observables);
  EXPECT_DOUBLE_EQ(designs[0].beds[2].observables.at("dynamic_angle_deg"),
                   designs[0].responses[ref].observables.at("dynamic_angle_deg") - 1.0);
  int files = 0;
  for (const auto& e : fs::directory_iterator(o.store.dir / "design")) files += e.path().extension() == ".json";
  EXPECT_EQ(files, 2 * 16 + 2 * 3);
  Bedded again(&noisy);
  std::vector<ConditionDesign> read = designs;
  EvaluateBeds(o, job.data, job.parameters, &again, {}, &read);
  EXPECT_EQ(again.calls.load(), 0) << "a stored bed was run again";
  ASSERT_EQ(read[0].beds.size(), 4u);
  EXPECT_EQ(read[0].beds[3].unit_K, designs[0].beds[3].unit_K);

  std::vector<ConditionDesign> one_bed = designs;
  for (ConditionDesign& d : one_bed) d.beds.clear();
  EmulatedModel with(&noisy, job.parameters, designs, {}, 1), without(&noisy, job.parameters, one_bed, {}, 1);
  const Condition& c = job.data[0].condition;
  const MechanicalParameters theta = ThetaOf(job.parameters, designs[0].x[ref]);
  const ConditionResponse a = with.Evaluate(theta, c, {}), b = without.Evaluate(theta, c, {});
  // Shift: mean of {0, 2, -1, 3} less the design bed's 0.
  EXPECT_NEAR(a.observables.at("dynamic_angle_deg") - b.observables.at("dynamic_angle_deg"), 1.0, 1e-9);
  double noise = 0.0;
  for (const ConditionResponse& r : designs[0].beds) noise += std::pow(r.observable_std.at("dynamic_angle_deg"), 2) / 4;
  const double spread = 10.0 / 3.0;  // sample variance of the offsets
  EXPECT_NEAR(std::pow(a.observable_std.at("dynamic_angle_deg"), 2) - std::pow(b.observable_std.at("dynamic_angle_deg"), 2),
              1.25 * (spread - noise), 1e-9);
  EXPECT_GT(a.model_gain_variance, b.model_gain_variance);
  EXPECT_GT(a.unit_K.back(), b.unit_K.back());  // the other beds' heat sources are larger
  // Predictions (a confirmation runs on the design's bed) do not move.
  EXPECT_EQ(with.Predict(c.name, designs[0].x[ref]).at("dynamic_angle_deg").mean,
            without.Predict(c.name, designs[0].x[ref]).at("dynamic_angle_deg").mean);
}

// A window's blocked error of the heat source is an upper estimate (the power's blocks correlate
// beyond the block length): where the beds scatter less than their own stated noise, pooled over
// the conditions, the design's noise of that output is scaled down to the beds' spread before the
// emulator is fitted (never up: a larger spread is the scatter from bed to bed), and a scale below
// kMinPooledDof degrees of freedom is not acted on.
TEST_F(CalibrationEmulatorNoisyTwin, ABlockedNoiseTheBedsDoNotShowIsScaledDownToTheirSpread) {
  std::vector<ConditionDesign> designs;
  EvaluateDesign(o, job.data, job.parameters, &noisy, {}, DesignPoints(o, job.parameters, 0, {}), &designs);
  ASSERT_EQ(designs.size(), 2u);
  // Every window claims a 20 % heat-source error; four beds at the reference point differ by
  // factors whose logs scatter by about 1 %; their angles by ± 3 degrees against a stated 0.5.
  const double factors[] = {1.0, 1.01, 0.99, 1.02};
  const double angle_offsets[] = {0.0, 3.0, -3.0, 1.0};
  double ss = 0.0, mean = 0.0;
  for (double f : factors) mean += std::log(f) / 4.0;
  for (double f : factors) ss += std::pow(std::log(f) - mean, 2);
  for (ConditionDesign& d : designs) {
    for (ConditionResponse& r : d.responses) {
      r.model_gain_variance = 0.04;
      r.observable_std["dynamic_angle_deg"] = 0.5;
    }
    const std::size_t ref = ReferencePoint(job.parameters, d.x);
    d.bed_x = d.x[ref];
    d.beds.clear();
    for (int b = 0; b < 4; ++b) {
      ConditionResponse r = d.responses[ref];
      for (double& u : r.unit_K) u *= factors[b];
      r.observables["dynamic_angle_deg"] += angle_offsets[b];
      d.beds.push_back(r);
    }
  }
  EmulatedModel scaled(&noisy, job.parameters, designs, {}, 1);
  // Σ ss over the two conditions / Σ dof · noise: (2 ss) / (2 · 3 · 0.04).
  EXPECT_NEAR(scaled.NoiseScale("log_unit_rise"), ss / (3.0 * 0.04), 1e-12);
  EXPECT_LT(scaled.NoiseScale("log_unit_rise"), 0.01);
  EXPECT_EQ(scaled.NoiseScale("dynamic_angle_deg"), 1.0) << "a spread beyond the noise scaled the noise up";
  const nlohmann::json j = scaled.ToJson(false);
  EXPECT_NEAR(j["conditions"][designs[0].condition.name]["outputs"]["log_unit_rise"]["noise_scale"].get<double>(),
              ss / (3.0 * 0.04), 1e-12);
  // The emulator is fitted to the scaled noise: its noise at the design points is the beds'.
  const LeaveOneOut loo = scaled.Emulators(designs[0].condition.name).emulators().at("log_unit_rise").LeaveOneOutPredictions();
  EXPECT_NEAR(loo.mean_noise_std, std::sqrt(ss / 3.0), 1e-9);
  // One condition alone has 3 degrees of freedom: too few, the stated noise stands.
  EmulatedModel one(&noisy, job.parameters, {designs[0]}, {}, 1);
  EXPECT_EQ(one.NoiseScale("log_unit_rise"), 1.0);
  // A window's error of the heat source, as a recording rendered from one window carries it: the
  // design's noise as the emulator was fitted with it.
  const MechanicalParameters theta = ThetaOf(job.parameters, designs[0].bed_x);
  EXPECT_NEAR(scaled.Evaluate(theta, designs[0].condition, {}).window_gain_variance, ss / 3.0, 1e-12);
  EXPECT_NEAR(one.Evaluate(theta, designs[0].condition, {}).window_gain_variance, 0.04, 1e-12);
}

// A model whose curve shape and one observable both move with μ_k: the curves' time constant
// τ = 600 s + 1200 s μ_k, the angle 30° + 10° μ_k.
class ShapeAndAngle : public ForwardModel {
 public:
  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& c,
                             const solver::EffectsConfig&) override {
    const double mu = testing::Coefficient(theta, "dynamic_friction", 0.5);
    ConditionResponse r;
    r.time_s = c.time_s;
    for (double t : c.time_s) {
      r.offset_K.push_back(0.0);
      r.unit_K.push_back(1.0 - std::exp(-t / (600.0 + 1200.0 * mu)));
    }
    r.dissipated_power_W = 1.0;
    r.observables["dynamic_angle_deg"] = 30.0 + 10.0 * mu;
    return r;
  }
  std::string Describe() const override { return "shape and angle"; }
};

// One condition: precise curves (0.4 × ShapeAndAngle's at μ_k = curves_mu, σ 0.002 K) and the angle
// measured at 35 ± 0.5° (μ_k = 0.5); μ_k fitted on [0, 1], one λ per condition.
Problem ShapeAndAngleProblem(ForwardModel* model, double curves_mu) {
  Problem problem;
  problem.parameters = {FittedParameter{"dynamic_friction", {"contact.particle_particle.dynamic_friction"}, 0.0, 1.0, 0.5}};
  problem.lambda = LambdaOptions{LambdaMode::kPerCondition};
  problem.model = model;
  ConditionData d;
  d.condition = Condition{"c", 35.0, 600, testing::PaperTimes()};
  ShapeAndAngle exact;
  for (double u : exact.Evaluate(ThetaOf(problem.parameters, {curves_mu}), d.condition, {}).unit_K) {
    d.rise_K.push_back(0.4 * u);
    d.sigma_K.push_back(0.002);
  }
  d.observables = {{"dynamic_angle_deg", 35.0, 0.5}};
  problem.data = {d};
  return problem;
}

EmulatorOptions ShortSampler() {
  EmulatorOptions o;
  o.steps = 1500;
  o.burn_in = 300;
  o.seed = 5;
  return o;
}

// The cut (TargetsSpec::curves_inform_mechanics = false): precise curves made at μ_k = 0.8 and
// an angle measured at μ_k = 0.5 ± 0.05. With the curves informing the mechanics the posterior
// is pulled towards 0.8; cut, it is the angle's, and λ still follows the curves.
TEST(CalibrationEmulator, TheCutPosteriorOfTheMechanicsIsTheObservablesAlone) {
  ShapeAndAngle model;
  Problem problem = ShapeAndAngleProblem(&model, 0.8);
  const EmulatorOptions o = ShortSampler();
  const Posterior joint = SamplePosterior(o, problem, {0.8}, {0.4});
  problem.curves_inform_mechanics = false;
  const Posterior cut = SamplePosterior(o, problem, {0.5}, {0.4});
  ASSERT_EQ(cut.names.size(), 2u);
  // Joint: the curves pull μ_k from the angle's 0.5 towards their 0.8 (here to 0.66 ± 0.03).
  EXPECT_GT(joint.mean[0], 0.6);
  EXPECT_LT(joint.std[0], 0.04);
  // Cut: the angle alone, 0.5 ± 0.05.
  EXPECT_NEAR(cut.mean[0], 0.5, 0.02);
  EXPECT_NEAR(cut.std[0], 0.05, 0.01);
  // λ follows the curves at each μ_k: below the 0.4 of μ_k = 0.8, where τ is shorter.
  EXPECT_GT(cut.mean[1], 0.3);
  EXPECT_LT(cut.mean[1], joint.mean[1]);
}

// ShapeAndAngle with a sampling error of its heat source: the model's own (model_gain_variance)
// and one window's (window_gain_variance).
class ScaleError : public ShapeAndAngle {
 public:
  ScaleError(double model_variance, double window_variance) : model_(model_variance), window_(window_variance) {}
  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& c,
                             const solver::EffectsConfig& effects) override {
    ConditionResponse r = ShapeAndAngle::Evaluate(theta, c, effects);
    r.model_gain_variance = model_;
    r.window_gain_variance = window_;
    return r;
  }
  bool HasSamplingError() const override { return true; }

 private:
  double model_, window_;
};

// The posterior holds the model's error of the heat source (model_gain_variance, at the start
// point, as the NLopt fit does): a 5 % error of the model's scale widens λ's posterior to about
// 5 % of λ, where the measurement alone pins it far tighter.
TEST(CalibrationEmulator, ThePosteriorOfLambdaHoldsTheModelsErrorOfTheHeatSource) {
  ShapeAndAngle exact;
  ScaleError noisy(0.05 * 0.05, 0.0);
  Problem problem = ShapeAndAngleProblem(&exact, 0.5);
  const EmulatorOptions o = ShortSampler();
  const Posterior measured = SamplePosterior(o, problem, {0.5}, {0.4});
  problem.model = &noisy;
  const Posterior held = SamplePosterior(o, problem, {0.5}, {0.4});
  EXPECT_LT(measured.std[1], 0.006);
  EXPECT_NEAR(held.std[1], 0.05 * 0.4, 0.006);
}

// emulator.min_refinements: the fit's neighbourhood gets its round of refinement whatever its one
// confirmation window says; max_refinements still bounds the rounds, and a minimum above it is
// refused.
TEST_F(CalibrationEmulatorNoisyTwin, AskedForARefinementTheFitGetsOneEvenWhenItsConfirmationPasses) {
  o.min_refinements = 1;
  o.max_refinements = 1;
  EmulatorRun run;
  CalibrateWithEmulator(o, NloptFor(job), job, &noisy, {}, &run);
  EXPECT_EQ(run.rounds, 2);
  ASSERT_EQ(run.confirmations.size(), 2u);
  // The Sobol design, its confirmation, the refinement and the refined fit's confirmation.
  EXPECT_EQ(run.design_points, o.design_points + 1 + o.refine_points + 1);
  o.min_refinements = 2;
  EXPECT_NE(o.Validate().find("min_refinements"), std::string::npos);
  EXPECT_THROW(CalibrateWithEmulator(o, NloptFor(job), job, &noisy, {}, &run), UsageError);
}

// A recording rendered from one DEM window (targets.recording_source = "dem_window") differs from
// the model's mean by that window's sampling error of the heat source: a 5 % window error widens
// λ's posterior to about 5 % of λ; a recording of a whole experiment is not told about it.
TEST(CalibrationEmulator, ARecordingRenderedFromOneWindowCarriesThatWindowsErrorOfTheHeatSource) {
  ScaleError windowed(0.0, 0.05 * 0.05);
  Problem problem = ShapeAndAngleProblem(&windowed, 0.5);
  const EmulatorOptions o = ShortSampler();
  const Posterior experiment = SamplePosterior(o, problem, {0.5}, {0.4});
  for (ConditionData& d : problem.data) d.recording_is_window = true;
  const Posterior window = SamplePosterior(o, problem, {0.5}, {0.4});
  EXPECT_LT(experiment.std[1], 0.006);
  EXPECT_NEAR(window.std[1], 0.05 * 0.4, 0.006);
}

// A model with a narrow feature the first design cannot see, right where the smooth emulator puts
// the fit (the data are the model without the feature at the truth): the confirmation run at the
// fit falls outside the emulator's error, the design is refined around the fit, and the refined
// emulator agrees with the model at the new fit.
class NarrowBump : public ForwardModel {
 public:
  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& c,
                             const solver::EffectsConfig& effects) override {
    ConditionResponse r = standin_.Evaluate(theta, c, effects);
    const double mu_k = testing::Coefficient(theta, "dynamic_friction", 0.5);
    const double e = testing::Coefficient(theta, "restitution", 0.6);
    const double d2 = std::pow((mu_k - 0.42) / 0.04, 2) + std::pow((e - 0.72) / 0.05, 2);
    r.observables["dynamic_angle_deg"] += 3.0 * std::exp(-0.5 * d2);
    r.observable_std = {{"dynamic_angle_deg", 0.05}, {"fraction_in_flight", 0.001}};
    r.model_gain_variance = 1e-6;
    return r;
  }
  std::string Describe() const override { return "stand-in with a narrow bump"; }
  bool HasSamplingError() const override { return true; }

 private:
  testing::StandInModel standin_;
};

TEST(CalibrationEmulator, AConfirmationOutsideTheEmulatorsErrorRefinesTheDesignAroundTheFit) {
  const fs::path dir = TestDir();
  NarrowBump bump;
  Twin twin = testing::MakeTwin(false, 5);
  MechanicalParameters truth;
  truth.values["contact.particle_particle.dynamic_friction"] = twin.mu_k;
  truth.values["contact.particle_particle.restitution"] = twin.e;
  testing::StandInModel smooth;
  for (ConditionData& d : twin.data) {
    const ConditionResponse r = smooth.Evaluate(truth, d.condition, {});
    d.observables.push_back(Observable{"dynamic_angle_deg", r.observables.at("dynamic_angle_deg"), 0.1});
    d.observables.push_back(Observable{"fraction_in_flight", r.observables.at("fraction_in_flight"), 0.002});
  }
  const Job job = TwinJob(twin);
  EmulatorOptions o = TwinEmulator(dir);
  o.design_points = 8;
  o.refine_points = 8;
  o.refine_fraction = 0.1;
  o.max_refinements = 3;
  EmulatorRun run;
  CalibrateWithEmulator(o, NloptFor(job), job, &bump, {}, &run);
  ASSERT_GE(run.rounds, 2) << "the coarse design's confirmation should have failed";
  EXPECT_FALSE(run.confirmations.front().passed);
  EXPECT_GT(run.design_points, 8);
  EXPECT_TRUE(run.confirmations.back().passed) << "max |z| " << run.confirmations.back().max_abs_z;
}

}  // namespace
}  // namespace drumlab::calibration
