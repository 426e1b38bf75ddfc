// Flow observables from the bed analysis: the camera's frames (mesh, NETD, emissivity, reflected
// temperature) and the model path (the same particles drawn through the same geometry, analysed
// by the same AnalyseBed) agree within their σ, while both differ from the particles' own
// geometry (the camera's bias, which cancels); a known tilt is recovered; the rotation sense
// mirrors the signs; flow.csv and flow.json are written by the import.
#include "drumlab/thermography/flow.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <optional>
#include <random>
#include <span>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/thermography/convert.h"
#include "drumlab/thermography/experiment_frames.h"
#include "drumlab/thermography/import.h"
#include "test_data.h"

namespace drumlab::thermography {
namespace {

constexpr double kDrumRadiusM = 0.125;        // the paper's 0.25 m drum
constexpr double kParticleRadiusM = 3.175e-3;  // 6.35 mm spheres
constexpr double kDeg = 180.0 / std::numbers::pi;

// One DEM-like frame: about `count` discs on a jittered hexagonal lattice filling the circular
// segment under a free surface tilted by `tilt_deg` (rising to the right, x right, y up), plus
// single particles and touching triples in flight above the surface's upper half.
struct ParticleFrame {
  std::vector<double> x_m, y_m, radius_m, temperature_K;
  int in_flight = 0;
};

ParticleFrame MakeBed(double tilt_deg, int count, int singles, int triples, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double r = kParticleRadiusM, d = 2 * r, row = d * std::sqrt(3.0) / 2;
  const double th = tilt_deg / kDeg;
  const double ux = -std::sin(th), uy = std::cos(th);  // upward normal of the surface
  const double ox = unit(rng) * d, oy = unit(rng) * row;
  struct P {
    double x, y, u;
  };
  std::vector<P> lattice;
  for (int j = -50; j <= 50; ++j)
    for (int i = -50; i <= 50; ++i) {
      const double x = ox + i * d + (j % 2 ? r : 0.0) + 0.03 * r * gauss(rng);
      const double y = oy + j * row + 0.03 * r * gauss(rng);
      if (std::hypot(x, y) <= kDrumRadiusM - r) lattice.push_back({x, y, x * ux + y * uy});
    }
  std::sort(lattice.begin(), lattice.end(), [](const P& a, const P& b) { return a.u < b.u; });
  ParticleFrame f;
  auto add = [&](double x, double y) {
    f.x_m.push_back(x);
    f.y_m.push_back(y);
    f.radius_m.push_back(r);
    f.temperature_K.push_back(303.0 + 0.3 * gauss(rng));
  };
  for (int k = 0; k < count; ++k) add(lattice[k].x, lattice[k].y);
  const double top = lattice[count - 1].u;
  // In flight: 2.5-5 diameters above the surface, along its upper half.
  auto place = [&](double lift) {
    for (;;) {
      const double t = (0.05 + 0.5 * unit(rng)) * kDrumRadiusM, u = top + lift * d;
      const double x = t * std::cos(th) + u * ux, y = t * std::sin(th) + u * uy;
      if (std::hypot(x, y) < kDrumRadiusM - 4 * r) return std::pair{x, y};
    }
  };
  for (int k = 0; k < singles; ++k) {
    const auto [x, y] = place(2.5 + 2.5 * unit(rng));
    add(x, y);
  }
  for (int k = 0; k < triples; ++k) {
    const auto [x, y] = place(3.0 + 2.0 * unit(rng));
    const double a = unit(rng) * 2 * std::numbers::pi;
    for (int m = 0; m < 3; ++m) {
      const double b = a + m * 2 * std::numbers::pi / 3;
      add(x + d / std::sqrt(3.0) * std::cos(b), y + d / std::sqrt(3.0) * std::sin(b));
    }
  }
  f.in_flight = singles + 3 * triples;
  return f;
}

// A 320-px camera on the drum: front mesh pattern, NETD, the particles' emissivity, a reflected
// temperature above ambient. (A local reflection on the mesh would bias the surface where it
// falls, on the camera's side only: docs/thermography.md.)
SceneOptions Camera() {
  SceneOptions s = ConditionScene(320, 600, 293.15, 293.15, 5);
  s.mesh_pattern = true;
  s.scene.window_transmission = 0.85;
  s.scene.window_K = 294.0;
  s.scene.reflected_K = 296.0;
  s.netd_K = 0.03;
  return s;
}

BedOptions Analysis() {
  BedOptions o;
  o.smoothing_sigma_px = 2.0;  // against the mesh's moiré at this pitch
  o.min_contrast_K = 1.0;      // the bed is ~14 K above the wall; the moiré's beat stays below 1 K
  return o;
}

// What the camera sees of one frame, analysed.
BedAnalysis Measure(const ParticleFrame& p, const SceneOptions& camera, const BedOptions& options,
                    std::uint64_t frame) {
  SceneOptions s = camera;
  s.particles = ProjectParticles(p.x_m, p.y_m, p.radius_m, p.temperature_K, kDrumRadiusM, camera);
  const RenderedFrame r = RenderFrame(s, 0.0, 0.0, frame);
  TemperatureConverter conv;
  std::vector<float> kelvin;
  conv.Convert(r.frame, &kelvin);
  return AnalyseBed(kelvin, s.width, s.height, s.drum, options);
}

struct Series {
  std::vector<ParticleFrame> frames;
  std::vector<double> tilt_deg;
};

// 24 frames: the surface wanders by ~1° about 30°, the flight changes from frame to frame.
Series MakeSeries(double mean_tilt_deg, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> wander(0.0, 1.0);
  std::uniform_int_distribution<int> singles(2, 8), triples(1, 3);
  Series s;
  for (int k = 0; k < 24; ++k) {
    s.tilt_deg.push_back(mean_tilt_deg + wander(rng));
    s.frames.push_back(MakeBed(s.tilt_deg.back(), 600, singles(rng), triples(rng), rng));
  }
  return s;
}

double Mean(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x / v.size();
  return m;
}

struct Both {
  FlowSummary measured, model;
};

Both SummariseBoth(const Series& series, const SceneOptions& camera, const BedOptions& options) {
  std::vector<BedFlow> measured, model;
  for (std::size_t k = 0; k < series.frames.size(); ++k) {
    const ParticleFrame& p = series.frames[k];
    measured.push_back(FlowOf(Measure(p, camera, options, k)));
    model.push_back(FlowOf(AnalyseParticleBed(p.x_m, p.y_m, p.radius_m, kDrumRadiusM, camera, options)));
  }
  return {SummariseFlow(measured, options.rotation), SummariseFlow(model, options.rotation)};
}

class FlowObservables : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    series_ = new Series(MakeSeries(30.0, 11));
    both_ = new Both(SummariseBoth(*series_, Camera(), Analysis()));
  }
  static void TearDownTestSuite() {
    delete both_;
    delete series_;
  }
  static Series* series_;
  static Both* both_;
};
Series* FlowObservables::series_ = nullptr;
Both* FlowObservables::both_ = nullptr;

// The test of the model path: every observable of the camera's frames equals the model's within
// their combined σ (blocked errors of the two series). Breaking the model path — skipping the
// projection, another threshold or low-pass, the bed mask instead of the analysis — fails it.
TEST_F(FlowObservables, CameraFramesAndTheModelPathAgreeWithinSigma) {
  const Both& b = *both_;
  ASSERT_EQ(b.measured.frames_used, 24u);
  ASSERT_EQ(b.model.frames_used, 24u);
  for (const BedFlowField& field : BedFlowFields()) {
    const FlowStatistic& m = b.measured.observables.at(field.name);
    const FlowStatistic& s = b.model.observables.at(field.name);
    const double sigma = std::hypot(m.standard_error, s.standard_error);
    ASSERT_GT(sigma, 0.0) << field.name;
    EXPECT_LT(std::abs(m.mean - s.mean), sigma)
        << field.name << ": camera " << m.mean << " ± " << m.standard_error << ", model " << s.mean << " ± "
        << s.standard_error;
  }
}

// The agreement is not that of two exact measurements: the image analysis does see the bed
// otherwise than its particles are (single particles in flight fall below the low-pass and the
// opening; triples are eroded), by many σ. Only the shared code path makes that bias cancel.
TEST_F(FlowObservables, TheImageSeesTheBedOtherwiseThanItsParticlesAre) {
  std::vector<double> share;
  for (const ParticleFrame& p : series_->frames) share.push_back(p.in_flight / static_cast<double>(p.x_m.size()));
  const FlowStatistic& model = both_->model.observables.at("area_in_flight");
  EXPECT_GT(model.mean, 0.0);
  EXPECT_GT(std::abs(Mean(share) - model.mean), 5 * model.standard_error)
      << "particles " << Mean(share) << ", image " << model.mean << " ± " << model.standard_error;
}

// The surface's known tilt is recovered by the camera within its error, and the centre of mass
// of a segment lies on the surface's normal through the drum axis.
TEST_F(FlowObservables, AKnownTiltIsRecovered) {
  const FlowStatistic& angle = both_->measured.observables.at("dynamic_angle_deg");
  const double tilt = Mean(series_->tilt_deg);
  EXPECT_LT(std::abs(angle.mean - tilt), 2 * angle.standard_error) << angle.mean << " ± " << angle.standard_error;
  EXPECT_NEAR(angle.frame_std, 1.0, 0.5);  // the surface's wander
  EXPECT_NEAR(both_->measured.observables.at("centre_of_mass_angle_deg").mean, tilt, 1.5);
  EXPECT_NEAR(both_->measured.observables.at("surface_curvature_deg").mean, 0.0, 2.0);  // a flat surface
}

// A clockwise drum is the counter-clockwise one mirrored: with the rotation stated, every
// observable keeps its sign and value.
TEST(FlowObservablesSense, AMirroredBedWithClockwiseRotationGivesTheSameObservables) {
  std::mt19937_64 rng(3);
  ParticleFrame p = MakeBed(28.0, 600, 0, 3, rng);
  const SceneOptions camera = Camera();
  BedOptions ccw = Analysis();
  const BedAnalysis a = AnalyseParticleBed(p.x_m, p.y_m, p.radius_m, kDrumRadiusM, camera, ccw);
  for (double& x : p.x_m) x = -x;
  BedOptions cw = ccw;
  cw.rotation = RotationSense::kClockwise;
  const BedAnalysis b = AnalyseParticleBed(p.x_m, p.y_m, p.radius_m, kDrumRadiusM, camera, cw);
  ASSERT_TRUE(a.found && b.found) << a.reason << b.reason;
  EXPECT_GT(a.flow.dynamic_angle_deg, 25.0);
  EXPECT_LT(b.angle_deg, -25.0);  // the image's own line falls to the right
  for (const BedFlowField& field : BedFlowFields())
    EXPECT_NEAR(a.flow.*field.member, b.flow.*field.member, std::string(field.unit).empty() ? 2e-3 : 0.5)
        << field.name;
  const BedAnalysis wrong = AnalyseParticleBed(p.x_m, p.y_m, p.radius_m, kDrumRadiusM, camera, ccw);
  EXPECT_NEAR(wrong.flow.dynamic_angle_deg, -a.flow.dynamic_angle_deg, 0.5);
  EXPECT_NEAR(wrong.flow.centre_of_mass_angle_deg, -a.flow.centre_of_mass_angle_deg, 0.5);
  EXPECT_EQ(ParseRotationSense("cw"), RotationSense::kClockwise);
  EXPECT_THROW(ParseRotationSense("left"), UsageError);
}

// Frames without a bed are counted by their reason and left out of the statistics; import writes
// flow.csv (one row per frame) and flow.json (the summary) beside roi.csv.
TEST(FlowImport, FlowCsvAndJsonAreWrittenAndFramesWithoutABedAreCounted) {
  const SceneOptions camera = Camera();
  std::mt19937_64 rng(9);
  std::vector<Frame> frames;
  for (int k = 0; k < 6; ++k) {
    const ParticleFrame p = MakeBed(30.0 + k, 600, 2, 2, rng);
    SceneOptions s = camera;
    std::vector<double> x = p.x_m;
    if (k == 4) for (double& v : x) v += 1.0;  // the bed out of the picture: nothing to see
    s.particles = ProjectParticles(x, p.y_m, p.radius_m, p.temperature_K, kDrumRadiusM, camera);
    frames.push_back(RenderFrame(s, k / 30.0, 0.0, k).frame);
  }
  const auto dir = testing::TempDir("flow_import");
  const RecordingFiles files = WriteRecording(camera, frames, SynthFormat("seq"), dir / "in");
  ImportOptions o;
  o.rois = {Roi::Rect(150, 140, 10, 10)};
  o.drum = camera.drum;
  o.bed = Analysis();
  const std::vector<FrameResult> results = ImportFiles(files.files, o);
  ASSERT_EQ(results.size(), 6u);
  WriteFlowCsv(dir / "flow.csv", results);
  WriteFlowJson(dir / "flow.json", results, o.bed.rotation);
  std::ifstream csv(dir / "flow.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line,
            "frame,time_s,found,dynamic_angle_deg,centre_of_mass_angle_deg,surface_curvature_deg,area_in_flight,"
            "reason");
  int rows = 0;
  while (std::getline(csv, line)) {
    const std::size_t found_at = line.find(',', line.find(',') + 1) + 1;
    EXPECT_EQ(line.substr(0, 2), std::to_string(rows) + ",") << line;
    EXPECT_EQ(line[found_at], rows == 4 ? '0' : '1') << line;
    ++rows;
  }
  EXPECT_EQ(rows, 6);
  const nlohmann::json j = nlohmann::json::parse(ReadFile(dir / "flow.json"));
  EXPECT_EQ(j.at("frames"), 6);
  EXPECT_EQ(j.at("frames_used"), 5);
  ASSERT_EQ(j.at("excluded").size(), 1u);
  EXPECT_EQ(j.at("excluded").begin().value(), 1);
  EXPECT_EQ(j.at("rotation"), "ccw");
  // The summary is that of the frames analysed one by one, and reads back unchanged.
  const FlowSummary back = FlowSummary::FromJson(j, "flow.json");
  std::vector<BedFlow> direct;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    TemperatureConverter conv;
    std::vector<float> kelvin;
    conv.Convert(frames[k], &kelvin);
    direct.push_back(FlowOf(AnalyseBed(kelvin, camera.width, camera.height, camera.drum, o.bed)));
  }
  const FlowSummary expected = SummariseFlow(direct, RotationSense::kCounterClockwise);
  for (const BedFlowField& field : BedFlowFields()) {
    EXPECT_DOUBLE_EQ(back.observables.at(field.name).mean, expected.observables.at(field.name).mean) << field.name;
    EXPECT_DOUBLE_EQ(back.observables.at(field.name).standard_error,
                     expected.observables.at(field.name).standard_error)
        << field.name;
    for (std::size_t k = 0; k < frames.size(); ++k) {
      if (k == 4) continue;
      EXPECT_EQ(results[k].bed_flow.*field.member, direct[k].observables.*field.member) << field.name << " " << k;
    }
  }
  EXPECT_FALSE(results[4].bed_found);
  EXPECT_TRUE(std::isnan(results[4].bed_flow.dynamic_angle_deg));
  EXPECT_THROW(FlowSummary::FromJson(nlohmann::json::object(), "flow.json"), InputError);
}

// A condition folder's manifest names its flow recording and the rotation; ImportConditionFlow
// measures it (a clockwise drum's bed, mirrored, keeps positive angles).
TEST(FlowImport, AConditionFolderGivesItsFlowRecordingsObservables) {
  const SceneOptions camera = Camera();
  const auto dir = testing::TempDir("flow_condition");
  ExperimentCurve curve;
  curve.condition = "rpm15_n600";
  curve.rpm = 15;
  curve.particles = 600;
  curve.time_s = {0, 300};
  curve.repeats_K = {{0.0, 1.0}};
  curve.AggregateRepeats(1);
  WriteConditionRecordings(curve, camera, SynthFormat("seq"), dir);
  EXPECT_FALSE(ImportConditionFlow(dir, Analysis()));  // the manifest names none
  std::mt19937_64 rng(21);
  std::vector<Frame> frames;
  for (int k = 0; k < 8; ++k) {
    ParticleFrame p = MakeBed(32.0, 600, 2, 2, rng);
    for (double& x : p.x_m) x = -x;
    SceneOptions s = camera;
    s.particles = ProjectParticles(p.x_m, p.y_m, p.radius_m, p.temperature_K, kDrumRadiusM, camera);
    frames.push_back(RenderFrame(s, k / 30.0, 0.0, k).frame);
  }
  WriteRecording(camera, frames, SynthFormat("seq"), dir / "flow");
  { std::ofstream(dir / "recording.toml", std::ios::app) << "flow = \"flow\"\nflow_frame_rate_hz = 30\nflow_frames = 8\nrotation = \"cw\"\n"; }
  const std::optional<FlowSummary> flow = ImportConditionFlow(dir, Analysis());
  ASSERT_TRUE(flow);
  EXPECT_EQ(flow->frames_used, 8u);
  EXPECT_EQ(flow->rotation, RotationSense::kClockwise);
  EXPECT_NEAR(flow->observables.at("dynamic_angle_deg").mean, 32.0, 1.0);
  EXPECT_GT(flow->observables.at("dynamic_angle_deg").standard_error, 0.0);
  std::string manifest = ReadFile(dir / "recording.toml");
  manifest.replace(manifest.find("flow_frames = 8"), 15, "flow_frames = 9");
  WriteFileAtomically(dir / "recording.toml", manifest);
  try {
    ImportConditionFlow(dir, Analysis());
    FAIL() << "a flow recording shorter than its manifest says was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("flow_frames = 9"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace drumlab::thermography
