// The evaluation log has one reader (calibration/evaluation_log.h): the calibration's resume and
// the report read the same log the same way, torn lines and damage included.
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/reports/results.h"
#include "standin.h"

namespace drumlab::reports {
namespace {

namespace fs = std::filesystem;
using calibration::Options;
using calibration::Problem;
using calibration::Summary;

fs::path TestDir() {
  const fs::path d = fs::path(DRUMLAB_BINARY_DIR) / "tests" / ("reports_evaluation_log_" + std::to_string(getpid())) /
                     ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::remove_all(d);
  fs::create_directories(d / "calibration");
  return d;
}

// One condition made by the stand-in at known coefficients; two of them fitted.
Problem StandInProblem(calibration::ForwardModel* model) {
  calibration::MechanicalParameters truth;
  truth.values["contact.particle_particle.dynamic_friction"] = 0.42;
  truth.values["contact.particle_particle.restitution"] = 0.72;
  const calibration::Condition c{ConditionName(15.0, 800), 15.0, 800, calibration::testing::PaperTimes()};
  calibration::ConditionData d;
  d.condition = c;
  d.rise_K = calibration::testing::StandInRise(calibration::testing::Mechanics(truth, c), {}, 0.25, c.time_s);
  d.sigma_K.assign(d.rise_K.size(), 0.05);
  Problem p;
  p.data = {d};
  p.parameters = {{"dynamic_friction", {"contact.particle_particle.dynamic_friction"}, 0.1, 0.9, 0.5},
                  {"restitution", {"contact.particle_particle.restitution"}, 0.2, 0.95, 0.5}};
  p.model = model;
  p.fingerprint = 7;
  return p;
}

// A screen of five points and nothing else, so a start that finds all five in the log runs nothing.
Options ScreenOnly(const fs::path& log, int stop_after) {
  Options o;
  o.screen_points = 5;
  o.max_evaluations = 5;
  o.threads = 1;
  o.uncertainty = false;
  o.log_path = log;
  o.stop_after_new_evaluations = stop_after;
  return o;
}

std::vector<std::string> Lines(const fs::path& path) {
  std::istringstream in(ReadFile(path));
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(EvaluationLog, TornLineReadsTheSameInTheResumeAndInTheReport) {
  const fs::path job = TestDir();
  const fs::path log = job / "calibration" / "evaluations.jsonl";
  calibration::testing::StandInModel model;
  const Problem problem = StandInProblem(&model);
  Summary s;
  calibration::Calibrate(ScreenOnly(log, 3), problem, &s);  // killed after three evaluations ...
  { std::ofstream(log, std::ios::app) << R"({"type":"evaluation","hash":12)"; }  // ... while writing the fourth
  const JobResults killed = LoadJobResults(job);
  EXPECT_EQ(killed.calibration.log_error, "");
  EXPECT_EQ(killed.calibration.evaluations.size(), 3u);
  EXPECT_EQ(killed.calibration.torn_lines, std::vector<int>{5});  // header, three records, the torn one
  EXPECT_EQ(killed.calibration.header.parameters, (std::vector<std::string>{"dynamic_friction", "restitution"}));

  // Resumed and killed again: the torn line now stands in the middle, ended by the resume.
  calibration::Calibrate(ScreenOnly(log, 2), problem, &s);
  EXPECT_EQ(s.new_evaluations, 2);
  ASSERT_EQ(Lines(log).size(), 7u);
  const JobResults resumed = LoadJobResults(job);
  EXPECT_EQ(resumed.calibration.log_error, "");
  EXPECT_EQ(resumed.calibration.torn_lines, std::vector<int>{5});

  // A third start reads all five from the log and runs nothing; its history (listed by x) is what
  // the report read (in the log's order), record by record.
  const int calls = model.calls.load();
  Summary third;
  calibration::Calibrate(ScreenOnly(log, 0), problem, &third);
  EXPECT_EQ(third.new_evaluations, 0);
  EXPECT_EQ(model.calls.load(), calls);
  ASSERT_EQ(third.history.size(), 5u);
  ASSERT_EQ(resumed.calibration.evaluations.size(), third.history.size());
  std::map<std::int64_t, calibration::EvaluationRecord> by_sequence;
  for (const auto& h : third.history) by_sequence[h.sequence] = h;
  ASSERT_EQ(by_sequence.size(), third.history.size());
  for (const Evaluation& r : resumed.calibration.evaluations) {
    ASSERT_EQ(by_sequence.count(r.sequence), 1u) << r.sequence;
    const calibration::EvaluationRecord& h = by_sequence.at(r.sequence);
    EXPECT_EQ(r.x, h.x);
    EXPECT_EQ(r.objective, h.objective);
    EXPECT_EQ(r.lambda, h.lambda);
    EXPECT_EQ(r.ok, h.ok);
  }
}

TEST(EvaluationLog, DamagedMiddleLineIsRefusedByBothNamingFileAndLine) {
  const fs::path job = TestDir();
  const fs::path log = job / "calibration" / "evaluations.jsonl";
  calibration::testing::StandInModel model;
  const Problem problem = StandInProblem(&model);
  Summary s;
  calibration::Calibrate(ScreenOnly(log, 0), problem, &s);
  const std::vector<std::string> intact = Lines(log);
  ASSERT_EQ(intact.size(), 6u);
  // Not JSON (and not a line cut short), and JSON that is no evaluation record.
  for (const std::string damage : {R"({"type":"evaluation","x":[0.5, oops], "objective": 1})",
                                   R"({"type":"evaluation","x":"0.5 0.5","objective":1})"}) {
    std::string text;
    for (std::size_t k = 0; k < intact.size(); ++k) text += (k == 2 ? damage : intact[k]) + "\n";
    WriteFileAtomically(log, text);
    try {
      calibration::Calibrate(ScreenOnly(log, 0), problem, &s);
      ADD_FAILURE() << "the calibration resumed from a damaged log: " << damage;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("evaluations.jsonl:3: "), std::string::npos) << e.what();
    }
    const JobResults loaded = LoadJobResults(job);
    EXPECT_NE(loaded.calibration.log_error.find("evaluations.jsonl:3: "), std::string::npos)
        << damage << " -> " << loaded.calibration.log_error;
    EXPECT_TRUE(loaded.calibration.evaluations.empty());
  }
}

}  // namespace
}  // namespace drumlab::reports
