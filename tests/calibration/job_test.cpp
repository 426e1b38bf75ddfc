#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include <unistd.h>

#include <gtest/gtest.h>

#include "drumlab/calibration/job.h"
#include "drumlab/calibration/synth.h"
#include "drumlab/core/config.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "standin.h"

namespace drumlab::calibration {
namespace {

namespace fs = std::filesystem;

class CalibrationJob : public ::testing::Test {
 protected:
  void SetUp() override {
    // Per process: ctest -j runs this file's tests in parallel processes.
    dir_ = fs::path(DRUMLAB_BINARY_DIR) / "tests" / ("calibration_job_" + std::to_string(getpid())) /
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::mt19937_64 rng(3);
    std::vector<ExperimentCurve> curves;
    for (auto [rpm, n] : {std::pair{15.0, 600}, std::pair{55.0, 600}}) {
      Condition c{ConditionName(rpm, n), rpm, n, testing::PaperTimes()};
      curves.push_back(testing::SynthCurve(testing::Mechanics({}, c), {}, 0.25, c, rng));
    }
    WriteCurvesCsv(dir_ / "curves.csv", curves);
    std::ofstream(dir_ / "drum.toml") << "[drum]\nrpm = 35.0\n";
  }
  fs::path Write(const std::string& text) {
    const fs::path p = dir_ / "job.toml";
    std::ofstream(p) << text;
    return p;
  }
  fs::path dir_;
};

const char* kGoodJob = R"(name = "twin"
drum_config = "drum.toml"
[experiments.rpm15_n600]
curves = "curves.csv"
[experiments.rpm15_n600.observables.dynamic_angle_deg]
value = 32.5
std = 0.5
[experiments.fast]
curves = "curves.csv"
condition = "rpm55_n600"
[parameters.dynamic_friction]
lower = 0.1
upper = 0.9
start = 0.4
[parameters.restitution]
lower = 0.2
upper = 0.95
pair = "particle_wall"
[lambda]
mode = "per_condition"
[algorithm]
name = "SBPLX"
max_evaluations = 50
seed = 7
)";

TEST_F(CalibrationJob, ResolvesExperimentsParametersAndTargets) {
  const Job job = LoadJob(Write(kGoodJob));
  ASSERT_EQ(job.data.size(), 2u);
  // Experiments are in table order (sorted by name): "fast" then "rpm15_n600".
  EXPECT_EQ(job.data[0].condition.name, "fast");
  EXPECT_DOUBLE_EQ(job.data[0].condition.rpm, 55.0);
  EXPECT_EQ(job.data[0].condition.particles, 600);
  EXPECT_EQ(job.data[1].condition.time_s.size(), 7u);
  ASSERT_EQ(job.data[1].observables.size(), 1u);
  EXPECT_DOUBLE_EQ(job.data[1].observables[0].value, 32.5);
  // σ of the mean = std/sqrt(5) ⊕ 0.02 K floor.
  const auto& c = job.data[1].curve;
  EXPECT_NEAR(job.data[1].sigma_K[3], std::hypot(c.std_K[3] / std::sqrt(5.0), 0.02), 1e-12);
  EXPECT_NEAR(job.data[1].sigma_K[0], 0.02, 1e-12);  // t = 0: only the floor
  ASSERT_EQ(job.parameters.size(), 2u);
  EXPECT_EQ(job.parameters[0].name, "dynamic_friction");
  EXPECT_EQ(job.parameters[0].keys.size(), 2u);
  EXPECT_EQ(job.parameters[1].keys, std::vector<std::string>{"contact.particle_wall.restitution"});
  EXPECT_DOUBLE_EQ(job.parameters[1].start, 0.575);  // middle of the bounds
  EXPECT_EQ(job.spec.lambda.mode, "per_condition");
  EXPECT_EQ(job.spec.algorithm.name, "SBPLX");
  EXPECT_EQ(job.spec.algorithm.seed, 7u);
  const MechanicalParameters theta = job.Theta({0.3, 0.8});
  EXPECT_DOUBLE_EQ(theta.values.at("contact.particle_particle.dynamic_friction"), 0.3);
  EXPECT_DOUBLE_EQ(theta.values.at("contact.particle_wall.restitution"), 0.8);
  EXPECT_EQ(theta.values.count("contact.particle_particle.restitution"), 0u);
  EXPECT_TRUE(fs::equivalent(job.drum_config, dir_ / "drum.toml"));
}

TEST_F(CalibrationJob, OverridesChangeTheFingerprint) {
  const fs::path p = Write(kGoodJob);
  const Job a = LoadJob(p);
  const Job b = LoadJob(p, {"algorithm.max_evaluations=80"});
  const Job c = LoadJob(p, {"lambda.mode=\"shared\""});
  EXPECT_EQ(b.spec.algorithm.max_evaluations, 80);
  EXPECT_EQ(a.fingerprint, b.fingerprint);  // the budget does not change the objective
  EXPECT_NE(a.fingerprint, c.fingerprint);
}

// Recordings replayed from one DEM window change the heat source's covariance, so the fingerprint;
// the default (a real experiment) leaves the fingerprint of older jobs as it was; anything else
// is refused naming the key and the choices.
TEST_F(CalibrationJob, RecordingsFromDemWindowsAreTheirOwnObjective) {
  const fs::path p = Write(kGoodJob);
  const Job experiment = LoadJob(p, {"targets.recording_source=\"experiment\""});
  const Job window = LoadJob(p, {"targets.recording_source=\"dem_window\""});
  EXPECT_EQ(experiment.fingerprint, LoadJob(p).fingerprint);
  EXPECT_NE(experiment.fingerprint, window.fingerprint);
  for (const ConditionData& d : experiment.data) EXPECT_FALSE(d.recording_is_window);
  for (const ConditionData& d : window.data) EXPECT_TRUE(d.recording_is_window);
  try {
    LoadJob(p, {"targets.recording_source=\"camera\""});
    ADD_FAILURE() << "an unknown recording source was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("targets.recording_source"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("dem_window"), std::string::npos) << e.what();
  }
}

// A synthetic experiment's job says its recordings are DEM windows, whether its fit tables have a
// [targets] table of their own (the key goes into it) or not (the job gets one).
TEST_F(CalibrationJob, ASyntheticExperimentsJobSaysItsRecordingsAreDemWindows) {
  std::vector<ExperimentCurve> curves(2);
  curves[0].condition = "rpm15_n600";
  curves[1].condition = "rpm55_n600";
  const std::string fit = "[lambda]\nmode = \"per_condition\"\n\n[parameters.dynamic_friction]\nlower = 0.1\n"
                          "upper = 0.9\n";
  for (const std::string& tables : {fit, fit + "\n[targets]\nobservable_weight = 2.0"}) {
    const Job job = LoadJob(Write(SynthJobToml(curves, "curves.csv", "drum.toml", "", tables)));
    EXPECT_EQ(job.spec.targets.recording_source, "dem_window") << tables;
    EXPECT_EQ(job.spec.lambda.mode, "per_condition");
    ASSERT_EQ(job.data.size(), 2u);
    EXPECT_TRUE(job.data[0].recording_is_window);
  }
  EXPECT_EQ(LoadJob(Write(SynthJobToml(curves, "curves.csv", "drum.toml", "", fit + "[targets]\nobservable_weight = 2.0\n")))
                .spec.targets.observable_weight,
            2.0);
}

// One [experiments.NAME] table of a synthetic job with frames.
struct SynthExperimentTable {
  std::string frames;
  double rpm = 0.0;
  int particles = 0;
  template <class V>
  void Visit(V& v) {
    v.Field("frames", frames, "frames");
    v.Field("rpm", rpm, "rpm");
    v.Field("particles", particles, "particles");
  }
};

// The synthetic job's text keeps its values exactly: a speed with more than six digits, and a
// folder name with a quote (data, never TOML syntax).
TEST_F(CalibrationJob, ASyntheticJobKeepsItsSpeedsAndNamesExactly) {
  std::vector<ExperimentCurve> curves(1);
  curves[0].condition = "rpm33_n600";
  curves[0].rpm = 100.0 / 3.0;
  curves[0].particles = 600;
  const std::string frames = "frames \"x\"\\y\n[evil]\nkey = 1 #";
  const std::string text = SynthJobToml(curves, "curves.csv", "my \"drum\".toml", frames, {});
  const config::Document doc = config::Document::FromString(text, "job.toml");
  EXPECT_FALSE(doc.Has("evil")) << text;
  SynthExperimentTable e;
  config::Loader loader(doc);
  loader.Section("experiments.rpm33_n600", e);
  for (const char* other : {"name", "drum_config", "targets", "lambda", "algorithm"}) loader.Ignore(other);
  loader.Finish();  // no key but these: the folder name made none
  EXPECT_EQ(e.frames, frames + "/rpm33_n600");
  EXPECT_EQ(e.rpm, 100.0 / 3.0);
  EXPECT_EQ(e.particles, 600);
  EXPECT_NE(text.find("drum_config = " + config::TomlString("my \"drum\".toml")), std::string::npos) << text;
}

// The cut (targets.curves_inform_mechanics = false) changes the objective, so the fingerprint; it
// is sampled on the emulator and needs observables to fit the mechanics to: each lack is refused
// naming the key.
TEST_F(CalibrationJob, TheCutOfTheCurvesNeedsTheEmulatorAndObservables) {
  const fs::path p = Write(kGoodJob);
  const Job base = LoadJob(p, {"emulator.enabled=true"});
  const Job cut = LoadJob(p, {"emulator.enabled=true", "targets.curves_inform_mechanics=false"});
  EXPECT_FALSE(cut.spec.targets.curves_inform_mechanics);
  EXPECT_NE(base.fingerprint, cut.fingerprint);
  auto refused = [&](const std::vector<std::string>& sets, const std::string& expected) {
    try {
      LoadJob(p, sets);
      ADD_FAILURE() << "accepted: " << expected;
    } catch (const config::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("targets.curves_inform_mechanics"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  };
  refused({"targets.curves_inform_mechanics=false"}, "emulator.enabled = true");
  std::string without = kGoodJob;
  without.erase(without.find("[experiments.rpm15_n600.observables"), std::string("[experiments.rpm15_n600.observables.dynamic_angle_deg]\nvalue = 32.5\nstd = 0.5\n").size());
  const fs::path q = Write(without);
  try {
    LoadJob(q, {"emulator.enabled=true", "targets.curves_inform_mechanics=false"});
    ADD_FAILURE() << "a cut without observables was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("needs flow observables"), std::string::npos) << e.what();
  }
}

// A typo is an error naming the file, the line and the key.
TEST_F(CalibrationJob, UnknownKeyIsRejectedWithFileLineAndKey) {
  std::string text = kGoodJob;
  text += "xtol_rell = 1e-3\n";  // line 25, inside [algorithm]
  const fs::path p = Write(text);
  try {
    LoadJob(p);
    FAIL() << "a bad job file was accepted";
  } catch (const config::ConfigError& e) {
    ASSERT_FALSE(e.problems().empty());
    const config::Problem& problem = e.problems()[0];
    EXPECT_EQ(problem.key, "algorithm.xtol_rell");
    EXPECT_EQ(problem.where.line, 25);
    EXPECT_NE(std::string(e.what()).find("job.toml:25"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("xtol_rell"), std::string::npos) << e.what();
  }
}

TEST_F(CalibrationJob, FlowObservablesAreTheSolverModelsAndUnknownOnesAreRejected) {
  std::string text = kGoodJob;
  text += "[experiments.fast.observables.fraction_in_flight]\nvalue = 0.35\nstd = 0.01\n";
  const Job job = LoadJob(Write(text));
  ASSERT_EQ(job.data[0].observables.size(), 1u);  // "fast"
  EXPECT_EQ(job.data[0].observables[0].name, "fraction_in_flight");
  EXPECT_DOUBLE_EQ(job.data[0].observables[0].std, 0.01);

  text = kGoodJob;
  const std::string table = "observables.dynamic_angle_deg]";
  text.replace(text.find(table), table.size(), "observables.angle_of_repose]");  // line 5
  try {
    LoadJob(Write(text));
    FAIL() << "an unknown flow observable was accepted";
  } catch (const config::ConfigError& e) {
    ASSERT_FALSE(e.problems().empty());
    EXPECT_EQ(e.problems()[0].key, "experiments.rpm15_n600.observables.angle_of_repose");
    EXPECT_EQ(e.problems()[0].where.line, 5);
    EXPECT_NE(std::string(e.what()).find("fraction_in_flight"), std::string::npos) << e.what();
  }
}

TEST_F(CalibrationJob, BadValuesAndNamesAreRejected) {
  std::string text = kGoodJob;
  text += "[parameters.friction]\nlower = 0.1\nupper = 0.5\n";  // not a coefficient (line 25)
  try {
    LoadJob(Write(text));
    FAIL() << "unknown parameter accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.problems()[0].key, "parameters.friction");
    EXPECT_EQ(e.problems()[0].where.line, 25);
    EXPECT_NE(std::string(e.what()).find("dynamic_friction"), std::string::npos);
  }
  std::string bounds = kGoodJob;
  bounds.replace(bounds.find("upper = 0.9"), 11, "upper = 0.05");
  EXPECT_THROW(LoadJob(Write(bounds)), config::ConfigError);
  std::string algo = kGoodJob;
  algo.replace(algo.find("\"SBPLX\""), 7, "\"LBFGS\"");
  EXPECT_THROW(LoadJob(Write(algo)), config::ConfigError);
}

TEST_F(CalibrationJob, MissingConditionNamesWhatTheCsvHas) {
  std::string text = kGoodJob;
  text.replace(text.find("\"rpm55_n600\""), 12, "\"rpm35_n600\"");
  try {
    LoadJob(Write(text));
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.problems()[0].key, "experiments.fast.condition");
    EXPECT_NE(std::string(e.what()).find("rpm15_n600, rpm55_n600"), std::string::npos) << e.what();
  }
}

// A frame folder's curve, and with `flow` its flow recording's four observables.
FrameFolder Folder(const std::string& name, bool flow) {
  FrameFolder f;
  f.curve.condition = name;
  f.curve.time_s = {0, 600};
  f.curve.temperature_rise_K = {0, 1};
  f.curve.std_K = {0, 0.1};
  f.curve.repeats = 5;
  if (flow) {
    f.flow_recording = "frames/flow";
    f.observables = {{"dynamic_angle_deg", {31.0, 0.3, 30}},
                     {"centre_of_mass_angle_deg", {28.0, 0.4, 30}},
                     {"surface_curvature_deg", {1.5, 0.6, 30}},
                     {"area_in_flight", {0.01, 0.0015, 30}}};
  }
  return f;
}

// The hook is process-wide: set for one test, cleared after it even when it fails.
class FramesHook {
 public:
  explicit FramesHook(bool flow) {
    SetFramesImporter([flow](const fs::path&, const std::string& name) { return Folder(name, flow); });
  }
  ~FramesHook() { SetFramesImporter(nullptr); }
};

TEST_F(CalibrationJob, FrameFoldersNeedTheImportHook) {
  const std::string text = "[experiments.a]\nframes = \"frames\"\nrpm = 15\nparticles = 600\n";
  EXPECT_THROW(LoadJob(Write(text)), config::ConfigError);
  const FramesHook hook(false);
  const Job job = LoadJob(Write(text));
  ASSERT_EQ(job.data.size(), 1u);
  EXPECT_DOUBLE_EQ(job.data[0].rise_K[1], 1.0);
  EXPECT_DOUBLE_EQ(job.data[0].condition.rpm, 15.0);
  EXPECT_TRUE(job.data[0].observables.empty());  // no flow recording, nothing typed
}

// With a flow recording every observable it measures is taken, σ = blocked error ⊕ camera floor;
// `observables_from_frames` picks some, the others may be typed.
TEST_F(CalibrationJob, FrameFoldersGiveTheirFlowObservables) {
  const FramesHook hook(true);
  std::string text = "[targets]\nframe_angle_floor_deg = 0.4\n[experiments.a]\nframes = \"frames\"\nrpm = 15\n"
                     "particles = 600\n";
  Job job = LoadJob(Write(text));
  std::map<std::string, Observable> got;
  for (const Observable& o : job.data[0].observables) got[o.name] = o;
  ASSERT_EQ(got.size(), 4u);
  EXPECT_DOUBLE_EQ(got.at("dynamic_angle_deg").value, 31.0);
  EXPECT_DOUBLE_EQ(got.at("dynamic_angle_deg").std, 0.5);  // 0.3 ⊕ 0.4
  EXPECT_DOUBLE_EQ(got.at("area_in_flight").value, 0.01);
  EXPECT_DOUBLE_EQ(got.at("area_in_flight").std, 0.0025);  // 0.0015 ⊕ the default 0.002
  const std::uint64_t all_four = job.fingerprint;

  text += "observables_from_frames = [\"dynamic_angle_deg\"]\n"
          "[experiments.a.observables.centre_of_mass_angle_deg]\nvalue = 27.0\nstd = 1.0\n";
  job = LoadJob(Write(text));
  ASSERT_EQ(job.data[0].observables.size(), 2u);
  EXPECT_EQ(job.data[0].observables[0].name, "centre_of_mass_angle_deg");
  EXPECT_DOUBLE_EQ(job.data[0].observables[0].value, 27.0);
  EXPECT_EQ(job.data[0].observables[1].name, "dynamic_angle_deg");
  EXPECT_NE(job.fingerprint, all_four);
}

// The same observable typed in the job and measured from the frames is refused, naming the
// table's file and line.
TEST_F(CalibrationJob, ATypedObservableTheFramesAlsoGiveIsAmbiguous) {
  const FramesHook hook(true);
  const std::string text = "[experiments.a]\nframes = \"frames\"\nrpm = 15\nparticles = 600\n"
                           "[experiments.a.observables.dynamic_angle_deg]\nvalue = 30.0\nstd = 0.5\n";  // line 5
  try {
    LoadJob(Write(text));
    FAIL() << "a typed duplicate of a measured observable was accepted";
  } catch (const config::ConfigError& e) {
    ASSERT_EQ(e.problems().size(), 1u) << e.what();
    EXPECT_EQ(e.problems()[0].key, "experiments.a.observables.dynamic_angle_deg");
    EXPECT_EQ(e.problems()[0].where.line, 5);
    EXPECT_NE(std::string(e.what()).find("job.toml:5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("ambiguous"), std::string::npos) << e.what();
  }
  // Listed explicitly it is as ambiguous; an unknown or unmeasured name in the list is named.
  std::string listed = text;
  listed.insert(listed.find("[experiments.a.observables"), "observables_from_frames = [\"dynamic_angle_deg\"]\n");
  EXPECT_THROW(LoadJob(Write(listed)), config::ConfigError);
  std::string unknown = "[experiments.a]\nframes = \"frames\"\nrpm = 15\nparticles = 600\n"
                        "observables_from_frames = [\"angle_of_repose\"]\n";
  try {
    LoadJob(Write(unknown));
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.problems()[0].key, "experiments.a.observables_from_frames");
    EXPECT_EQ(e.problems()[0].where.line, 5);
    EXPECT_NE(std::string(e.what()).find("area_in_flight"), std::string::npos) << e.what();
  }
}

TEST_F(CalibrationJob, ObservablesFromFramesNeedAFlowRecording) {
  const std::string text = "[experiments.a]\nframes = \"frames\"\nrpm = 15\nparticles = 600\n"
                           "observables_from_frames = [\"dynamic_angle_deg\"]\n";
  {
    const FramesHook hook(false);
    try {
      LoadJob(Write(text));
      FAIL();
    } catch (const config::ConfigError& e) {
      EXPECT_EQ(e.problems()[0].key, "experiments.a.observables_from_frames");
      EXPECT_NE(std::string(e.what()).find("no flow recording"), std::string::npos) << e.what();
    }
  }
  std::string csv = kGoodJob;
  csv.insert(csv.find("[experiments.rpm15_n600.observables"), "observables_from_frames = [\"dynamic_angle_deg\"]\n");
  EXPECT_THROW(LoadJob(Write(csv)), config::ConfigError);
}

}  // namespace
}  // namespace drumlab::calibration
