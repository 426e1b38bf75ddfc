// The camera sees the bed the DEM made (issue 25 item 1): a stored window's bed frames rendered
// through the camera geometry, and the synthetic experiment's recordings made from them.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "drumlab/calibration/bed_render.h"
#include "drumlab/calibration/emulator_calibration.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/calibration/synth.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/progress.h"
#include "drumlab/thermography/experiment_frames.h"
#include "drumlab/thermography/flow.h"
#include "drumlab/thermography/readers.h"

namespace drumlab::calibration {
namespace {

namespace fs = std::filesystem;

// 60 grains in a drum 8 cm across (13 % of its volume), 0.2 s of window after 0.1 s of rotation.
solver::SimulationConfig TinyDrum() {
  solver::SimulationConfig c;
  c.drum.inner_diameter_m = 0.08;
  c.drum.rpm = 30.0;
  c.particles.count = 60;
  c.run.threads = 1;
  c.run.time_step_s = 2e-5;
  c.run.settle_max_s = 0.15;
  c.run.log_every_steps = 1000000;
  c.thermal.mode = "replay";
  c.thermal.lambda = 0.5;
  c.thermal.window_start_s = 0.1;
  c.thermal.window_length_s = 0.2;
  c.thermal.sample_interval_s = 0.002;
  c.thermal.replay_step_s = 0.02;
  c.thermal.output_interval_s = 5.0;
  return c;
}

Condition TinyCondition() { return Condition{"rpm30_n60", 30.0, 60, {0.0, 30.0, 60.0}}; }

// One DEM run for the whole file: the source and model live as long as the test binary.
struct Tiny {
  fs::path store = fs::temp_directory_path() / ("drumlab_bed_render_" + std::to_string(::getpid()));
  solver::SimulationConfig base = TinyDrum();
  DemMechanicsSource source{store, 1, base};
  SolverForwardModel model{base, &source, "replay"};
  std::shared_ptr<const solver::ThermalWindow> window;
  Tiny() {
    Progress::SetQuiet(true);
    window = model.Mechanics({}, TinyCondition(), 0)->window;
  }
  ~Tiny() { fs::remove_all(store); }
};

Tiny& Shared() {
  static Tiny tiny;
  return tiny;
}

thermography::SceneOptions QuietScene() {
  thermography::SceneOptions s = thermography::ConditionScene(160, 60, 293.15, 293.15, 1);
  s.netd_K = 0.0;
  return s;
}

// The bed pixels a window's frame should give: pixel centres inside a particle's disc (its
// position in the cross-section, x right and y up, scaled to the drum circle) and the drum.
std::vector<std::uint8_t> ExpectedMask(const solver::ThermalWindow& w, std::size_t frame,
                                       const thermography::SceneOptions& s, double drum_radius_m) {
  const double k = s.drum.radius_px / drum_radius_m;
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(s.width) * s.height, 0);
  const std::span<const float> xy = w.bed.Positions(frame);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const double px = x + 0.5, py = y + 0.5;
      if (std::hypot(px - s.drum.center_x_px, py - s.drum.center_y_px) >= s.drum.radius_px) continue;
      for (std::size_t i = 0; i < w.particles(); ++i) {
        const double dx = px - (s.drum.center_x_px + k * xy[2 * i]), dy = py - (s.drum.center_y_px - k * xy[2 * i + 1]);
        const double r = k * w.geometry.radius_m[i];
        if (dx * dx + dy * dy <= r * r) mask[static_cast<std::size_t>(y) * s.width + x] = 1;
      }
    }
  return mask;
}

// The top of the bed in each image column (the free surface as the camera sees it), -1 where
// the column holds no bed.
std::vector<int> FreeSurface(const std::vector<std::uint8_t>& mask, int width, int height) {
  std::vector<int> top(static_cast<std::size_t>(width), -1);
  for (int x = 0; x < width; ++x)
    for (int y = 0; y < height && top[x] < 0; ++y)
      if (mask[static_cast<std::size_t>(y) * width + x]) top[x] = y;
  return top;
}

TEST(BedRender, ARenderedFrameShowsTheWindowsParticlesWhereTheDemPutThem) {
  const solver::ThermalWindow& w = *Shared().window;
  ASSERT_EQ(w.bed.frames(), 6u);  // 0.2 s at 30 Hz
  const thermography::SceneOptions scene = QuietScene();
  std::vector<double> t(w.particles());
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = 300.0 + 0.01 * static_cast<double>(i);
  const double drum_radius_m = 0.04;
  for (std::size_t frame : {std::size_t{0}, std::size_t{5}}) {
    const thermography::SceneOptions s = BedScene(scene, w, frame, t, drum_radius_m);
    ASSERT_EQ(s.particles.size(), w.particles());
    const thermography::RenderedFrame r = thermography::RenderFrame(s, 0.0, 0.0);
    const std::vector<std::uint8_t> expected = ExpectedMask(w, frame, scene, drum_radius_m);
    EXPECT_EQ(r.bed_mask, expected) << frame;
    std::size_t bed = 0;
    for (std::size_t p = 0; p < expected.size(); ++p) {
      bed += expected[p];
      // Each bed pixel at one particle's own temperature.
      if (expected[p]) {
        EXPECT_TRUE(r.true_object_K[p] >= 300.0f && r.true_object_K[p] <= 300.6f) << p;
      }
    }
    EXPECT_GT(bed, 1000u) << frame;  // 60 discs of 4 px radius
  }
  // The bed moves: the free surface the camera sees differs a sixth of a second later.
  const auto mask0 = thermography::RenderFrame(BedScene(scene, w, 0, t, drum_radius_m), 0.0, 0.0).bed_mask;
  const auto mask5 = thermography::RenderFrame(BedScene(scene, w, 5, t, drum_radius_m), 0.0, 0.0).bed_mask;
  EXPECT_NE(FreeSurface(mask0, scene.width, scene.height), FreeSurface(mask5, scene.width, scene.height));
  EXPECT_THROW(ProjectBedFrame(w, 6, t, drum_radius_m, scene), UsageError);
  EXPECT_THROW(ProjectBedFrame(w, 0, std::vector<double>(3, 300.0), drum_radius_m, scene), UsageError);
}

TEST(BedRender, ReplayGivesEachParticleItsOwnRiseWithTheCurvesMean) {
  Tiny& tiny = Shared();
  const solver::ThermalWindow& w = *tiny.window;
  const std::vector<double> times = {0.0, 30.0, 60.0};
  const auto rises = ReplayParticleRises(w, tiny.base.thermal, {}, 0.5, times);
  ASSERT_EQ(rises.size(), 3u);
  const solver::ThermalCurve curve = solver::IntegrateReplay(w, tiny.base.thermal, {}, 60.0);
  for (std::size_t k = 0; k < times.size(); ++k) {
    ASSERT_EQ(rises[k].size(), w.particles());
    double mean = 0.0, lo = 1e9, hi = -1e9;
    for (double v : rises[k]) {
      mean += v / static_cast<double>(w.particles());
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    std::size_t row = 0;
    while (curve.time_s[row] < times[k] - 1e-9) ++row;
    EXPECT_NEAR(mean, curve.MeanRise(row, 0.5), 1e-9 * (1.0 + std::abs(mean))) << k;
    if (k > 0) {
      EXPECT_GT(hi - lo, 0.0) << "particles differ at " << times[k] << " s";
    }
  }
}

// The tiny drum's synthetic experiment: `repeats` repeats read at 0, 30 and 60 s, no noise, SEQ frames.
SynthSpec TinySpec(int repeats) {
  SynthSpec spec;
  spec.rpm = {30.0};
  spec.particles = {60.0};
  spec.times_s = {0.0, 30.0, 60.0};
  spec.repeats = repeats;
  spec.noise_K = 0.0;
  spec.repeat_gain_spread = 0.0;
  spec.frames = true;
  spec.frames_format = "seq";
  return spec;
}

// Its recordings in tiny.store / `folder`, each repeat reading `repeats_K`: a minute heats 60
// grains by a millikelvin, readings of a kelvin show what the ROI reads.
std::vector<ExperimentCurve> WriteTinyRecordings(Tiny& tiny, const SynthSpec& spec,
                                                 std::vector<std::vector<double>> repeats_K, const char* folder) {
  std::vector<ExperimentCurve> curves = SynthesizeCurves(spec, tiny.model, {}, {}, 0.5, nullptr);
  curves[0].repeats_K = std::move(repeats_K);
  curves[0].AggregateRepeats(1);
  WriteSynthRecordings(spec, curves, tiny.model, tiny.base, "replay", tiny.store / folder);
  return curves;
}

TEST(BedRender, TheSyntheticExperimentRendersTheDemBedAndItsFlowRecording) {
  Tiny& tiny = Shared();
  const SynthSpec spec = TinySpec(2);
  const std::vector<ExperimentCurve> curves = WriteTinyRecordings(tiny, spec, {{0.0, 1.0, 2.0}, {0.0, 1.1, 2.2}}, "frames");
  const fs::path dir = tiny.store / "frames";
  const fs::path folder = dir / "rpm30_n60";
  const auto flow = thermography::ConditionFlowRecording(folder);
  ASSERT_TRUE(flow.has_value());
  EXPECT_EQ(flow->dir, folder / "flow");
  EXPECT_EQ(flow->frame_rate_hz, 30.0);
  EXPECT_EQ(flow->frames, 6);
  EXPECT_EQ(flow->format, "seq");
  EXPECT_TRUE(fs::exists(flow->dir / "recording.seq"));
  EXPECT_EQ(thermography::Recording::Open({flow->dir}).size(), 6u);
  // The readings come back through the import, on the ROI the manifest names (mostly bed).
  const ExperimentCurve back = thermography::ImportConditionRecordings(folder, "", 0, 0);
  ASSERT_EQ(back.time_s, spec.times_s);
  EXPECT_EQ(back.repeats, 2);
  // Between the discs the ROI sees the back wall (at the start temperature), at most 20 % of it.
  for (std::size_t k = 1; k < 3; ++k) {
    const double truth = curves[0].temperature_rise_K[k];
    EXPECT_GT(back.temperature_rise_K[k], 0.8 * truth - 0.01) << k;
    EXPECT_LT(back.temperature_rise_K[k], truth + 0.01) << k;
  }
  // A manifest written before flow recordings names none.
  const fs::path old = tiny.store / "old_manifest";
  fs::create_directories(old);
  std::ofstream(old / "recording.toml") << "condition = \"rpm15_n600\"\nrpm = 15\nparticles = 600\nroi = \"86,78,20,20\"\n"
                                           "drum = \"80,60,50.4\"\nevery_s = 300\nend_s = 1800\nformat = \"csq\"\n"
                                           "repeats = 5\n";
  EXPECT_FALSE(thermography::ConditionFlowRecording(old).has_value());
}


// One code path (issue 25 item 2): the model measures its own window through the camera's view
// with the same bed analysis as the recording's frames, so on frames rendered from that window
// the measured and the modelled observables agree within their errors. Without the camera's view
// the model gives the solver's particle-based observables, which have no area in flight.
TEST(BedRender, TheModelMeasuresItsWindowThroughTheCamerasViewAsTheFramesAre) {
  Tiny& tiny = Shared();
  // A bed warmer than the back wall, as a heated one is.
  WriteTinyRecordings(tiny, TinySpec(1), {{0.0, 1.0, 2.0}}, "frames_observed");
  const fs::path dir = tiny.store / "frames_observed";
  const fs::path folder = dir / "rpm30_n60";
  const auto flow = thermography::ConditionFlowRecording(folder);
  ASSERT_TRUE(flow.has_value());
  const thermography::FlowSummary measured = *thermography::ImportConditionFlow(folder);
  Condition seen = TinyCondition();
  seen.camera = CameraView{flow->drum.center_x_px, flow->drum.center_y_px, flow->drum.radius_px, false};
  const ConditionResponse model = tiny.model.Evaluate({}, seen, {});
  int compared = 0;
  for (const auto& [name, stat] : measured.observables) {
    if (!std::isfinite(stat.mean) || !std::isfinite(stat.standard_error)) continue;
    ASSERT_TRUE(model.observables.count(name)) << name;
    const double sigma = std::hypot(stat.standard_error, model.observable_std.at(name));
    EXPECT_LE(std::abs(stat.mean - model.observables.at(name)), 2.0 * sigma + 1e-9)
        << name << ": frames " << stat.mean << " ± " << stat.standard_error << ", model " << model.observables.at(name)
        << " ± " << model.observable_std.at(name);
    ++compared;
  }
  EXPECT_GE(compared, 3);
  const ConditionResponse particles = tiny.model.Evaluate({}, TinyCondition(), {});
  EXPECT_EQ(particles.observables.count("area_in_flight"), 0u);
}

// The curves' ROI through the same code path (issue 25 item 5): between the discs and above the
// free surface the recording's ROI sees the back wall, which does not heat, so its rise is a share
// of the bed's. The model draws its own bed through the manifest's ROI and scales its rise by that
// share; the imported rise then agrees with the model's, where the bed's own rise does not.
TEST(BedRender, TheModelsRiseIsItsBedsThroughTheRecordingsRoi) {
  Tiny& tiny = Shared();
  WriteTinyRecordings(tiny, TinySpec(1), {{0.0, 1.0, 2.0}}, "frames_roi");
  const fs::path folder = tiny.store / "frames_roi" / "rpm30_n60";
  const auto flow = thermography::ConditionFlowRecording(folder);
  ASSERT_TRUE(flow.has_value());
  const ExperimentCurve imported = thermography::ImportConditionRecordings(folder, "", 0, 0);
  Condition seen = TinyCondition();
  seen.camera = CameraView{flow->drum.center_x_px, flow->drum.center_y_px, flow->drum.radius_px, false, false,
                           flow->curve_roi};
  const ConditionResponse through_roi = tiny.model.Evaluate({}, seen, {});
  const ConditionResponse bed = tiny.model.Evaluate({}, TinyCondition(), {});
  EXPECT_EQ(bed.roi_share, 1.0);
  EXPECT_TRUE(through_roi.observables.count("area_in_flight") == 0) << "flow observables were not asked for";
  const double share = through_roi.roi_share;
  for (std::size_t k = 0; k < through_roi.unit_K.size(); ++k)
    EXPECT_NEAR(through_roi.unit_K[k], share * bed.unit_K[k], 1e-12 * (1.0 + bed.unit_K[k])) << k;
  for (std::size_t k = 1; k < 3; ++k) {
    const double truth = static_cast<double>(k);  // the bed's rise the recordings were rendered at
    const double seen_share = imported.temperature_rise_K[k] / truth;
    // Each reading shows one bed frame, the model's share is the mean over its window's six.
    EXPECT_NEAR(seen_share, share, 0.03) << "reading " << k;
    EXPECT_LT(seen_share, 0.9) << "the tiny ROI should see the back wall, or this test shows nothing";
  }
  fs::remove_all(tiny.store / "frames_roi");
}

// An emulator's design is the bed's rise, so that one design serves any ROI of the camera's view;
// its curves carry the ROI's share at the reference point, from the reference window drawn
// through the condition's ROI.
TEST(BedRender, AnEmulatorsDesignIsTheBedsRiseAndItsCurvesCarryTheRoisShare) {
  Tiny& tiny = Shared();
  WriteTinyRecordings(tiny, TinySpec(1), {{0.0, 1.0, 2.0}}, "frames_emulated");
  const auto flow = thermography::ConditionFlowRecording(tiny.store / "frames_emulated" / "rpm30_n60");
  ASSERT_TRUE(flow.has_value());
  ConditionData data;
  data.condition = TinyCondition();
  data.condition.camera = CameraView{flow->drum.center_x_px, flow->drum.center_y_px, flow->drum.radius_px, false,
                                     false, flow->curve_roi};
  const std::vector<FittedParameter> parameters = {
      FittedParameter{"dynamic_friction", {"contact.particle_particle.dynamic_friction"}, 0.3, 0.6, 0.5}};
  EmulatorOptions o;
  o.design_points = 4;
  o.threads = 1;
  o.store = tiny.store / "emulated";
  std::vector<ConditionDesign> designs;
  EvaluateDesign(o, {data}, parameters, &tiny.model, {}, DesignPoints(o, parameters, 0, {}), &designs);
  ASSERT_EQ(designs.size(), 1u);
  ASSERT_EQ(designs[0].responses.size(), 4u);
  for (const ConditionResponse& r : designs[0].responses) EXPECT_EQ(r.roi_share, 1.0);
  EmulatedModel emulated(&tiny.model, parameters, designs, {}, 1);
  const std::size_t ref = ReferencePoint(parameters, designs[0].x);
  const MechanicalParameters theta = ThetaOf(parameters, designs[0].x[ref]);
  const ConditionResponse direct = tiny.model.Evaluate(theta, data.condition, {});
  const ConditionResponse r = emulated.Evaluate(theta, data.condition, {});
  EXPECT_LT(direct.roi_share, 0.9);
  EXPECT_EQ(r.roi_share, direct.roi_share);
  // The direct curve is the design's bed rise times the share; the emulated one the emulated bed
  // rise times the same share.
  const double bed = designs[0].responses[ref].unit_K.back();
  EXPECT_NEAR(direct.unit_K.back(), direct.roi_share * bed, 1e-12 * bed);
  const double emulated_bed = std::exp(emulated.Predict(data.condition.name, designs[0].x[ref]).at("log_unit_rise").mean);
  EXPECT_NEAR(r.unit_K.back(), direct.roi_share * emulated_bed, 1e-9 * emulated_bed);
  fs::remove_all(tiny.store / "frames_emulated");
}

}  // namespace
}  // namespace drumlab::calibration
