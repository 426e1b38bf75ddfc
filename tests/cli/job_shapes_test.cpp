// Every job shape docs/calibration.md documents, and every name the job grammar accepts (its
// algorithms, λ modes, contact pairs, fitted coefficients, diagnosis candidates), runs end to end
// through `drumlab reproduce`, each in a test of its own (issue 27 item 2), on a tiny dataset.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/core/curves.h"
#include "drumlab/core/files.h"
#include "drumlab/thermography/experiment_frames.h"
#include "drumlab/thermography/synth.h"
#include "run_drumlab.h"
#include "tiny_dataset.h"

namespace {

namespace fs = std::filesystem;
using drumlab::testing::kTinyExperiment;

struct JobShape {
  std::string name;
  std::string job;  // after the name and the drum config
  bool two_conditions = false;
  enum class Frames { kNone, kCurve, kCurveAndFlow } frames = Frames::kNone;  // DIR/frames, see WriteFrameFolder
};

// gtest prints a parameter in the test's name: the shape's name, not its bytes.
void PrintTo(const JobShape& shape, std::ostream* os) { *os << shape.name; }

// A fit of `parameters` (TOML tables) by `algorithm`, with a budget a tiny drum runs in seconds.
std::string Fit(const std::string& parameters, const std::string& algorithm = "SBPLX") {
  return parameters + "[algorithm]\nname = \"" + algorithm + "\"\nscreen_points = 2\nlocal_starts = 1\n" +
         "max_evaluations = 6\nthreads = 2\n";
}
const std::string kFriction = "[parameters.dynamic_friction]\nlower = 0.3\nupper = 0.6\n";
const std::string kTwo = kFriction + "[parameters.restitution]\nlower = 0.5\nupper = 0.8\n";
const std::string kBoth = std::string(kTinyExperiment) +
                          "[experiments.rpm45_n30]\ncurves = \"curves.csv\"\nrpm = 45\nparticles = 30\n";

// DIR/frames: the tiny dataset's condition rpm15_n30 as `drumlab synth experiment` writes it
// (recording.toml and one SEQ recording per repeat, 160 x 120 px), its mean rise rendered as two
// repeats 0.05 K either side; with `flow`, a flow recording of 8 frames at 30 Hz too.
void WriteFrameFolder(const fs::path& dir, bool flow) {
  using drumlab::thermography::ConditionScene;
  drumlab::ExperimentCurve curve;
  for (const drumlab::ExperimentCurve& c : drumlab::ReadCurvesCsv(dir / "curves.csv"))
    if (c.condition == "rpm15_n30") curve = c;
  ASSERT_EQ(curve.condition, "rpm15_n30");
  curve.repeats_K.assign(2, curve.temperature_rise_K);
  for (std::size_t k = 0; k < curve.time_s.size(); ++k) {
    curve.repeats_K[0][k] -= 0.05;
    curve.repeats_K[1][k] += 0.05;
  }
  curve.AggregateRepeats(1);
  const drumlab::thermography::SceneOptions scene = ConditionScene(160, curve.particles, 300.0, 296.0, 7);
  drumlab::thermography::WriteConditionRecordings(curve, scene, "seq", dir / "frames");
  if (!flow) return;
  // The model draws its 30 grains through the flow recording's view and scales its rise by the
  // share of the curves' ROI they cover: the ROI goes where they lie, at the bottom of the drum.
  std::string manifest = drumlab::ReadFile(dir / "frames" / "recording.toml");
  const std::size_t at = manifest.find("roi = \"");
  ASSERT_NE(at, std::string::npos);
  manifest.replace(at, manifest.find('\n', at) - at, "roi = \"72,103,16,6\"");
  std::ofstream(dir / "frames" / "recording.toml") << manifest;
  std::vector<double> times;
  for (int k = 0; k < 8; ++k) times.push_back(curve.time_s.back() + k / 30.0);
  drumlab::thermography::RenderRecording(scene, times, [](double) { return 301.0; }, "seq", dir / "frames" / "flow");
  std::ofstream(dir / "frames" / "recording.toml", std::ios::app)
      << "flow = \"flow\"\nflow_frame_rate_hz = 30\nflow_frames = 8\n";
}

std::vector<JobShape> Shapes() {
  std::vector<JobShape> s = {
      {"LambdaAloneShared", std::string(kTinyExperiment) + "[lambda]\nmode = \"shared\"\n"},
      {"LambdaPerCondition", kBoth + "[lambda]\nmode = \"per_condition\"\n", true},
      {"LambdaFixed", std::string(kTinyExperiment) + "[lambda]\nmode = \"fixed\"\nvalue = 0.3\n"},
      {"ConditionNamedInsideTheCsv", "[experiments.first]\ncurves = \"curves.csv\"\ncondition = \"rpm15_n30\"\n"},
      {"RpmAndParticlesFromTheCsv", "[experiments.rpm15_n30]\ncurves = \"curves.csv\"\nrpm = 0\n"},
      {"FrameFolder", "[experiments.rpm15_n30]\nframes = \"frames\"\n", false, JobShape::Frames::kCurve},
      {"FrameFolderWithFlowRecording",
       "[experiments.rpm15_n30]\nframes = \"frames\"\nobservables_from_frames = [\"dynamic_angle_deg\"]\n" +
           Fit(kFriction),
       false,
       JobShape::Frames::kCurveAndFlow},
      {"DottedExperimentName", "[experiments.\"run.1\"]\ncurves = \"curves.csv\"\ncondition = \"rpm15_n30\"\n"},
      {"HandTypedObservables",
       std::string(kTinyExperiment) + "[experiments.rpm15_n30.observables.dynamic_angle_deg]\nvalue = 30.0\nstd = 2.0\n" +
           "[experiments.rpm15_n30.observables.fraction_in_flight]\nvalue = 0.2\nstd = 0.05\n" + Fit(kFriction)},
      {"TargetsAndUncertaintyTables",
       std::string(kTinyExperiment) + "[targets]\nstd_floor_K = 0.05\nstandard_error = false\n" +
           "reference_noise_share = 0.2\n[uncertainty]\nenabled = false\n" + Fit(kFriction)},
      {"DiagnosisTable", std::string(kTinyExperiment) +
                             "[diagnosis]\ncandidates = [\"convection\", \"radiation\"]\npairs = false\n"
                             "max_evaluations_per_fit = 50\nemissivity = 0.4\n"},
      {"Emulator", std::string(kTinyExperiment) + Fit(kFriction) +
                       "[emulator]\nenabled = true\ndesign_points = 6\nmax_refinements = 0\nsteps = 100\nburn_in = 20\n"},
  };
  for (const char* algorithm : {"BOBYQA", "SBPLX", "COBYLA", "NELDERMEAD", "DIRECT-L", "CRS2", "MLSL"}) {
    s.push_back({algorithm, std::string(kTinyExperiment) + Fit(kTwo, algorithm)});
  }
  for (const char* pair : {"both", "particle_particle", "particle_wall"}) {
    for (const char* coefficient : {"static_friction", "dynamic_friction", "restitution", "rolling_friction"}) {
      const std::string name = std::string(coefficient) + "_" + pair;
      s.push_back({name,
                   std::string(kTinyExperiment) + Fit(std::string("[parameters.") + coefficient + "]\nlower = " +
                                                      (std::string(coefficient) == "rolling_friction" ? "0.01\nupper = 0.1"
                                                       : std::string(coefficient) == "static_friction" ? "0.6\nupper = 0.9"
                                                                                                      : "0.3\nupper = 0.7") +
                                                      "\npair = \"" + pair + "\"\n")});
    }
  }
  for (const char* candidate : {"convection", "wall_heating", "radiation", "ambient_drift", "camera_gain"}) {
    s.push_back({std::string("Candidate_") + candidate,
                 std::string(kTinyExperiment) + "[diagnosis]\ncandidates = [\"" + candidate + "\"]\npairs = false\n"});
  }
  return s;
}

class JobShapes : public ::testing::TestWithParam<JobShape> {};

TEST_P(JobShapes, RunsEndToEndThroughReproduce) {
  const JobShape& shape = GetParam();
  const fs::path base = fs::temp_directory_path() / ("drumlab_job_shape_" + std::to_string(::getpid()) + "_" + shape.name);
  const fs::path data = drumlab::testing::TinyDataset(base / "data", shape.job, shape.two_conditions);
  if (shape.frames != JobShape::Frames::kNone) WriteFrameFolder(data, shape.frames == JobShape::Frames::kCurveAndFlow);
  std::string output;
  const int rc = drumlab::testing::RunShell(std::string(DRUMLAB_BINARY_DIR) + "/drumlab reproduce --data " +
                                                data.string() + " --out " + (base / "out").string(),
                                            &output);
  ASSERT_EQ(rc, 0) << shape.job << "\n" << output;
  for (const char* file : {"summary.json", "calibration/summary.json", "diagnosis/diagnosis.json", "report/index.html"}) {
    EXPECT_TRUE(fs::exists(base / "out" / file)) << file << "\n" << output;
  }
  if (shape.frames != JobShape::Frames::kNone) {
    // The curve is the frames' (two repeats), not the CSV's (three), and the flow recording's
    // dynamic angle is a target of the fit.
    const std::vector<drumlab::ExperimentCurve> curves = drumlab::ReadCurvesCsv(base / "out" / "curves.csv");
    ASSERT_EQ(curves.size(), 1u);
    EXPECT_EQ(curves[0].repeats, 2);
    std::ifstream in(base / "out" / "calibration" / "summary.json");
    const double chi2_observables = nlohmann::json::parse(in).at("chi2_observables").get<double>();
    if (shape.frames == JobShape::Frames::kCurveAndFlow) {
      EXPECT_GT(chi2_observables, 0.0);
    } else {
      EXPECT_EQ(chi2_observables, 0.0);
    }
  }
  fs::remove_all(base);
}

INSTANTIATE_TEST_SUITE_P(Documented, JobShapes, ::testing::ValuesIn(Shapes()),
                         [](const ::testing::TestParamInfo<JobShape>& info) {
                           std::string n = info.param.name;
                           for (char& c : n) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return n;
                         });

}  // namespace
