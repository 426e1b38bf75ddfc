#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/h5/h5.h"
#include "standin.h"

namespace drumlab::calibration {
namespace {

namespace fs = std::filesystem;

// Twin experiment: curves and angles of repose made by the stand-in at known parameters.
struct Twin {
  double mu_k = 0.42, e = 0.72, lambda = 0.25;
  std::vector<ConditionData> data;
};

Twin MakeTwin(bool observables, std::uint64_t seed = 5) {
  Twin twin;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  MechanicalParameters truth;
  truth.values["contact.particle_particle.dynamic_friction"] = twin.mu_k;
  truth.values["contact.particle_particle.restitution"] = twin.e;
  for (auto [rpm, n] : {std::pair{15.0, 800}, std::pair{55.0, 800}}) {
    Condition c{ConditionName(rpm, n), rpm, n, testing::PaperTimes()};
    const auto mech = testing::Mechanics(truth, c);
    ExperimentCurve curve = testing::SynthCurve(mech, {}, twin.lambda, c, rng);
    ConditionData d;
    d.condition = c;
    d.rise_K = curve.temperature_rise_K;
    for (double s : curve.std_K) d.sigma_K.push_back(std::hypot(s / std::sqrt(5.0), 0.02));
    if (observables) {
      d.observables.push_back(Observable{"dynamic_angle_deg", mech.angle_deg + 0.3 * normal(rng), 0.3});
      d.observables.push_back(Observable{"fraction_in_flight", mech.flight_fraction + 0.004 * normal(rng), 0.004});
    }
    d.curve = curve;
    twin.data.push_back(d);
  }
  return twin;
}

Problem MakeTwinProblem(const Twin& twin, ForwardModel* model) {
  Problem p;
  p.data = twin.data;
  p.parameters = {FittedParameter{"dynamic_friction", {"contact.particle_particle.dynamic_friction"}, 0.1, 0.9, 0.5},
                  FittedParameter{"restitution", {"contact.particle_particle.restitution"}, 0.2, 0.95, 0.5}};
  p.model = model;
  p.fingerprint = 99;
  return p;
}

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
  const fs::path d = fs::path(DRUMLAB_BINARY_DIR) / "tests" / "calibration_calibrate" /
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
