// ROI statistics, bed analysis, sampling, repeats -> curve, temperature-linear refusal and
// re-correction, CSV parsing, ISO 18434-1 helpers.
#include <charconv>
#include <cmath>
#include <fstream>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"
#include "drumlab/h5/h5.h"
#include "drumlab/thermography/import.h"
#include "drumlab/thermography/iso18434.h"
#include "drumlab/thermography/synth.h"
#include "drumlab/thermography/writers.h"
#include "test_data.h"

namespace drumlab::thermography {
namespace {

TEST(Roi, RectAndPolygonPixels) {
  const Roi r = Roi::Parse("3,2,4,5");
  EXPECT_EQ(r.x, 3);
  EXPECT_EQ(r.height, 5);
  const auto px = RoiPixelIndices(r, 10, 10);
  ASSERT_EQ(px.size(), 20u);
  EXPECT_EQ(px.front(), 2 * 10 + 3);
  EXPECT_EQ(px.back(), 6 * 10 + 6);
  // A polygon equal to the rectangle's outline selects the same pixels.
  const Roi p = Roi::Parse("poly:3,2;7,2;7,7;3,7");
  EXPECT_EQ(RoiPixelIndices(p, 10, 10), px);
  // Right triangle with legs 10: pixel centres strictly inside x + y < 10 -> 45 pixels.
  const auto tri = RoiPixelIndices(Roi::Polygon({{0, 0}, {10, 0}, {0, 10}}), 10, 10);
  EXPECT_EQ(tri.size(), 45u);
  EXPECT_THROW(RoiPixelIndices(Roi::Rect(8, 8, 4, 4), 10, 10), UsageError);
  EXPECT_THROW(Roi::Parse("1,2,3"), UsageError);
  EXPECT_THROW(Roi::Parse("1,2,x,4"), UsageError);
  EXPECT_THROW(Roi::Parse("poly:1,2;3,4"), UsageError);
}

TEST(Roi, Statistics) {
  const std::vector<float> t = {1, 2, 3, 4, std::nanf(""), 10};
  const std::vector<std::int32_t> all = {0, 1, 2, 3, 4, 5};
  const RoiStats s = ComputeRoiStats(t, all);
  EXPECT_EQ(s.pixels, 5);  // NaN excluded
  EXPECT_DOUBLE_EQ(s.mean_K, 4.0);
  EXPECT_DOUBLE_EQ(s.median_K, 3.0);
  EXPECT_NEAR(s.std_K, std::sqrt((9 + 4 + 1 + 0 + 36) / 5.0), 1e-12);
  const std::vector<std::int32_t> even = {0, 1, 2, 3};
  EXPECT_DOUBLE_EQ(ComputeRoiStats(t, even).median_K, 2.5);
  const std::vector<std::uint8_t> mask = {1, 0, 1, 0, 1, 1};
  const RoiStats m = ComputeRoiStats(t, all, mask);
  EXPECT_EQ(m.pixels, 3);
  EXPECT_NEAR(m.mean_K, 14.0 / 3, 1e-12);
}

SceneOptions DrumScene() {
  SceneOptions s;
  s.width = 320;
  s.height = 240;
  s.drum = {160, 120, 100};
  s.ring_width_px = 8;
  s.fill_fraction = 0.3;
  s.angle_of_repose_deg = 32.0;
  s.background_K = 293.15;
  s.scene.window_transmission = 0.85;
  s.scene.window_K = 294.0;
  s.netd_K = 0.03;
  return s;
}

TEST(Bed, AngleOfReposeAndFillRecovered) {
  for (double angle : {32.0, -25.0}) {
    for (bool mesh : {false, true}) {
      SceneOptions s = DrumScene();
      s.angle_of_repose_deg = angle;
      s.mesh_pattern = mesh;
      const RenderedFrame r = RenderFrame(s, 0.0, 303.0);
      TemperatureConverter conv;
      std::vector<float> k;
      conv.Convert(r.frame, &k);
      BedOptions bo;
      bo.smoothing_sigma_px = mesh ? 2.5 : 1.0;
      const BedAnalysis b = AnalyseBed(k, s.width, s.height, s.drum, bo);
      ASSERT_TRUE(b.found) << b.reason;
      EXPECT_NEAR(b.angle_deg, angle, 1.5) << "mesh " << mesh;
      EXPECT_NEAR(b.fill_fraction, 0.3, 0.03) << "mesh " << mesh;
      EXPECT_GT(b.contrast_K, 5.0);
      // Mask agrees with the rendered bed on > 97 % of the circle.
      std::size_t agree = 0, n = 0;
      for (int y = 0; y < s.height; ++y)
        for (int x = 0; x < s.width; ++x) {
          if (std::hypot(x + 0.5 - 160, y + 0.5 - 120) >= 95) continue;
          const std::size_t i = static_cast<std::size_t>(y) * s.width + x;
          ++n;
          agree += b.mask[i] == r.bed_mask[i];
        }
      EXPECT_GT(static_cast<double>(agree) / n, 0.97);
    }
  }
}

TEST(Bed, NoContrastReported) {
  SceneOptions s = DrumScene();
  s.bed_emissivity = s.background_emissivity;
  const RenderedFrame r = RenderFrame(s, 0.0, s.background_K);  // bed at ambient: nothing to see
  TemperatureConverter conv;
  std::vector<float> k;
  conv.Convert(r.frame, &k);
  const BedAnalysis b = AnalyseBed(k, s.width, s.height, s.drum);
  EXPECT_FALSE(b.found);
  EXPECT_FALSE(b.reason.empty());
}

TEST(Import, SamplingRepeatsAndCurve) {
  SceneOptions s = DrumScene();
  const std::vector<double> times = {0, 100, 200, 300, 400, 500, 600};
  const Roi roi = SuggestedBedRoi(s, 20);
  std::vector<std::vector<FrameResult>> reps;
  const double slopes[3] = {0.010, 0.011, 0.012};  // K/s per repeat
  for (int r = 0; r < 3; ++r) {
    s.seed = 11 + r;
    const auto dir = testing::TempDir("repeat_" + std::to_string(r));
    const auto files = RenderRecording(s, times, [&](double t) { return 300.0 + slopes[r] * t; }, SynthFormat("seq"), dir);
    ImportOptions o;
    o.rois = {roi};
    o.drum = s.drum;
    ImportSummary sum;
    const auto frames = ImportFiles(files.files, o, &sum);
    EXPECT_EQ(sum.frames, times.size());
    EXPECT_EQ(sum.time_source, TimeSource::kMetadata);
    ASSERT_TRUE(sum.effective);
    EXPECT_NEAR(sum.effective->emissivity, 0.38, 1e-6);
    for (const auto& f : frames) {
      EXPECT_TRUE(f.bed_found);
      EXPECT_NEAR(f.bed_angle_deg, 32.0, 2.0);
    }
    reps.push_back(SampleAtTimes(frames, EveryTimes(300, frames.back().time_s), 1.0));
    ASSERT_EQ(reps.back().size(), 3u);
    EXPECT_EQ(reps.back()[1].frame, 3u);
    if (r == 0) {
      WriteRoiCsv(dir / "roi.csv", frames);
      std::ifstream in(dir / "roi.csv");
      std::string header;
      std::getline(in, header);
      EXPECT_EQ(header, "frame,time_s,mean_K,std_K,median_K,pixels,min_K,max_K");
      WriteImportHdf5(dir / "roi.h5", frames, o, sum);
      const h5::File f = h5::File::OpenReadOnly(dir / "roi.h5");
      const auto mean = f.OpenGroup("roi_0").ReadDoubles("mean_K");
      ASSERT_EQ(mean.size(), times.size());
      EXPECT_DOUBLE_EQ(mean[3], frames[3].rois[0].mean_K);
    }
  }
  const ExperimentCurve c = BuildCurve(reps, "rpm55_n800", 55, 800);
  EXPECT_EQ(c.Validate(), "");
  ASSERT_EQ(c.time_s, (std::vector<double>{0, 300, 600}));
  EXPECT_EQ(c.repeats, 3);
  EXPECT_EQ(c.ddof, 1);
  EXPECT_NEAR(c.temperature_rise_K[0], 0.0, 1e-12);
  EXPECT_NEAR(c.temperature_rise_K[2], 0.011 * 600, 0.02);
  EXPECT_NEAR(c.std_K[2], 0.001 * 600, 0.02);  // sample std of 6.0, 6.6, 7.2 K
  EXPECT_THROW(SampleAtTimes(reps[0], {900.0}, 1.0), UsageError);
}

TEST(Import, SamplingDecodesOnlyTheSampledFrames) {
  SceneOptions s = DrumScene();
  const std::vector<double> times = {0, 100, 200, 300, 400, 500, 600};
  const auto dir = testing::TempDir("sampled_only");
  const auto files =
      RenderRecording(s, times, [](double t) { return 300.0 + 0.01 * t; }, SynthFormat("flir-jpeg"), dir);
  ASSERT_EQ(files.files.size(), times.size());
  ImportOptions o;
  o.rois = {SuggestedBedRoi(s, 20)};
  const std::vector<double> readings = {0, 300, 600};
  const auto expected = SampleAtTimes(ImportFiles(files.files, o), readings, 1.0);
  const Recording rec = Recording::Open(files.files, o.sequence);
  // A frame between the readings that cannot be decoded any more: a full import fails on it, the
  // sampled one never reads it.
  {
    std::ofstream broken(files.files[1], std::ios::binary | std::ios::trunc);
    broken << "not a camera file";
  }
  EXPECT_ANY_THROW(ImportRecording(rec, o));
  const auto sampled = ImportAtTimes(rec, o, readings, 1.0);
  ASSERT_EQ(sampled.size(), expected.size());
  for (std::size_t k = 0; k < sampled.size(); ++k) {
    EXPECT_EQ(sampled[k].frame, expected[k].frame);
    EXPECT_EQ(sampled[k].time_s, readings[k]);
    EXPECT_EQ(sampled[k].rois[0].mean_K, expected[k].rois[0].mean_K);
    EXPECT_EQ(sampled[k].rois[0].median_K, expected[k].rois[0].median_K);
  }
  EXPECT_EQ(sampled[1].frame, 3u);
  EXPECT_THROW(ImportAtTimes(rec, o, {900.0}, 1.0), UsageError);
  ImportOptions bad = o;
  bad.frames = {3, 2};
  EXPECT_THROW(ImportRecording(rec, bad), UsageError);
  bad.frames = {99};
  EXPECT_THROW(ImportRecording(rec, bad), UsageError);
}

TEST(Import, ParallelImportEqualsSerial) {
  SceneOptions s = DrumScene();
  std::vector<double> times;
  for (int k = 0; k < 12; ++k) times.push_back(k * 10.0);
  const auto dir = testing::TempDir("parallel");
  const auto files = RenderRecording(s, times, [](double t) { return 300.0 + 0.01 * t; }, SynthFormat("csq"), dir);
  ImportOptions o;
  o.rois = {SuggestedBedRoi(s, 20), Roi::Parse("poly:100,150;200,150;150,200")};
  o.drum = s.drum;
  const auto serial = ImportFiles(files.files, o);
  o.threads = 2;
  const auto parallel = ImportFiles(files.files, o);
  ASSERT_EQ(serial.size(), parallel.size());
  for (std::size_t i = 0; i < serial.size(); ++i) {
    EXPECT_EQ(parallel[i].frame, i);
    EXPECT_EQ(serial[i].time_s, parallel[i].time_s);
    for (std::size_t k = 0; k < 2; ++k) {
      EXPECT_EQ(serial[i].rois[k].mean_K, parallel[i].rois[k].mean_K);
      EXPECT_EQ(serial[i].rois[k].median_K, parallel[i].rois[k].median_K);
    }
    EXPECT_EQ(serial[i].bed_angle_deg, parallel[i].bed_angle_deg);
  }
}

TEST(Import, TemperatureLinearOverridesNeedStatedSettings) {
  SceneOptions s = DrumScene();
  s.netd_K = 0;
  const RenderedFrame r = RenderFrame(s, 0.0, 305.0);
  const Roi roi = SuggestedBedRoi(s, 20);
  const auto px = RoiPixelIndices(roi, s.width, s.height);
  // With the camera's settings embedded: re-correction to a new emissivity equals converting
  // the radiometric frame with that emissivity.
  Frame tl = ToTemperatureLinear(r.frame, 0.01);
  ConversionOptions o;
  o.overrides.emissivity = 0.47;
  std::vector<float> a, b;
  TemperatureConverter(o).Convert(tl, &a);
  TemperatureConverter(o).Convert(r.frame, &b);
  EXPECT_NEAR(ComputeRoiStats(a, px).mean_K, ComputeRoiStats(b, px).mean_K, 0.02);
  EXPECT_LT(ComputeRoiStats(a, px).mean_K, 304.0);  // a higher emissivity reads colder
  // Without them: refused with a message naming what is missing.
  tl.camera.reset();
  TemperatureConverter plain;
  plain.Convert(tl, &a);
  EXPECT_NEAR(ComputeRoiStats(a, px).mean_K, 305.0, 0.01);
  try {
    TemperatureConverter(o).Convert(tl, &a);
    FAIL() << "expected UsageError";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("temperature_linear"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--emissivity"), std::string::npos) << e.what();
  }
}

TEST(Import, TLinearResolutions) {
  // 0.1 K/count (TemperatureLinear100mK) and 0.01 K/count read with the stated resolution.
  SceneOptions s = DrumScene();
  s.netd_K = 0;
  const RenderedFrame r = RenderFrame(s, 0.0, 305.0);
  for (double kpc : {0.1, 0.01}) {
    const Frame tl = ToTemperatureLinear(r.frame, kpc);
    const auto dir = testing::TempDir("tlinear");
    WriteTLinearPng(dir / "a.png", tl);
    Frame back = ReadTLinearImage(dir / "a.png");
    EXPECT_DOUBLE_EQ(back.kelvin_per_count, kpc);
    std::vector<float> k;
    TemperatureConverter().Convert(back, &k);
    double max_err = 0;
    for (std::size_t i = 0; i < k.size(); ++i)
      if (r.bed_mask[i]) max_err = std::max(max_err, std::abs(double(k[i]) - 305.0));
    EXPECT_LE(max_err, kpc / 2 + 1e-3);
  }
}

TEST(Import, CsvVariants) {
  const Frame a = ParseCsvMatrix("20.5,21.0\n22.25,23\n", "a.csv");
  EXPECT_EQ(a.width, 2);
  EXPECT_EQ(a.height, 2);
  EXPECT_FLOAT_EQ(a.temperature_K[2], static_cast<float>(22.25 + 273.15));
  // R&D-style: header lines, semicolons, decimal commas, trailing separator, CRLF.
  const Frame b = ParseCsvMatrix("File;x.seq\r\nFrame;1\r\n20,5;21,0;\r\n22,25;23;\r\n", "b.csv");
  EXPECT_EQ(b.width, 2);
  EXPECT_EQ(b.height, 2);
  EXPECT_FLOAT_EQ(b.temperature_K[0], static_cast<float>(20.5 + 273.15));
  ReadOptions kelvin;
  kelvin.csv_celsius = false;
  EXPECT_FLOAT_EQ(ParseCsvMatrix("300\t301\n", "c.tsv", kelvin).temperature_K[1], 301.0f);
  try {
    ParseCsvMatrix("1,2\n3,x\n", "bad.csv");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:2:3: expected a number, got 'x'"), std::string::npos) << e.what();
  }
  try {
    ParseCsvMatrix("1;2;3\n4;5\n", "ragged.csv");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ragged.csv:2:4: expected 3 values (as in the first row), got 2"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(ParseCsvMatrix("no numbers here\n", "empty.csv"), InputError);
  // Writer options round-trip.
  const auto dir = testing::TempDir("csv");
  CsvWriteOptions w;
  w.separator = ';';
  w.decimal_comma = true;
  const std::vector<float> k = {300.125f, 301.5f, 302.0f, 303.25f, 304.0f, 305.0f};
  WriteCsvMatrix(dir / "m.csv", 3, 2, k, w);
  const Frame m = ReadCsvMatrix(dir / "m.csv");
  ASSERT_EQ(m.width, 3);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(m.temperature_K[i], k[i], 1e-3);
}

// The hand-written number scanner must give the very doubles std::from_chars gives, in every
// spelling an export may use; forms it does not handle itself (exponents, 20+ digits) go to
// from_chars, quotes and blanks around a value are tolerated. Read as kelvin, so the values are
// compared as parsed; all are temperatures (above 0 K), as the reader accepts no others.
TEST(Import, CsvValuesEqualFromChars) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> t(1.0, 1500.0);
  std::vector<std::string> fields;
  char buf[64];
  for (int i = 0; i < 20000; ++i) {
    std::snprintf(buf, sizeof buf, "%.*f", i % 7, t(rng));
    fields.push_back(buf);
  }
  // Mantissas above 2^53 (9007199254740993 = 2^53 + 1), 22 digits, exponents: the from_chars path.
  for (const char* f : {"+12.5", ".5", "7.", "123.456789012345678", "1234.567890123456789012",
                        "0.1234567890123456789", "900.7199254740993", "1e3", "2.5E-2", "1234.56789012345675",
                        "9999.999999999999", "1500.0000000000000000001"})
    fields.push_back(f);
  for (const char* sep : {",", ";", "\t"}) {
    const bool comma = std::string(sep) != ",";
    std::string text = "Frame;1\n";  // an export header line
    for (std::size_t i = 0; i < fields.size(); ++i) {
      std::string f = fields[i];
      if (comma) std::replace(f.begin(), f.end(), '.', ',');
      if (i % 11 == 3) f = "\"" + f + "\"";
      if (i % 13 == 5) f = " " + f + " ";
      text += f + ((i + 1) % 4 == 0 ? "\r\n" : sep);
    }
    ReadOptions kelvin;
    kelvin.csv_celsius = false;
    const Frame m = ParseCsvMatrix(text, "values.csv", kelvin);
    ASSERT_EQ(m.width, 4);
    ASSERT_EQ(m.temperature_K.size(), fields.size()) << sep;
    for (std::size_t i = 0; i < fields.size(); ++i) {
      const std::string& f = fields[i];
      double want = 0;
      std::from_chars(f.data() + (f[0] == '+'), f.data() + f.size(), want);
      ASSERT_EQ(m.temperature_K[i], static_cast<float>(want)) << f << " sep " << sep;
    }
  }
  // Signed zeros in degrees Celsius.
  const Frame zeros = ParseCsvMatrix("0,-0.0,+0\n", "zeros.csv");
  for (float k : zeros.temperature_K) EXPECT_EQ(k, static_cast<float>(273.15));
  // A last line without a line break, and its errors.
  EXPECT_EQ(ParseCsvMatrix("1,2\n3,4.5", "end.csv").temperature_K[3], static_cast<float>(4.5 + 273.15));
  try {
    ParseCsvMatrix("1,2\n3, x", "end.csv");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("end.csv:2:4: expected a number, got 'x'"), std::string::npos) << e.what();
  }
  // Frames reuse one Frame: a smaller matrix after a larger one is not padded with old values.
  Frame f;
  ParseCsvMatrix("1,2,3\n4,5,6\n", "big.csv", {}, &f);
  ParseCsvMatrix("7\n", "small.csv", {}, &f);
  EXPECT_EQ(f.temperature_K.size(), 1u);
  EXPECT_EQ(f.source, "small.csv");
}

TEST(Import, FolderWithFileNameAndFrameRateTimes) {
  const auto dir = testing::TempDir("folder");
  const std::vector<float> k(4 * 3, 300.0f);
  WriteCsvMatrix(dir / "shot_0120.csv", 4, 3, k);
  WriteCsvMatrix(dir / "shot_0000.csv", 4, 3, k);
  WriteCsvMatrix(dir / "shot_0060.csv", 4, 3, k);
  SequenceOptions so;
  const Recording a = Recording::Open({dir}, so);
  EXPECT_EQ(a.time_source(), TimeSource::kFileName);
  EXPECT_EQ(a.times_s(), (std::vector<double>{0, 60, 120}));
  so.time_source = TimeSource::kFrameRate;
  so.frame_rate_hz = 30;
  const Recording b = Recording::Open({dir}, so);
  EXPECT_NEAR(b.time_s(2), 2.0 / 30, 1e-12);
  so.frame_rate_hz = 0;
  EXPECT_THROW(Recording::Open({dir}, so), UsageError);
  EXPECT_THROW(Recording::Open({dir / "missing"}), InputError);
}

TEST(Iso18434, ReflectorAndReferenceEmissivity) {
  // A frame whose left half is a foil (e ~ 0.03 reflecting T_r) and right half a surface of
  // e = 0.38 with a tape patch (e = 0.95) at the same temperature.
  SceneOptions s;
  s.width = 64;
  s.height = 32;
  s.scene.reflected_K = 297.0;
  s.scene.window_transmission = 1.0;
  s.scene.distance_m = 0.5;
  s.netd_K = 0;
  const PlanckConstants& p = s.planck;
  const ObjectTemperatureModel foil(p, s.atmosphere, [&] { auto o = s.scene; o.emissivity = 0.03; return o; }(), ObjectModel::kFlir);
  const ObjectTemperatureModel bare(p, s.atmosphere, [&] { auto o = s.scene; o.emissivity = 0.38; return o; }(), ObjectModel::kFlir);
  const ObjectTemperatureModel tape(p, s.atmosphere, [&] { auto o = s.scene; o.emissivity = 0.95; return o; }(), ObjectModel::kFlir);
  Frame f = RenderFrame(s, 0, 300).frame;
  const double t_obj = 320.0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 64; ++x) {
      const double raw = x < 32 ? foil.Raw(t_obj) : (y < 16 ? tape.Raw(t_obj) : bare.Raw(t_obj));
      f.counts[static_cast<std::size_t>(y) * 64 + x] = static_cast<std::uint16_t>(std::lround(raw));
    }
  // Foil at e = 0.03 reads almost T_r at e = 1 (3 % of the object's radiance leaks in).
  const ReflectorResult rr = ReflectedTemperatureFromReflector(f, Roi::Rect(4, 4, 24, 24));
  EXPECT_NEAR(rr.reflected_K, 297.0, 1.0);
  EXPECT_GT(rr.reflected_K, 297.0);
  ConversionOptions settings;
  settings.overrides.reflected_K = 297.0;
  const EmissivityResult er = EmissivityFromReference(f, Roi::Rect(36, 2, 24, 12), 0.95, Roi::Rect(36, 18, 24, 12), settings);
  EXPECT_NEAR(er.reference_temperature_K, t_obj, 0.05);
  EXPECT_NEAR(er.emissivity, 0.38, 0.005);
  EXPECT_NEAR(er.target_temperature_K, er.reference_temperature_K, 0.01);
}

}  // namespace
}  // namespace drumlab::thermography
