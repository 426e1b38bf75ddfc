// Stored windows: recording, replay against direct, the HDF5 form, the lumped reduction.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "drumlab/core/errors.h"
#include "drumlab/h5/h5.h"
#include "drumlab/solver/thermal.h"
#include "thermal_test_util.h"

namespace drumlab::solver {
namespace {

using testing::Contact;
using testing::EmptyFrame;
using testing::PaperGeometry;
using testing::WallContact;

// A pseudo-periodic "flow": contacts appear and vanish, heat pulses move around.
std::vector<ContactFrame> SyntheticCycle(const ThermalGeometry& g, int frames, double interval, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = static_cast<int>(g.radius_m.size());
  std::vector<ContactFrame> out;
  for (int k = 0; k < frames; ++k) {
    ContactFrame f = EmptyFrame(g, (k + 1) * interval, interval);
    for (int i = 0; i < n; ++i) {
      const int j = (i + 1 + k % 3) % n;
      if (u(rng) < 0.7 && i != j) f.contacts.push_back(Contact(std::min(i, j), std::max(i, j), 4e-5 * u(rng)));
      if (u(rng) < 0.5) f.contacts.push_back(WallContact(i, i % 3, 3e-5 * u(rng)));
      f.absorbed_J[HeatIndex(Mechanism::kSliding, Partner::kParticleParticle)][i] = static_cast<float>(2e-5 * u(rng));
      f.absorbed_J[HeatIndex(Mechanism::kViscous, Partner::kParticleWall)][i] = 1e-5 * u(rng);
      f.speed_m_s[i] = static_cast<float>(0.5 * u(rng));
    }
    f.wall_share_J = {1e-5 * u(rng), 0.0, 2e-6};
    out.push_back(std::move(f));
  }
  return out;
}

TEST(ThermalWindow, RecorderMergesContactsAndSumsEnergies) {
  const ThermalGeometry g = PaperGeometry(3);
  WindowRecorder rec(g, 4, 0.01);
  for (int k = 0; k < 9; ++k) {  // two full blocks and one frame that is dropped
    ContactFrame f = EmptyFrame(g, 0.01 * (k + 1), 0.01);
    f.contacts.push_back(Contact(1, 0, 2e-5));  // reversed order: merged with (0, 1)
    if (k % 2 == 0) f.contacts.push_back(WallContact(2, 1, 1e-5));
    f.absorbed_J[HeatIndex(Mechanism::kRolling, Partner::kParticleWall)][2] = 1e-3f;
    f.speed_m_s[0] = 0.25f;
    f.wall_share_J[2] = 0.5e-3;
    rec.Add(f);
  }
  const ThermalWindow w = rec.Finish();
  ASSERT_EQ(w.blocks.size(), 2u);
  EXPECT_NEAR(w.length_s(), 0.08, 1e-12);
  EXPECT_NEAR(w.block_s, 0.04, 1e-15);
  const ThermalWindow::Block& b = w.blocks[0];
  ASSERT_EQ(b.i.size(), 2u);
  // Sorted by key: the wall pair (2, -2) comes after (0, 1) because -2 is a large unsigned.
  EXPECT_EQ(b.i[0], 0);
  EXPECT_EQ(b.j[0], 1);
  EXPECT_NEAR(b.rc_geometric_m[0], GeometricContactRadius(g.radius_m[0], g.radius_m[1], 2e-5), 1e-9);
  EXPECT_EQ(b.i[1], 2);
  EXPECT_EQ(b.j[1], -2);
  // Present in 2 of 4 frames: the block mean radius is half.
  EXPECT_NEAR(b.rc_geometric_m[1], 0.5 * GeometricWallContactRadius(g.radius_m[2], 1e-5), 1e-9);
  EXPECT_NEAR(b.absorbed_J[HeatIndex(Mechanism::kRolling, Partner::kParticleWall)][2], 4e-3, 1e-9);
  EXPECT_NEAR(b.mean_sqrt_speed[0], 0.5, 1e-7);
  const HeatTally t = w.Tally();
  EXPECT_NEAR(t.generated_J[HeatIndex(Mechanism::kRolling, Partner::kParticleWall)], 8 * 1e-3, 1e-9);
  EXPECT_NEAR(t.generated_J[HeatIndex(Mechanism::kViscous, Partner::kParticleWall)], 8 * 0.5e-3, 1e-12);
  EXPECT_NEAR(t.Total_J(), 8 * 1.5e-3, 1e-9);
  EXPECT_NEAR(t.PartnerShares()[static_cast<int>(Partner::kParticleWall)], 1.0, 1e-12);
}

// With one frame per block, replaying a cycle is the same computation as direct mode fed with
// the same cycle repeatedly.
TEST(ThermalWindow, ReplayOfOneFramePerBlockEqualsDirect) {
  const ThermalGeometry g = PaperGeometry(10);
  const auto cycle = SyntheticCycle(g, 20, 0.05, 3);
  ThermalConfig thermal;
  thermal.output_interval_s = 0.5;
  thermal.replay_shuffle = false;  // the same particles every cycle, as direct sees them
  EffectsConfig effects;
  effects.convection.enabled = true;
  effects.convection.model = "ranz_marshall";
  WindowRecorder rec(g, 1, 0.05);
  for (const auto& f : cycle) rec.Add(f);
  const ThermalWindow w = rec.Finish();
  DirectThermal direct(g, thermal, effects);
  for (int rep = 0; rep < 5; ++rep) {
    for (const auto& f : cycle) direct.Consume(f);
  }
  const ThermalCurve d = direct.Finish();
  const ThermalCurve r = IntegrateReplay(w, thermal, effects, 5.0);
  ASSERT_EQ(d.time_s.size(), r.time_s.size());
  for (std::size_t k = 0; k < d.time_s.size(); ++k) {
    EXPECT_NEAR(d.time_s[k], r.time_s[k], 1e-9);
    // float storage of radii and speeds in the window
    EXPECT_NEAR(d.MeanRise(k, 1.0), r.MeanRise(k, 1.0), 1e-6 * std::abs(d.MeanRise(k, 1.0)) + 1e-12);
  }
}

// Coarser thermal steps (block-averaged conductances, exact energies) change the mean rise very
// little: the mean is set by the energy balance.
TEST(ThermalWindow, BlockAveragingKeepsTheMeanRise) {
  const ThermalGeometry g = PaperGeometry(10);
  const auto cycle = SyntheticCycle(g, 40, 0.01, 5);
  ThermalConfig thermal;
  thermal.output_interval_s = 10.0;
  WindowRecorder fine(g, 1, 0.01), coarse(g, 20, 0.01);
  for (const auto& f : cycle) {
    fine.Add(f);
    coarse.Add(f);
  }
  const ThermalCurve a = IntegrateReplay(fine.Finish(), thermal, EffectsConfig{}, 60.0);
  const ThermalCurve b = IntegrateReplay(coarse.Finish(), thermal, EffectsConfig{}, 60.0);
  const std::size_t last = a.time_s.size() - 1;
  EXPECT_NEAR(b.MeanRise(last, 1.0) / a.MeanRise(last, 1.0), 1.0, 1e-3);
  EXPECT_NEAR(a.source.generated_absorbed_J, b.source.generated_absorbed_J, 1e-9 * a.source.generated_absorbed_J);
}

// Without relabelling, the particle heated in the window is heated again every cycle; with it,
// the heat is spread as mixing would spread it. Without losses the mean is the same to round-off
// (with wall contacts it may differ: which particle touches the wall matters).
TEST(ThermalWindow, ShuffleSpreadsARepeatedHotSpotAndKeepsTheMean) {
  const int n = 50;
  const ThermalGeometry g = PaperGeometry(n);
  ContactFrame f = EmptyFrame(g, 0.0, 0.1);
  f.absorbed_J[HeatIndex(Mechanism::kSliding, Partner::kParticleParticle)][0] = 1e-3f;  // one hot particle
  const ThermalWindow w = testing::RepeatedWindow(g, f, 10);  // 1 s window, no wall losses
  ThermalConfig thermal;
  thermal.output_interval_s = 100.0;
  thermal.replay_shuffle = false;
  const ThermalCurve fixed = IntegrateReplay(w, thermal, EffectsConfig{}, 1000.0);
  thermal.replay_shuffle = true;
  const ThermalCurve mixed = IntegrateReplay(w, thermal, EffectsConfig{}, 1000.0);
  const std::size_t last = fixed.time_s.size() - 1;
  EXPECT_NEAR(mixed.MeanRise(last, 1.0), fixed.MeanRise(last, 1.0), 1e-9 * fixed.MeanRise(last, 1.0));
  // 1000 cycles: the hot particle alone holds all heat without relabelling (std = mean sqrt(n-1));
  // relabelled, each particle gets Binomial(1000, 1/n) pulses: std/mean ~ sqrt(n / 1000) ~ 0.22.
  EXPECT_NEAR(fixed.StdK(last, 1.0) / fixed.MeanRise(last, 1.0), std::sqrt(n - 1.0), 0.05 * std::sqrt(n - 1.0));
  const double ratio = mixed.StdK(last, 1.0) / mixed.MeanRise(last, 1.0);
  EXPECT_GT(ratio, 0.1);
  EXPECT_LT(ratio, 0.4);
}

TEST(ThermalWindow, LumpedMatchesReplayForAWellMixedBed) {
  const ThermalGeometry g = PaperGeometry(10);
  const auto cycle = SyntheticCycle(g, 40, 0.01, 9);
  WindowRecorder rec(g, 10, 0.01);
  for (const auto& f : cycle) rec.Add(f);
  const ThermalWindow w = rec.Finish();
  ThermalConfig thermal;
  thermal.output_interval_s = 60.0;
  EffectsConfig effects;
  effects.convection.enabled = true;
  const ThermalCurve r = IntegrateReplay(w, thermal, effects, 1800.0);
  const LumpedModel m = LumpedModelFromWindow(w, thermal);
  const ThermalCurve l = LumpedCurve(m, thermal, effects, r.time_s);
  EXPECT_NEAR(m.heat_capacity_J_K, 10 * g.mass_kg[0] * 460.0, 1e-12);
  EXPECT_NEAR(m.absorbed_power_W * w.length_s(), w.Tally().absorbed_J[0] + w.Tally().absorbed_J[5], 1e-9);
  const std::size_t last = r.time_s.size() - 1;
  // Synthetic contacts move heat between particles quickly; the bed is nearly uniform.
  EXPECT_NEAR(l.MeanRise(last, 1.0) / r.MeanRise(last, 1.0), 1.0, 0.03);
}

TEST(ThermalWindow, Hdf5RoundTripReproducesTheReplay) {
  const ThermalGeometry g = PaperGeometry(7);
  const auto cycle = SyntheticCycle(g, 12, 0.02, 11);
  WindowRecorder rec(g, 3, 0.02);
  for (const auto& f : cycle) rec.Add(f);
  const ThermalWindow w = rec.Finish();
  const auto path = std::filesystem::path(DRUMLAB_BINARY_DIR) / "tests" / "thermal_window_roundtrip.h5";
  WriteThermalWindow(path, w);
  const ThermalWindow back = ReadThermalWindow(path);
  ASSERT_EQ(back.blocks.size(), w.blocks.size());
  EXPECT_EQ(back.frames_per_block, 3);
  EXPECT_EQ(back.geometry.walls.size(), 3u);
  EXPECT_EQ(back.geometry.walls[2].name, "front_wall");
  EXPECT_EQ(back.geometry.materials[3].name, "wood_sandpaper");
  ThermalConfig thermal;
  const ThermalCurve a = IntegrateReplay(w, thermal, EffectsConfig{}, 100.0);
  const ThermalCurve b = IntegrateReplay(back, thermal, EffectsConfig{}, 100.0);
  for (std::size_t k = 0; k < a.time_s.size(); ++k) EXPECT_EQ(a.MeanRise(k, 1.0), b.MeanRise(k, 1.0));
  std::filesystem::remove(path);
}

TEST(ThermalWindow, ReadingSomethingElseNamesTheFile) {
  const auto path = std::filesystem::path(DRUMLAB_BINARY_DIR) / "tests" / "not_a_window.h5";
  {
    std::ofstream out(path);
    out << "plain text";
  }
  try {
    ReadThermalWindow(path);
    FAIL() << "expected an error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("not_a_window.h5"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

TEST(ThermalWindow, EmptyWindowIsRefused) {
  const ThermalGeometry g = PaperGeometry(2);
  WindowRecorder rec(g, 5, 0.01);
  rec.Add(EmptyFrame(g, 0.01, 0.01));
  EXPECT_THROW(rec.Finish(), RuntimeFailure);
  EXPECT_THROW(WindowRecorder(g, 0, 0.01), UsageError);
}

// ---- bed frames: the particles' positions at the camera's frame rate ------------------------

// Particle i's position at the end of sample m: distinct in every sample and particle.
std::vector<Vec3> PositionsAt(std::size_t n, int m) {
  std::vector<Vec3> x(n);
  for (std::size_t i = 0; i < n; ++i)
    x[i] = {0.001 * m + 0.01 * static_cast<double>(i), -0.002 * m, 1e-4 * m + 0.003 * static_cast<double>(i)};
  return x;
}

// Samples of 2 ms, blocks of 5, a camera at 30 Hz: camera frame k falls on the sample nearest
// (k + 1) / 30 s, i.e. samples 17, 33, 50, 67 (per_frame = 16.67).
ThermalWindow BedWindow(int samples, std::vector<int>* sample_of_frame = nullptr) {
  const ThermalGeometry g = PaperGeometry(3);
  WindowRecorder rec(g, 5, 0.002, 30.0);
  const auto cycle = SyntheticCycle(g, samples, 0.002, 5);
  for (int m = 0; m < samples; ++m) rec.Add(cycle[m], PositionsAt(3, m + 1));
  if (sample_of_frame) *sample_of_frame = {17, 33, 50, 67};
  return rec.Finish();
}

TEST(ThermalWindow, RecorderKeepsBedFramesAtTheCameraRateFromTheSamplesNearestIt) {
  std::vector<int> sample;
  const ThermalWindow w = BedWindow(60, &sample);
  const BedFrames& bed = w.bed;
  EXPECT_EQ(bed.frame_rate_hz, 30.0);
  ASSERT_EQ(bed.frames(), 3u);  // the fourth is due at sample 67, after the window's 60
  for (std::size_t k = 0; k < bed.frames(); ++k) {
    EXPECT_NEAR(bed.time_s[k], 0.002 * sample[k], 1e-15);
    EXPECT_NEAR(bed.time_s[k], (k + 1) / 30.0, 0.001);  // within half a sample of the camera time
    const std::vector<Vec3> x = PositionsAt(3, sample[k]);
    const std::span<const float> xy = bed.Positions(k), z = bed.Axial(k);
    ASSERT_EQ(xy.size(), 6u);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_EQ(xy[2 * i], static_cast<float>(x[i].x)) << k << " " << i;
      EXPECT_EQ(xy[2 * i + 1], static_cast<float>(x[i].y));
      EXPECT_EQ(z[i], static_cast<float>(x[i].z));
    }
  }
  // A bed frame in the dropped incomplete last block is dropped with it: 68 samples are 13
  // blocks (65 samples) and 3 more, frame 3 (sample 67) among them.
  EXPECT_EQ(BedWindow(68).bed.frames(), 3u);
  EXPECT_EQ(BedWindow(70).bed.frames(), 4u);
}

TEST(ThermalWindow, BedFramesNeedPositionsAndAtMostOneFramePerSample) {
  const ThermalGeometry g = PaperGeometry(3);
  WindowRecorder rec(g, 5, 0.002, 30.0);
  for (int m = 1; m < 17; ++m) rec.Add(EmptyFrame(g, 0.002 * m, 0.002));  // no frame due yet
  EXPECT_THROW(rec.Add(EmptyFrame(g, 0.034, 0.002)), RuntimeFailure);
  EXPECT_THROW(WindowRecorder(g, 5, 0.05, 30.0), UsageError);
  WindowRecorder none(g, 5, 0.002);  // rate 0: no bed frames, no positions needed
  for (int m = 1; m <= 20; ++m) none.Add(EmptyFrame(g, 0.002 * m, 0.002));
  EXPECT_EQ(none.Finish().bed.frames(), 0u);
}

TEST(ThermalWindow, BedFramesSurviveTheHdf5RoundTripBitForBit) {
  const ThermalWindow w = BedWindow(70);
  const auto path = std::filesystem::path(DRUMLAB_BINARY_DIR) / "tests" / "thermal_window_bed.h5";
  WriteThermalWindow(path, w);
  const ThermalWindow back = ReadThermalWindow(path);
  EXPECT_EQ(back.bed.frame_rate_hz, w.bed.frame_rate_hz);
  EXPECT_EQ(back.bed.time_s, w.bed.time_s);
  EXPECT_EQ(back.bed.position_m, w.bed.position_m);
  EXPECT_EQ(back.bed.axial_m, w.bed.axial_m);
  std::filesystem::remove(path);
}

// A window recorded without bed frames is written without the /bed_frames group, as every window
// was before drumlab kept them, and loads with none.
TEST(ThermalWindow, AWindowWithoutBedFramesLoadsWithNone) {
  const ThermalGeometry g = PaperGeometry(5);
  WindowRecorder rec(g, 2, 0.02, 0.0);
  for (const auto& f : SyntheticCycle(g, 6, 0.02, 3)) rec.Add(f);
  const auto path = std::filesystem::path(DRUMLAB_BINARY_DIR) / "tests" / "thermal_window_no_bed_frames.h5";
  WriteThermalWindow(path, rec.Finish());
  const ThermalWindow w = ReadThermalWindow(path);
  EXPECT_GT(w.blocks.size(), 0u);
  EXPECT_EQ(w.bed.frame_rate_hz, 0.0);
  EXPECT_EQ(w.bed.frames(), 0u);
  EXPECT_THROW(w.bed.Positions(0), UsageError);
  std::filesystem::remove(path);
}

// A recorder saved and loaded mid-window (before its first block closes, when the bed frames are
// stored on their own, and later, with the blocks) ends with the window of one never stopped.
TEST(ThermalWindow, RecorderRestartKeepsTheBedFramesBitForBit) {
  const ThermalGeometry g = PaperGeometry(3);
  const auto cycle = SyntheticCycle(g, 70, 0.002, 5);
  WindowRecorder straight(g, 25, 0.002, 30.0);
  for (int m = 0; m < 70; ++m) straight.Add(cycle[m], PositionsAt(3, m + 1));
  const ThermalWindow a = straight.Finish();
  for (int stop : {20, 40}) {
    WindowRecorder first(g, 25, 0.002, 30.0);
    for (int m = 0; m < stop; ++m) first.Add(cycle[m], PositionsAt(3, m + 1));
    h5::File f = h5::File::CreateInMemory("recorder_state.h5");
    h5::Group state = f.CreateGroup("recorder");
    first.SaveState(state);
    WindowRecorder second(g, 25, 0.002, 30.0);
    second.LoadState(f.OpenGroup("recorder"));
    for (int m = stop; m < 70; ++m) second.Add(cycle[m], PositionsAt(3, m + 1));
    const ThermalWindow b = second.Finish();
    ASSERT_EQ(b.bed.frames(), 3u) << stop;  // samples 17, 33, 50 of the 50 in complete blocks
    EXPECT_EQ(b.bed.time_s, a.bed.time_s) << stop;
    EXPECT_EQ(b.bed.position_m, a.bed.position_m) << stop;
    EXPECT_EQ(b.bed.axial_m, a.bed.axial_m) << stop;
    ASSERT_EQ(b.blocks.size(), a.blocks.size());
    EXPECT_EQ(b.blocks[1].absorbed_J, a.blocks[1].absorbed_J);
    // Another camera rate does not continue it.
    WindowRecorder other(g, 25, 0.002, 25.0);
    EXPECT_THROW(other.LoadState(f.OpenGroup("recorder")), InputError) << stop;
  }
}

}  // namespace
}  // namespace drumlab::solver
