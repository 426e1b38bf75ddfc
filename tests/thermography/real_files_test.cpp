// The real FLIR sample files (thermography-notes §1): layout, metadata, raw values and
// temperatures against the Thermimage reference exports.
#include <cmath>

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"
#include "drumlab/thermography/readers.h"
#include "test_data.h"

namespace drumlab::thermography {
namespace {

using testing::Floats;
using testing::Sample;
constexpr double C = kCelsiusOffsetK;

TEST(RealFiles, Ir2412MetadataAndRaw) {
  DRUMLAB_REQUIRE_SAMPLE("IR_2412.jpg");
  EXPECT_EQ(DetectFormat(Sample("IR_2412.jpg")), "flir_jpeg");
  const Frame f = ReadFlirJpeg(Sample("IR_2412.jpg"));
  ASSERT_EQ(f.width, 640);
  ASSERT_EQ(f.height, 480);
  ASSERT_TRUE(f.camera.has_value());
  const CameraInfo& c = *f.camera;
  EXPECT_EQ(c.camera_model, "FLIR SC660");
  EXPECT_EQ(c.lens_model, "FOL38");
  EXPECT_FLOAT_EQ(c.object.emissivity, 0.95f);
  EXPECT_FLOAT_EQ(c.object.distance_m, 1.0f);
  EXPECT_NEAR(c.object.reflected_K, 293.15, 1e-4);
  EXPECT_NEAR(c.object.relative_humidity, 0.5, 1e-7);
  EXPECT_FLOAT_EQ(c.planck.R1, 21106.77f);
  EXPECT_FLOAT_EQ(c.planck.R2, 0.012545258f);
  EXPECT_FLOAT_EQ(c.planck.B, 1501.0f);
  EXPECT_EQ(c.planck.O, -7340.0);
  EXPECT_FLOAT_EQ(c.atmosphere.X, 1.9f);
  EXPECT_EQ(c.unix_time_s, 1368152543);
  EXPECT_EQ(c.subsec_ms, 335);
  EXPECT_EQ(c.tz_offset_min, 360);
  EXPECT_EQ(c.DateTimeOriginal(), "2013:05:09 20:22:23.335-06:00");
  const std::uint16_t row0[] = {18090, 18087, 18071, 18065, 18064};
  const std::uint16_t col0[] = {18090, 18074, 18064, 18061, 18081};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(f.counts[i], row0[i]);
    EXPECT_EQ(f.counts[static_cast<std::size_t>(i) * 640], col0[i]);
  }
  ASSERT_EQ(f.tools.size(), 1u);  // camera-defined area ROI, exiftool "Area 210 157 219 166"
  EXPECT_EQ(f.tools[0].type, MeasurementTool::kArea);
  EXPECT_EQ(f.tools[0].params, (std::vector<int>{210, 157, 219, 166}));
  EXPECT_EQ(f.tools[0].label, "1");
}

TEST(RealFiles, Ir2412TemperaturesMatchThermimageReference) {
  DRUMLAB_REQUIRE_SAMPLE("IR_2412.jpg");
  DRUMLAB_REQUIRE_SAMPLE("FLIRjpg_W640_H480_F1_I.raw");
  const Frame f = ReadFlirJpeg(Sample("IR_2412.jpg"));
  const std::vector<float> ref = Floats(Sample("FLIRjpg_W640_H480_F1_I.raw"));
  ASSERT_EQ(ref.size(), f.pixels());
  const ObjectTemperatureModel thermimage(f.camera->planck, f.camera->atmosphere, f.camera->object,
                                          ObjectModel::kThermimage);
  const ObjectTemperatureModel flir(f.camera->planck, f.camera->atmosphere, f.camera->object, ObjectModel::kFlir);
  double max_err = 0, sum = 0, sum_flir_diff = 0, roi = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    const double t = thermimage.Temperature_K(f.counts[i]) - C;
    max_err = std::max(max_err, std::abs(t - ref[i]));
    sum += t;
    sum_flir_diff += flir.Temperature_K(f.counts[i]) - C - t;
    const std::size_t r = i / 640, col = i % 640;
    if (r >= 200 && r < 280 && col >= 280 && col < 360) roi += t;
  }
  EXPECT_LT(max_err, 1e-4);  // the issue asks 1e-3 K; same algebra reaches ~3e-6 K
  EXPECT_NEAR(thermimage.Temperature_K(f.counts[0]) - C, 23.73441, 1e-4);
  EXPECT_NEAR(thermimage.Temperature_K(f.counts[240 * 640 + 320]) - C, 25.64434, 1e-4);
  EXPECT_NEAR(thermimage.Temperature_K(f.counts[479 * 640 + 639]) - C, 28.81719, 1e-4);
  EXPECT_NEAR(sum / ref.size(), 28.25899, 1e-4);
  EXPECT_NEAR(roi / (80 * 80), 26.88875, 1e-4);
  // The FLIR external-optics form differs by -0.020 K on average (notes §1.2).
  EXPECT_NEAR(sum_flir_diff / ref.size(), -0.020, 0.002);
}

TEST(RealFiles, SeqTwoFramesMatchReference) {
  DRUMLAB_REQUIRE_SAMPLE("SampleSEQ.seq");
  DRUMLAB_REQUIRE_SAMPLE("SampleSEQ_W640_H480_F2_I3.97.raw");
  EXPECT_EQ(DetectFormat(Sample("SampleSEQ.seq")), "seq");
  const MultiFrameFile seq = MultiFrameFile::Open(Sample("SampleSEQ.seq"));
  ASSERT_EQ(seq.size(), 2u);
  EXPECT_EQ(seq.offsets()[0], 0u);
  EXPECT_EQ(seq.offsets()[1], 617180u);  // not the spurious "FFF\0" at 449999
  const std::vector<float> ref = Floats(Sample("SampleSEQ_W640_H480_F2_I3.97.raw"));
  ASSERT_EQ(ref.size(), 2u * 640 * 480);
  const std::uint16_t row0[2][3] = {{17870, 17833, 17808}, {17818, 17800, 17807}};
  const double means[2] = {22.45741, 22.30912};
  const std::string stamps[2] = {"2012:06:13 14:52:08.699-05:00", "2012:06:13 14:52:12.666-05:00"};
  for (std::size_t k = 0; k < 2; ++k) {
    const Frame f = seq.Read(k);
    ASSERT_EQ(f.width, 640);
    ASSERT_EQ(f.height, 480);
    ASSERT_TRUE(f.camera);
    EXPECT_EQ(f.camera->camera_model, "FLIR SC660");
    EXPECT_EQ(f.camera->DateTimeOriginal(), stamps[k]);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(f.counts[i], row0[k][i]);
    const ObjectTemperatureModel m(f.camera->planck, f.camera->atmosphere, f.camera->object,
                                   ObjectModel::kThermimage);
    double max_err = 0, sum = 0;
    for (std::size_t i = 0; i < f.pixels(); ++i) {
      const double t = m.Temperature_K(f.counts[i]) - C;
      max_err = std::max(max_err, std::abs(t - ref[k * f.pixels() + i]));
      sum += t;
    }
    EXPECT_LT(max_err, 1e-4) << "frame " << k;
    EXPECT_NEAR(sum / f.pixels(), means[k], 1e-4);
  }
  const Recording rec = Recording::Open({Sample("SampleSEQ.seq")});
  ASSERT_EQ(rec.size(), 2u);
  EXPECT_EQ(rec.time_source(), TimeSource::kMetadata);
  EXPECT_NEAR(rec.time_s(1), 3.967, 1e-6);
}

TEST(RealFiles, CsqEightJpegLsFrames) {
  DRUMLAB_REQUIRE_SAMPLE("SampleCSQ.csq");
  EXPECT_EQ(DetectFormat(Sample("SampleCSQ.csq")), "csq");
  const MultiFrameFile csq = MultiFrameFile::Open(Sample("SampleCSQ.csq"));
  EXPECT_EQ(csq.format(), "csq");
  const std::vector<std::uint64_t> offsets = {0, 213196, 431824, 534748, 639448, 766084, 893328, 1029868};
  EXPECT_EQ(csq.offsets(), offsets);
  double prev_t = 0;
  for (std::size_t k = 0; k < csq.size(); ++k) {
    const Frame f = csq.Read(k);
    ASSERT_EQ(f.width, 1024);
    ASSERT_EQ(f.height, 768);
    ASSERT_TRUE(f.camera);
    EXPECT_FLOAT_EQ(f.camera->planck.R1, 21546.203f);
    EXPECT_FLOAT_EQ(f.camera->planck.B, 1507.2f);
    EXPECT_EQ(f.camera->planck.O, -6331.0);
    EXPECT_FLOAT_EQ(f.camera->planck.R2, 0.016229488f);
    EXPECT_EQ(f.camera->lens_model, "FOL83");
    EXPECT_EQ(f.camera->unix_time_s, 1495223133);
    EXPECT_GE(f.near_lossless, 5);  // near-lossless frames (NEAR 5..20)
    EXPECT_LE(f.near_lossless, 20);
    // Decoded counts lie in the camera's stated raw range.
    std::uint64_t sum = 0;
    for (auto v : f.counts) sum += v;
    const double mean = static_cast<double>(sum) / f.pixels();
    EXPECT_GT(mean, f.camera->raw_value_range_min);
    EXPECT_LT(mean, f.camera->raw_value_range_max);
    if (k == 0) {
      EXPECT_EQ(f.camera->DateTimeOriginal(), "2017:05:19 12:45:33.583-07:00");
    } else {
      EXPECT_NEAR(*f.unix_time_s - prev_t, 1.0 / 30, 0.002);
    }
    prev_t = *f.unix_time_s;
  }
}

}  // namespace
}  // namespace drumlab::thermography
