// Synthetic forward model -> every writer -> the real readers -> temperatures: imposed
// temperatures within 0.05 K per pixel (noise off), ROI means within 0.02 K (noise on).
#include <cmath>

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"
#include "drumlab/thermography/convert.h"
#include "drumlab/thermography/import.h"
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/synth.h"
#include "test_data.h"

namespace drumlab::thermography {
namespace {

SceneOptions Scene(double netd) {
  SceneOptions s;
  s.width = 240;
  s.height = 180;
  s.drum = {120.0, 90.0, 80.0};
  s.ring_width_px = 6;
  s.fill_fraction = 0.35;
  s.angle_of_repose_deg = 28.0;
  s.bed_emissivity = 0.38;
  s.scene.reflected_K = 295.0;
  s.scene.atmosphere_K = 294.0;
  s.scene.window_K = 300.0;  // the mesh
  s.scene.window_transmission = 0.8;
  s.scene.distance_m = 0.5;
  s.scene.relative_humidity = 0.45;
  s.netd_K = netd;
  s.seed = 7;
  return s;
}

struct Case {
  SynthFormat format;
};

class RoundTrip : public ::testing::TestWithParam<SynthFormat> {};

TEST_P(RoundTrip, NoiseOffPerPixelWithin50mK) {
  const SynthFormat fmt = GetParam();
  const SceneOptions s = Scene(0.0);
  const auto dir = testing::TempDir(std::string("roundtrip_") + ToString(fmt));
  const std::vector<double> times = {0.0, 300.0, 600.0};
  auto bed = [](double t) { return 300.0 + 0.01 * t; };  // 300 -> 306 K
  const RecordingFiles files = RenderRecording(s, times, bed, fmt, dir);
  const Recording rec = Recording::Open(files.files);
  ASSERT_EQ(rec.size(), times.size());
  TemperatureConverter conv;  // the file's own parameters, FLIR form
  Frame f;
  std::vector<float> k;
  for (std::size_t i = 0; i < times.size(); ++i) {
    rec.Read(i, &f);
    EXPECT_NEAR(f.time_s, times[i], 1e-6) << "time source " << static_cast<int>(rec.time_source());
    ASSERT_EQ(f.width, s.width);
    ASSERT_EQ(f.height, s.height);
    conv.Convert(f, &k);
    const RenderedFrame truth = RenderFrame(s, times[i], bed(times[i]), i);
    double max_err = 0;
    std::size_t n = 0;
    for (std::size_t p = 0; p < k.size(); ++p) {
      if (!truth.bed_mask[p]) continue;  // other surfaces have other emissivities than stated
      max_err = std::max(max_err, std::abs(double(k[p]) - truth.true_object_K[p]));
      ++n;
    }
    EXPECT_GT(n, 4000u);
    EXPECT_LT(max_err, 0.05) << ToString(fmt) << " frame " << i;
  }
}

TEST_P(RoundTrip, NoiseOnRoiMeanWithin20mK) {
  const SynthFormat fmt = GetParam();
  const SceneOptions s = Scene(0.03);
  const auto dir = testing::TempDir(std::string("roundtrip_noise_") + ToString(fmt));
  const std::vector<double> times = {0.0, 300.0};
  auto bed = [](double t) { return 303.0 + 0.004 * t; };
  const RecordingFiles files = RenderRecording(s, times, bed, fmt, dir);
  ImportOptions o;
  o.rois = {SuggestedBedRoi(s, 30)};
  const auto frames = ImportFiles(files.files, o);
  ASSERT_EQ(frames.size(), 2u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_NEAR(frames[i].rois[0].mean_K, bed(times[i]), 0.02) << ToString(fmt);
    EXPECT_EQ(frames[i].rois[0].pixels, 900);
    // Per-pixel noise is NETD / (e * tau_mesh) ~ 0.1 K: the std shows it is really on.
    EXPECT_GT(frames[i].rois[0].std_K, 0.05);
    EXPECT_LT(frames[i].rois[0].std_K, 0.2);
  }
}

INSTANTIATE_TEST_SUITE_P(AllFormats, RoundTrip, ::testing::ValuesIn(AllSynthFormats()),
                         [](const auto& info) {
                           std::string n = ToString(info.param);
                           for (char& c : n) if (c == '-') c = '_';
                           return n;
                         });

TEST(Synth, LumpedEmissivityEqualsExplicitMeshWhenMeshAtBedTemperature) {
  // Notes §5: T_mesh = T_obj -> e_eff = tau_m e + (1 - tau_m) (wire emissivity 1 here).
  SceneOptions s = Scene(0.0);
  s.scene.distance_m = 0.0;
  s.scene.window_K = 310.0;
  const RenderedFrame r = RenderFrame(s, 0.0, 310.0);
  ConversionOptions lumped;
  lumped.overrides.emissivity = 0.8 * 0.38 + 0.2;
  lumped.overrides.window_transmission = 1.0;
  TemperatureConverter conv(lumped);
  std::vector<float> k;
  conv.Convert(r.frame, &k);
  const Roi roi = SuggestedBedRoi(s, 20);
  const RoiStats st = ComputeRoiStats(k, RoiPixelIndices(roi, s.width, s.height));
  EXPECT_NEAR(st.mean_K, 310.0, 0.01);
  // The explicit form (file's stated e = 0.38 with the mesh as window) gives the same.
  TemperatureConverter conv2;
  conv2.Convert(r.frame, &k);
  EXPECT_NEAR(ComputeRoiStats(k, RoiPixelIndices(roi, s.width, s.height)).mean_K, 310.0, 0.01);
  // Ignoring the mesh entirely (e = 0.38, no window) is badly wrong: that is why it matters.
  ConversionOptions naive;
  naive.overrides.window_transmission = 1.0;
  TemperatureConverter conv3(naive);
  conv3.Convert(r.frame, &k);
  EXPECT_GT(std::abs(ComputeRoiStats(k, RoiPixelIndices(roi, s.width, s.height)).mean_K - 310.0), 2.0);
}

TEST(Synth, MeshPatternRoiMeanStaysClose) {
  // With the wire pattern the per-pixel transmission varies; the ROI mean of per-pixel
  // temperatures is then biased by the non-linearity of T(W) only slightly.
  SceneOptions s = Scene(0.0);
  s.mesh_pattern = true;
  const RenderedFrame r = RenderFrame(s, 0.0, 305.0);
  TemperatureConverter conv;
  std::vector<float> k;
  conv.Convert(r.frame, &k);
  const RoiStats st = ComputeRoiStats(k, RoiPixelIndices(SuggestedBedRoi(s, 30), s.width, s.height));
  EXPECT_NEAR(st.mean_K, 305.0, 0.3);
  EXPECT_GT(st.std_K, 0.2);  // the moiré is visible per pixel
}

TEST(Synth, ParticlesFromArrays) {
  SceneOptions s = Scene(0.0);
  const std::vector<double> x = {-0.02, 0.0, 0.02}, y = {-0.05, -0.06, -0.05}, r = {0.008, 0.008, 0.008},
                            t = {300.0, 305.0, 310.0};
  s.particles = ProjectParticles(x, y, r, t, 0.1, s);
  ASSERT_EQ(s.particles.size(), 3u);
  EXPECT_NEAR(s.particles[1].x_px, 120.0, 1e-9);
  EXPECT_NEAR(s.particles[1].y_px, 90.0 + 48.0, 1e-9);
  EXPECT_NEAR(s.particles[1].radius_px, 6.4, 1e-9);
  const RenderedFrame fr = RenderFrame(s, 0.0, 0.0);
  TemperatureConverter conv;
  std::vector<float> k;
  conv.Convert(fr.frame, &k);
  for (std::size_t p = 0; p < 3; ++p) {
    const int px = static_cast<int>(s.particles[p].x_px), py = static_cast<int>(s.particles[p].y_px);
    EXPECT_NEAR(k[static_cast<std::size_t>(py) * s.width + px], t[p], 0.05);
  }
}

TEST(Synth, InvalidSceneRejected) {
  SceneOptions s;
  s.fill_fraction = 1.5;
  EXPECT_THROW(RenderFrame(s, 0, 300), UsageError);
  EXPECT_THROW(ParseSynthFormat("bmp"), UsageError);
}

}  // namespace
}  // namespace drumlab::thermography
