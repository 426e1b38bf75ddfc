#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <thread>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/h5/h5.h"
#include "standin.h"
#include "twin.h"
#include "internal.h"  // HaltonDesign, ProfileFromEvaluations (calibration/src)

namespace drumlab::calibration {
namespace {

namespace fs = std::filesystem;
using testing::MakeNoisyTwin;
using testing::MakeTwin;
using testing::MakeTwinProblem;
using testing::NoisyHeatModel;
using testing::NoisyWindowModel;
using testing::Twin;

Options TwinOptions(const fs::path& log = {}) {
  Options o;
  o.screen_points = 12;
  o.local_starts = 2;
  o.max_evaluations = 120;
  o.xtol_rel = 1e-5;
  o.ftol_rel = 1e-9;
  o.threads = 2;
  o.log_path = log;
  return o;
}

fs::path TestDir() {
  // Per process: ctest -j runs this file's tests in parallel processes.
  const fs::path d = fs::path(DRUMLAB_BINARY_DIR) / "tests" / ("calibration_calibrate_" + std::to_string(getpid())) /
                     ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(CalibrationCalibrate, TwinExperimentIsFittedBackWithinItsUncertainty) {
  const Twin twin = MakeTwin(true);
  testing::StandInModel model;
  const Problem problem = MakeTwinProblem(twin, &model);
  Summary s;
  Calibrate(TwinOptions(), problem, &s);
  ASSERT_NE(s.status, "failed");
  ASSERT_EQ(s.uncertainty.names.size(), 3u);  // mu_k, e, lambda
  EXPECT_EQ(s.uncertainty.names[2], "lambda");
  const double truth[] = {twin.mu_k, twin.e, twin.lambda};
  for (int i = 0; i < 3; ++i) {
    const double sd = s.uncertainty.std_scaled[i];
    EXPECT_GT(sd, 0.0) << s.uncertainty.names[i];
    EXPECT_LT(sd, 0.1) << s.uncertainty.names[i];  // actually constrained
    EXPECT_LT(std::abs(s.uncertainty.value[i] - truth[i]), 3.0 * sd)
        << s.uncertainty.names[i] << " = " << s.uncertainty.value[i] << " ± " << sd << ", truth " << truth[i];
  }
  EXPECT_NEAR(s.lambda[0], twin.lambda, 0.03);
  // χ² of a right model is near its degrees of freedom (14 points + 4 observables - 3 parameters).
  EXPECT_LT(s.objective, 40.0);
  EXPECT_LE(s.evaluations, 120);
  EXPECT_EQ(s.new_evaluations, s.evaluations);
  for (const auto& w : s.warnings) EXPECT_EQ(w.find("appear only as a product"), std::string::npos) << w;
}

TEST(CalibrationCalibrate, ObservableResidualAddsTheModelsOwnNoise) {
  ConditionResponse r;
  r.observables["dynamic_angle_deg"] = 30.0;
  const Observable o{"dynamic_angle_deg", 33.0, 0.3};
  EXPECT_DOUBLE_EQ(ObservableResidual(o, r, "c"), 10.0);
  r.observable_std["dynamic_angle_deg"] = 0.4;
  EXPECT_DOUBLE_EQ(ObservableResidual(o, r, "c"), 6.0);  // 3 / hypot(0.3, 0.4)
  EXPECT_THROW(ObservableResidual(Observable{"fraction_in_flight", 0.1, 0.01}, r, "c"), RuntimeFailure);
}

// On an exactly quadratic χ² = ΔᵀC⁻¹Δ the profile is the covariance C itself.
TEST(CalibrationCalibrate, ProfileOfAQuadraticObjectiveIsItsCovariance) {
  const std::vector<FittedParameter> parameters = {FittedParameter{"dynamic_friction", {}, 0.2, 0.8, 0.5},
                                                   FittedParameter{"restitution", {}, 0.3, 0.9, 0.6}};
  const double s0 = 0.03, s1 = 0.05, r = 0.6, x0 = 0.45, x1 = 0.62;
  std::vector<EvaluationRecord> records;
  for (const auto& u : HaltonDesign(24, 2, 3)) {
    EvaluationRecord e;
    e.ok = true;
    e.x = {x0 + 6.0 * s0 * (u[0] - 0.5), x1 + 6.0 * s1 * (u[1] - 0.5)};
    const double a = (e.x[0] - x0) / s0, b = (e.x[1] - x1) / s1;
    e.objective = 7.0 + (a * a - 2.0 * r * a * b + b * b) / (1.0 - r * r);
    e.lambda = {0.25 + 0.1 * (e.x[0] - x0)};
    e.sequence = static_cast<std::int64_t>(records.size());
    records.push_back(e);
  }
  EvaluationRecord best;
  best.ok = true;
  best.x = {x0, x1};
  best.objective = 7.0;
  best.lambda = {0.25};
  records.push_back(best);
  int near = 0;  // the surface is fitted within Δχ² = 25 of the best
  for (const auto& e : records) near += e.objective <= best.objective + 25.0 ? 1 : 0;
  ASSERT_GE(near, 8);
  const ProfileEstimate p = ProfileFromEvaluations(parameters, records, best.x, best.objective);
  EXPECT_EQ(p.points, near);
  EXPECT_FALSE(p.flat);
  EXPECT_NEAR(p.std[0], s0, 1e-6);
  EXPECT_NEAR(p.std[1], s1, 1e-6);
  EXPECT_NEAR(p.covariance[0][1] / (p.std[0] * p.std[1]), r, 1e-6);
  ASSERT_EQ(p.lambda_gradient.size(), 1u);
  EXPECT_NEAR(p.lambda_gradient[0][0], 0.1, 1e-9);
  EXPECT_NEAR(p.lambda_gradient[0][1], 0.0, 1e-9);
}

// A nearly degenerate, noisy valley: the Jacobian at the best point follows the noise and
// reports a σ narrower than the evaluations themselves show; the reported σ must not be.
TEST(CalibrationCalibrate, UncertaintyIsNotNarrowerThanTheSpreadOfTheEvaluationsInADegenerateValley) {
  NoisyWindowModel model(0.3, 0.0, true);
  const Twin twin = MakeNoisyTwin(model, false, 11);
  const Problem problem = MakeTwinProblem(twin, &model);
  Summary s;
  Calibrate(TwinOptions(), problem, &s);
  ASSERT_NE(s.status, "failed");
  ASSERT_EQ(s.uncertainty.std.size(), 3u);
  bool jacobian_optimistic = false;
  for (std::size_t i = 0; i < 2; ++i) {
    // Every evaluation within Δχ² = 1 of the best lies inside a 1σ profile interval.
    double spread = 0.0;
    for (const auto& h : s.history) {
      if (h.ok && h.objective <= s.objective + 1.0) spread = std::max(spread, std::abs(h.x[i] - s.best_x[i]));
    }
    EXPECT_GE(s.uncertainty.std[i], spread) << s.uncertainty.names[i];
    EXPECT_GE(s.uncertainty.std[i], s.uncertainty.std_jacobian[i]);
    jacobian_optimistic = jacobian_optimistic || s.uncertainty.std_jacobian[i] < spread;
  }
  EXPECT_TRUE(jacobian_optimistic) << "the case must be one the local σ gets wrong, or this test tests nothing";
  bool warned = false;
  for (const auto& w : s.warnings) {
    warned = warned || w.find("not identifiable") != std::string::npos ||
             w.find("strongly correlated") != std::string::npos;
  }
  EXPECT_TRUE(warned);
}

// Noisy observables (the model's window error in the objective) and a second observable that
// separates friction from restitution: the truth is recovered within the reported σ.
TEST(CalibrationCalibrate, NoisyTwinWithTwoObservablesIsFittedBackWithinItsUncertainty) {
  NoisyWindowModel model(0.3, 0.004, false);
  const Twin twin = MakeNoisyTwin(model, true, 21);
  const Problem problem = MakeTwinProblem(twin, &model);
  Summary s;
  Calibrate(TwinOptions(), problem, &s);
  ASSERT_NE(s.status, "failed");
  ASSERT_EQ(s.uncertainty.std.size(), 3u);
  const double truth[] = {twin.mu_k, twin.e, twin.lambda};
  for (int i = 0; i < 3; ++i) {
    const double sd = s.uncertainty.std_scaled[i];
    EXPECT_LT(sd, 0.15) << s.uncertainty.names[i];  // identified, not just wide
    EXPECT_LT(std::abs(s.uncertainty.value[i] - truth[i]), 2.0 * sd)
        << s.uncertainty.names[i] << " = " << s.uncertainty.value[i] << " ± " << sd << ", truth " << truth[i];
  }
}

// λ*(θ)'s scatter about a quadratic in θ is the window noise λ* inherits: recovered from noisy
// records, zero from exact ones.
TEST(CalibrationCalibrate, LambdaScatterAboutTheSurfaceIsTheWindowNoise) {
  const std::vector<FittedParameter> parameters = {FittedParameter{"dynamic_friction", {}, 0.2, 0.8, 0.5},
                                                   FittedParameter{"restitution", {}, 0.3, 0.9, 0.6}};
  for (const double noise : {0.0, 0.004}) {
    std::mt19937_64 rng(3);
    std::normal_distribution<double> normal(0.0, 1.0);
    std::vector<EvaluationRecord> records;
    for (const auto& u : HaltonDesign(200, 2, 5)) {
      EvaluationRecord e;
      e.ok = true;
      e.x = {0.35 + 0.3 * u[0], 0.45 + 0.3 * u[1]};
      const double a = (e.x[0] - 0.5) / 0.05, b = (e.x[1] - 0.6) / 0.05;
      e.objective = 7.0 + a * a + b * b;
      // Curved in θ (the quadratic must absorb it) plus the window's own noise.
      e.lambda = {0.25 + 0.1 * (e.x[0] - 0.5) + 0.3 * (e.x[1] - 0.6) * (e.x[1] - 0.6) + noise * normal(rng)};
      records.push_back(e);
    }
    const ProfileEstimate p = ProfileFromEvaluations(parameters, records, {0.5, 0.6}, 7.0);
    ASSERT_GT(p.points, 20);
    ASSERT_EQ(p.lambda_scatter.size(), 1u);
    if (noise == 0.0) {
      EXPECT_LT(p.lambda_scatter[0], 1e-9);
    } else {
      EXPECT_NEAR(p.lambda_scatter[0], noise, 0.3 * noise);
    }
  }
}


// The window noise of the heat source goes 1 : 1 into λ, so λ's σ must hold it. Over
// independent twin experiments, each made by one window of the model at the truth (whose gain
// error the experiment states, as a camera states its gain's) and fitted through windows of its
// own, λ lands within 2σ of the truth as often as a right σ says (95 %) and z = (λ − truth)/σ has
// an rms near 1. Measured: 60 of 64 within 2σ, rms z 1.09; with the model's window term left out
// of λ's σ (the code before 2026-12-22), 51 of 64 and rms z 1.51.
TEST(CalibrationCalibrate, LambdaIsCoveredByItsSigmaWhenEveryWindowScalesTheHeatSourceAnew) {
  const double gain_std = 0.06;
  const int draws = 64;
  int covered = 0;
  double z2 = 0.0;
  for (int draw = 0; draw < draws; ++draw) {
    NoisyHeatModel model(gain_std, 1000 + draw);
    Twin twin = MakeNoisyTwin(model, true, 40 + draw);
    MechanicalParameters truth;
    truth.values["contact.particle_particle.dynamic_friction"] = twin.mu_k;
    truth.values["contact.particle_particle.restitution"] = twin.e;
    for (ConditionData& d : twin.data) {
      // The experiment is the truth's own window: its curves carry that window's gain.
      const ConditionResponse r = model.Evaluate(truth, d.condition, {});
      const std::vector<double> clean = testing::StandInModel().Evaluate(truth, d.condition, {}).unit_K;
      for (std::size_t k = 0; k < d.rise_K.size(); ++k) d.rise_K[k] += twin.lambda * (r.unit_K[k] - clean[k]);
      d.gain_variance += r.model_gain_variance;
    }
    Options options = TwinOptions();
    options.max_evaluations = 60;
    options.screen_points = 10;
    options.local_starts = 1;
    options.xtol_rel = 1e-3;
    Summary s;
    Calibrate(options, MakeTwinProblem(twin, &model), &s);
    ASSERT_NE(s.status, "failed");
    ASSERT_EQ(s.uncertainty.names.size(), 3u);
    ASSERT_EQ(s.uncertainty.lambda_window_std.size(), 1u);
    // The window term is in λ's σ, of the order of λ·gain_std/√2 for two conditions' windows
    // pooled with equal weight (the generalised least squares weighs them unequally).
    EXPECT_GE(s.uncertainty.lambda_window_std[0], 0.5 * s.lambda[0] * gain_std / std::sqrt(2.0)) << "draw " << draw;
    EXPECT_LE(s.uncertainty.lambda_window_std[0], 2.0 * s.lambda[0] * gain_std) << "draw " << draw;
    const double z = (s.uncertainty.value[2] - twin.lambda) / s.uncertainty.std_scaled[2];
    covered += std::abs(z) <= 2.0 ? 1 : 0;
    z2 += z * z;
  }
  EXPECT_GE(covered, 57) << covered << " of " << draws << " draws with λ within 2σ";
  EXPECT_LE(std::sqrt(z2 / draws), 1.3) << "rms of z over " << draws << " draws";
}

// A small drum on one thread whose window (samples every 5 ms) takes a fraction of a second.
solver::SimulationConfig SmallDrum(int particles, double settle_max_s, double window_start_s, double window_length_s,
                                   double replay_step_s) {
  solver::SimulationConfig base;
  base.particles.count = particles;
  base.run.threads = 1;
  base.run.settle_max_s = settle_max_s;
  base.thermal.window_start_s = window_start_s;
  base.thermal.window_length_s = window_length_s;
  base.thermal.sample_interval_s = 0.005;
  base.thermal.replay_step_s = replay_step_s;
  return base;
}

// A DEM window's flow observables come with their sampling error (blocking over the window's
// samples, never below the naive s/√n), are stored with the window and read back unchanged.
TEST(CalibrationDemMechanics, WindowObservablesCarryTheirSamplingError) {
  const fs::path dir = TestDir();
  const solver::SimulationConfig base = SmallDrum(60, 0.05, 0.05, 0.1, 0.05);
  DemMechanicsSource source(dir / "store", 1, base);
  const Condition condition{"rpm60_n60", 60.0, 60, {0.0, 60.0}};
  const solver::SimulationConfig config = SolverForwardModel::ConfigFor(base, {}, condition);
  const StoredMechanics first = source.Get(config, {}, condition);
  for (const std::string& name : FlowObservableNames()) {
    ASSERT_EQ(first.observables.count(name), 1u) << name;
    ASSERT_EQ(first.observable_std.count(name), 1u) << name;
  }
  fs::path meta = source.StorePath(config);
  meta.replace_extension(".json");
  const nlohmann::json j = nlohmann::json::parse(ReadFile(meta));
  const auto series = j.at("observable_series").at("dynamic_angle_deg").get<std::vector<double>>();
  ASSERT_EQ(series.size(), 20u);  // 0.1 s window sampled every 5 ms
  double mean = 0.0, ss = 0.0;
  for (double v : series) mean += v / series.size();
  for (double v : series) ss += (v - mean) * (v - mean);
  EXPECT_NEAR(first.observables.at("dynamic_angle_deg"), mean, 1e-9);
  EXPECT_GT(ss, 0.0);  // a rotating bed's surface moves
  EXPECT_GE(first.observable_std.at("dynamic_angle_deg"),
            std::sqrt(ss / (series.size() - 1.0) / series.size()) - 1e-12);
  const StoredMechanics again = source.Get(config, {}, condition);  // from the store
  EXPECT_EQ(again.observables, first.observables);
  EXPECT_EQ(again.observable_std, first.observable_std);
}

// A stored window is reused only when it was made from the same inputs: its JSON keeps them, and
// a store whose inputs differ (an edited file, a hash collision) is an error naming the file, never
// a silent reuse.
TEST(CalibrationDemMechanics, AStoredWindowOfOtherInputsIsNotReused) {
  const fs::path dir = TestDir();
  const solver::SimulationConfig base = SmallDrum(30, 0.02, 0.01, 0.02, 0.01);
  DemMechanicsSource source(dir / "store", 1, base);
  const Condition condition{"rpm60_n30", 60.0, 30, {0.0, 60.0}};
  const solver::SimulationConfig config = SolverForwardModel::ConfigFor(base, {}, condition);
  source.Get(config, {}, condition);
  fs::path meta = source.StorePath(config);
  meta.replace_extension(".json");
  nlohmann::json j = nlohmann::json::parse(ReadFile(meta));
  ASSERT_EQ(j.at("store_key").get<std::string>(), source.StoreKey(config));
  EXPECT_NO_THROW(source.Get(config, {}, condition));

  std::string key = source.StoreKey(config);
  const auto at = key.find("rpm = 60.0");
  ASSERT_NE(at, std::string::npos) << key;
  key.replace(at, 10, "rpm = 61.0");
  j["store_key"] = key;
  WriteJsonAtomically(meta, j);
  try {
    source.Get(config, {}, condition);
    ADD_FAILURE() << "a window of other inputs was reused";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(meta.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find("was made from other inputs"), std::string::npos) << msg;
    EXPECT_NE(msg.find("is `rpm = 61.0`, this run's is `rpm = 60.0`"), std::string::npos) << msg;
  }
  std::ofstream(meta) << "{ not json";
  EXPECT_THROW(source.Get(config, {}, condition), InputError);
}

// Prefetch runs every condition's packings (side by side on 2 threads); the evaluations after it
// run no window and equal those of a model that ran each window in turn.
TEST(CalibrationDemMechanics, PrefetchedWindowsAreTheOnesRunInTurn) {
  const fs::path dir = TestDir();
  solver::SimulationConfig base = SmallDrum(30, 0.02, 0.01, 0.02, 0.01);
  base.particles.packings = 2;
  const std::vector<Condition> conditions = {{"rpm30_n30", 30.0, 30, {0.0, 60.0}},
                                             {"rpm60_n30", 60.0, 30, {0.0, 60.0}}};
  DemMechanicsSource in_turn_source(dir / "in_turn", 1, base);
  SolverForwardModel in_turn(base, &in_turn_source, "lumped");
  DemMechanicsSource dem(dir / "prefetched", 1, base);
  std::atomic<int> runs{0};
  FunctionMechanicsSource counted(
      [&](const solver::SimulationConfig& config, const MechanicalParameters& theta, const Condition& c) {
        ++runs;
        return dem.Get(config, theta, c);
      },
      "counted DEM");
  SolverForwardModel prefetched(base, &counted, "lumped");
  prefetched.Prefetch({}, conditions, 2);
  EXPECT_EQ(runs.load(), 4) << "two conditions, two packings";
  for (const Condition& c : conditions) {
    const ConditionResponse a = in_turn.Evaluate({}, c, {});
    const ConditionResponse b = prefetched.Evaluate({}, c, {});
    EXPECT_EQ(a.unit_K, b.unit_K) << c.name;
    EXPECT_EQ(a.dissipated_power_W, b.dissipated_power_W) << c.name;
    EXPECT_EQ(a.observables, b.observables) << c.name;
  }
  EXPECT_EQ(runs.load(), 4) << "an evaluation after the prefetch ran a window";
}

// A store's read-only folders are read, never written: a window found there is reused as is, and
// a window none holds is run and written into the store's own folder only.
TEST(CalibrationDemMechanics, ReadOnlyFoldersOfAStoreAreReadAndNeverWritten) {
  const fs::path dir = TestDir();
  const solver::SimulationConfig base = SmallDrum(30, 0.02, 0.01, 0.02, 0.01);
  const Condition condition{"rpm60_n30", 60.0, 30, {0.0, 60.0}};
  const solver::SimulationConfig config = SolverForwardModel::ConfigFor(base, {}, condition);
  DemMechanicsSource shipped(dir / "shipped", 1, base);
  const StoredMechanics made = shipped.Get(config, {}, condition);
  auto files = [](const fs::path& folder) {
    std::set<std::string> names;
    if (fs::exists(folder)) {
      for (const auto& e : fs::recursive_directory_iterator(folder)) names.insert(e.path().filename().string());
    }
    return names;
  };
  const std::set<std::string> shipped_files = files(dir / "shipped");

  DemMechanicsSource layered(WindowStore(dir / "out", {dir / "missing", dir / "shipped"}), 1, base);
  EXPECT_EQ(layered.StorePath(config).parent_path(), dir / "shipped");
  EXPECT_EQ(layered.PendingParticleSteps(config), 0.0);
  const StoredMechanics read = layered.Get(config, {}, condition);
  EXPECT_EQ(read.observables, made.observables);
  EXPECT_TRUE(files(dir / "out").empty()) << "a window the read-only folder holds was run again";

  solver::SimulationConfig other = config;
  other.particles.seed += 1;
  EXPECT_GT(layered.PendingParticleSteps(other), 0.0);
  layered.Get(other, {}, condition);
  EXPECT_EQ(layered.StorePath(other).parent_path(), dir / "out");
  EXPECT_TRUE(fs::exists(layered.StorePath(other)));
  EXPECT_EQ(files(dir / "shipped"), shipped_files) << "a read-only folder was written";
  EXPECT_FALSE(fs::exists(dir / "missing"));
  // The writable folder is read first.
  const WindowStore both(dir / "out", {dir / "shipped"});
  EXPECT_EQ(both.FolderHolding({layered.StorePath(other).filename()}), dir / "out");
  EXPECT_EQ(both.FolderHolding({"nowhere.h5"}), dir / "out");
}

TEST(CalibrationCalibrate, TemperatureOnlyFitWarnsThatLambdaAndPowerAreAProduct) {
  const Twin twin = MakeTwin(false);
  testing::StandInModel model;
  const Problem problem = MakeTwinProblem(twin, &model);
  Summary s;
  Options o = TwinOptions();
  o.max_evaluations = 60;
  Calibrate(o, problem, &s);
  bool product = false, identifiability = false;
  for (const auto& w : s.warnings) {
    product = product || w.find("appear only as a product") != std::string::npos;
    identifiability = identifiability || w.find("not identifiable") != std::string::npos ||
                      w.find("strongly correlated") != std::string::npos;
  }
  EXPECT_TRUE(product);
  EXPECT_TRUE(identifiability) << "temperature alone cannot separate mu_k, e and lambda";
}

// A model whose response does not depend on θ, each evaluation taking a random time: every
// objective ties exactly, and the parallel screen and the two local searches finish in another
// order in every run.
struct FlatSlowModel : testing::StandInModel {
  ConditionResponse Evaluate(const MechanicalParameters&, const Condition& c,
                             const solver::EffectsConfig& effects) override {
    thread_local std::mt19937 rng(std::random_device{}());
    std::this_thread::sleep_for(std::chrono::microseconds(std::uniform_int_distribution<int>(0, 2000)(rng)));
    return StandInModel::Evaluate(MechanicalParameters{}, c, effects);
  }
};

// The fit of a flat objective (a parameter the data do not see) is the same point in every run:
// of equal objectives the smallest x, not the one whose thread stored it first (a second
// `mpirun drumlab calibrate` on a full store once landed elsewhere and ran its confirmation again).
TEST(CalibrationCalibrate, TheBestOfEqualObjectivesDoesNotDependOnWhichThreadFinishedFirst) {
  const Twin twin = MakeTwin(true);
  FlatSlowModel model;
  const Problem problem = MakeTwinProblem(twin, &model);
  Options o = TwinOptions();
  o.screen_points = 8;
  o.max_evaluations = 30;
  Summary first;
  Calibrate(o, problem, &first);
  ASSERT_FALSE(first.history.empty());
  std::vector<double> smallest;
  for (const auto& h : first.history) {
    EXPECT_EQ(h.objective, first.history.front().objective) << "the objective is not flat";
    // The uncertainty's Jacobian steps about the best point come after it was chosen.
    if (h.ok && h.phase != "jacobian" && (smallest.empty() || h.x < smallest)) smallest = h.x;
  }
  EXPECT_EQ(first.best_x, smallest);
  for (int run = 0; run < 6; ++run) {
    Summary s;
    Calibrate(o, problem, &s);
    EXPECT_EQ(s.best_x, first.best_x) << "run " << run;
    ASSERT_EQ(s.history.size(), first.history.size()) << "run " << run;
    for (std::size_t k = 0; k < s.history.size(); ++k) EXPECT_EQ(s.history[k].x, first.history[k].x) << k;
  }
}

// A job killed after k evaluations and started again loses and repeats nothing.
TEST(CalibrationCalibrate, KilledJobResumesWithNoEvaluationLostOrRepeated) {
  const fs::path dir = TestDir();
  const Twin twin = MakeTwin(true);
  // Reference: one uninterrupted run.
  testing::StandInModel ref_model;
  Summary ref;
  Calibrate(TwinOptions(dir / "ref.jsonl"), MakeTwinProblem(twin, &ref_model), &ref);
  ASSERT_EQ(ref.status == "interrupted", false);

  testing::StandInModel model;
  const Problem problem = MakeTwinProblem(twin, &model);
  Options first = TwinOptions(dir / "job.jsonl");
  first.stop_after_new_evaluations = 7;
  Summary a;
  Calibrate(first, problem, &a);
  EXPECT_EQ(a.status, "interrupted");
  EXPECT_EQ(a.new_evaluations, 7);
  const int calls_first = model.calls.load();
  EXPECT_EQ(calls_first, 7 * 2);  // two conditions per evaluation

  // A kill while a record is being written leaves a torn line; it must not poison the log.
  { std::ofstream(dir / "job.jsonl", std::ios::app) << R"({"type":"evaluation","hash":12)"; }

  Summary b;
  Calibrate(TwinOptions(dir / "job.jsonl"), problem, &b);
  EXPECT_NE(b.status, "interrupted");
  EXPECT_EQ(b.evaluations, ref.evaluations);
  EXPECT_EQ(b.new_evaluations, ref.evaluations - 7);
  EXPECT_EQ(model.calls.load() - calls_first, 2 * (ref.evaluations - 7));
  EXPECT_EQ(b.best_x, ref.best_x);
  EXPECT_DOUBLE_EQ(b.objective, ref.objective);
  // Each evaluation appears once in the log.
  std::ifstream in(dir / "job.jsonl");
  std::string line;
  std::set<std::uint64_t> hashes;
  int records = 0;
  while (std::getline(in, line)) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (...) {
      continue;
    }
    if (j["type"] != "evaluation") continue;
    ++records;
    hashes.insert(j["hash"].get<std::uint64_t>());
  }
  EXPECT_EQ(records, ref.evaluations);
  EXPECT_EQ(static_cast<int>(hashes.size()), records);

  // A third start does no new work at all.
  Summary c;
  const int before = model.calls.load();
  Calibrate(TwinOptions(dir / "job.jsonl"), problem, &c);
  EXPECT_EQ(c.new_evaluations, 0);
  EXPECT_EQ(model.calls.load(), before);
  EXPECT_EQ(c.best_x, ref.best_x);
}

TEST(CalibrationCalibrate, LogOfAnotherJobIsRefused) {
  const fs::path dir = TestDir();
  const Twin twin = MakeTwin(true);
  testing::StandInModel model;
  Problem problem = MakeTwinProblem(twin, &model);
  Options o = TwinOptions(dir / "job.jsonl");
  o.max_evaluations = 5;
  o.uncertainty = false;
  Summary s;
  Calibrate(o, problem, &s);
  problem.fingerprint = 100;
  EXPECT_THROW(Calibrate(o, problem, &s), UsageError);
}

// A log is reused only by the same job on the same model: another drum config (a --drum-set
// override), mode or effects is refused naming what differs, never silently reused.
struct OtherModel : testing::StandInModel {
  std::string Identity() const override { return "another drum config"; }
};

TEST(CalibrationCalibrate, LogOfTheSameJobOnAnotherModelIsRefusedNamingWhatDiffers) {
  const fs::path dir = TestDir();
  const Twin twin = MakeTwin(true);
  testing::StandInModel model;
  OtherModel other;
  const Problem direct = MakeTwinProblem(twin, &model);
  Job job;
  job.data = direct.data;
  job.parameters = direct.parameters;
  job.spec.lambda.mode = "shared";
  job.fingerprint = 42;
  const Problem a = MakeProblem(job, &model, {});
  const Problem b = MakeProblem(job, &other, {});
  solver::EffectsConfig convection;
  convection.convection.enabled = true;
  const Problem c = MakeProblem(job, &model, convection);
  EXPECT_NE(a.fingerprint, b.fingerprint);
  EXPECT_NE(a.fingerprint, c.fingerprint);
  EXPECT_EQ(a.fingerprint, MakeProblem(job, &model, {}).fingerprint);
  Options o = TwinOptions(dir / "job.jsonl");
  o.max_evaluations = 3;
  o.uncertainty = false;
  Summary s;
  Calibrate(o, a, &s);
  for (const auto& [p, what] : {std::pair{&b, "model (drum config after overrides"}, std::pair{&c, "model effects"}}) {
    try {
      Calibrate(o, *p, &s);
      ADD_FAILURE() << "a log of another model was reused";
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  }
  // The solver model's identity holds the effective drum config, overrides included.
  solver::SimulationConfig base;
  FunctionMechanicsSource none([](const solver::SimulationConfig&, const MechanicalParameters&,
                                  const Condition&) -> StoredMechanics { throw RuntimeFailure("unused"); },
                               "none");
  solver::SimulationConfig with_convection = base;
  with_convection.effects.convection.enabled = true;
  EXPECT_NE(SolverForwardModel(base, &none, "replay").Identity(),
            SolverForwardModel(with_convection, &none, "replay").Identity());
  EXPECT_NE(SolverForwardModel(base, &none, "replay").Identity(), SolverForwardModel(base, &none, "lumped").Identity());
}

// Every logged objective is weighed by the model's sampling error held in the covariance: a log
// written with another held error (here: the same model's description with another window
// noise) is refused naming it; with the same one it is resumed.
TEST(CalibrationCalibrate, LogWrittenWithAnotherHeldModelErrorIsRefused) {
  const fs::path dir = TestDir();
  NoisyHeatModel four(0.04, 1), six(0.06, 1);
  const Twin twin = MakeNoisyTwin(four, true, 7);
  Job job;
  job.data = twin.data;
  job.parameters = MakeTwinProblem(twin, &four).parameters;
  job.spec.lambda.mode = "shared";
  job.fingerprint = 43;
  Options o = TwinOptions(dir / "job.jsonl");
  o.max_evaluations = 3;
  o.uncertainty = false;
  Summary s;
  Calibrate(o, MakeProblem(job, &four, {}), &s);
  EXPECT_EQ(s.new_evaluations, 3);
  Calibrate(o, MakeProblem(job, &four, {}), &s);
  EXPECT_EQ(s.new_evaluations, 0);  // the same held error: resumed from the log
  try {
    Calibrate(o, MakeProblem(job, &six, {}), &s);
    ADD_FAILURE() << "a log written with another held model error was reused";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("model's sampling error held in the covariance"), std::string::npos)
        << e.what();
  }
}

TEST(CalibrationCalibrate, FailingSimulationsAreLoggedAndPenalisedNotFatal) {
  const fs::path dir = TestDir();
  const Twin twin = MakeTwin(true);
  testing::StandInModel model;
  model.fail_above_mu_k = 0.6;
  const Problem problem = MakeTwinProblem(twin, &model);
  Summary s;
  Calibrate(TwinOptions(dir / "job.jsonl"), problem, &s);
  EXPECT_GT(s.failed_evaluations, 0);
  EXPECT_NE(s.status, "failed");
  EXPECT_LT(s.best_x[0], 0.6);
  EXPECT_NEAR(s.best_x[0], twin.mu_k, 0.05);
  int failed_logged = 0;
  for (const auto& h : s.history) {
    if (!h.ok) {
      ++failed_logged;
      EXPECT_NE(h.error.find("blow-up"), std::string::npos);
      EXPECT_DOUBLE_EQ(h.objective, 1e12);
    }
  }
  EXPECT_EQ(failed_logged, s.failed_evaluations);
}

// A job that fits nothing (fixed λ, no parameter) crashed in the uncertainty step's SVD of a
// 0-column Jacobian (hostile campaign, bench/hostile/campaign.py); it now ends with its objective.
TEST(CalibrationCalibrate, AJobThatFitsNothingEndsWithItsObjectiveInsteadOfCrashing) {
  const Twin twin = MakeTwin(false);
  testing::StandInModel model;
  Problem problem = MakeTwinProblem(twin, &model);
  problem.parameters.clear();
  problem.lambda.mode = LambdaMode::kFixed;
  problem.lambda.fixed_value = 0.3;
  Summary s;
  Options o = TwinOptions();
  o.max_evaluations = 1;
  Calibrate(o, problem, &s);
  EXPECT_NE(s.status, "failed");
  EXPECT_TRUE(std::isfinite(s.objective));
  EXPECT_EQ(s.evaluations, 1);
}

TEST(CalibrationCalibrate, EveryAlgorithmRunsAndStaysInBudget) {
  const Twin twin = MakeTwin(true);
  for (const std::string algo : {"BOBYQA", "SBPLX", "COBYLA", "NELDERMEAD", "DIRECT-L", "CRS2", "MLSL"}) {
    testing::StandInModel model;
    const Problem problem = MakeTwinProblem(twin, &model);
    Options o = TwinOptions();
    o.algorithm = algo;
    o.max_evaluations = 80;
    o.uncertainty = false;
    Summary s;
    Calibrate(o, problem, &s);
    EXPECT_LE(s.evaluations, 80) << algo;
    EXPECT_NEAR(s.best_x[0], twin.mu_k, 0.1) << algo;
    EXPECT_LT(s.objective, 200.0) << algo;
  }
}

TEST(CalibrationCalibrate, WritesSummaryJsonAndHdf5History) {
  const fs::path dir = TestDir();
  const Twin twin = MakeTwin(true);
  testing::StandInModel model;
  const Problem problem = MakeTwinProblem(twin, &model);
  Summary s;
  Calibrate(TwinOptions(dir / "evaluations.jsonl"), problem, &s);
  WriteResults(dir, problem, s);
  const nlohmann::json j = nlohmann::json::parse(ReadFile(dir / "summary.json"));
  EXPECT_DOUBLE_EQ(j["best"]["dynamic_friction"].get<double>(), s.best_x[0]);
  EXPECT_DOUBLE_EQ(j["objective"].get<double>(), s.objective);
  EXPECT_EQ(j["evaluations"].get<int>(), s.evaluations);
  EXPECT_DOUBLE_EQ(j["lambda"]["rpm15_n800"].get<double>(), s.lambda[0]);
  EXPECT_TRUE(j.contains("uncertainty"));
  EXPECT_TRUE(j.contains("metadata"));
  // The file reads back through its record as the summary wrote it.
  SummaryFile expected = s.ToFile(problem);
  const SummaryFile back = record::ReadJsonFile<SummaryFile>(dir / "summary.json");
  expected.metadata.created_utc = back.metadata.created_utc;  // written a moment apart
  EXPECT_EQ(back, expected);
  EXPECT_EQ(back.BestX(problem.parameters, "summary.json"), s.best_x);
  h5::File f = h5::File::OpenReadOnly(dir / "calibration.h5");
  h5::Dims dims;
  const auto x = f.ReadDoubles("history/x", &dims);
  ASSERT_EQ(dims.size(), 2u);
  EXPECT_EQ(dims[0], static_cast<std::size_t>(s.evaluations));
  EXPECT_EQ(dims[1], 2u);
  EXPECT_EQ(f.ReadDoubles("best/x"), s.best_x);
  EXPECT_EQ(f.ReadDoubles("history/objective").size(), static_cast<std::size_t>(s.evaluations));
}

}  // namespace
}  // namespace drumlab::calibration
