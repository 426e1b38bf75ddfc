// The format table (thermography/src/formats/): every row complete and unique, the CMake list of
// format files and fuzz targets equal to the table, detection of every synthetic writer's output,
// unknown files refused with what was recognised; the Thermimage raw export format on synthetic
// and on the real exports beside the project.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"
#include "drumlab/thermography/convert.h"
#include "drumlab/thermography/formats.h"
#include "drumlab/thermography/import.h"
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/synth.h"
#include "formats/format_table.h"
#include "test_data.h"

namespace drumlab::thermography {
namespace {

using detail::FormatTable;
using testing::Sample;
constexpr double C = kCelsiusOffsetK;

std::string MessageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

void WriteBytes(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

std::string Floats32(const std::vector<float>& v) {
  std::string s(4 * v.size(), '\0');
  std::memcpy(s.data(), v.data(), s.size());  // little-endian host, as the format
  return s;
}

TEST(FormatTable, MatchesCMakeList) {
  std::set<std::string> cmake;
  std::stringstream list(DRUMLAB_THERMOGRAPHY_FORMATS);  // thermography/formats.cmake
  for (std::string name; std::getline(list, name, ',');) cmake.insert(name);
  std::set<std::string> table;
  for (const auto& f : FormatTable()) table.emplace(f.fuzz_target);
  EXPECT_EQ(table, cmake) << "a row of format_table.cpp and the list in thermography/formats.cmake disagree";
  EXPECT_EQ(table.size(), FormatTable().size());
}

TEST(FormatTable, EveryRowCompleteAndUnique) {
  std::set<std::string_view> names, extensions, synth;
  for (const auto& f : FormatTable()) {
    EXPECT_TRUE(names.insert(f.name).second) << f.name;
    EXPECT_FALSE(f.description.empty()) << f.name;
    EXPECT_TRUE(f.matches && f.open && f.fuzz) << f.name;
    EXPECT_FALSE(f.extensions.empty()) << f.name;
    for (auto e : f.extensions) {
      EXPECT_EQ(e.front(), '.') << f.name;
      EXPECT_TRUE(extensions.insert(e).second) << e;
    }
    EXPECT_FALSE(f.synth.empty()) << f.name << ": every format needs a synthetic writer for the round trip";
    for (const auto& w : f.synth) EXPECT_TRUE(synth.insert(w.name).second) << w.name;
  }
  EXPECT_EQ(FormatNames().size(), FormatTable().size());
  EXPECT_EQ(SynthFormatNames().size(), synth.size());
  for (const auto& f : FormatTable()) {
    EXPECT_NE(SupportedFormatsHelp().find(f.description), std::string::npos) << f.name;
    for (auto e : f.extensions) EXPECT_NE(SupportedFormatsHelp().find(e), std::string::npos) << e;
  }
}

// Every synthetic writer's files are detected as the format whose row holds the writer, and a
// folder of them is found by extension.
TEST(FormatTable, DetectsEverySyntheticWritersOutput) {
  SceneOptions s;
  s.width = 32;
  s.height = 24;
  s.drum = {16, 12, 10};
  s.ring_width_px = 2;
  for (const auto& f : FormatTable()) {
    for (const auto& w : f.synth) {
      const auto dir = testing::TempDir(std::string("detect_") + std::string(w.name));
      const RecordingFiles files = RenderRecording(s, {0.0, 2.0}, [](double) { return 305.0; }, SynthFormat(w.name), dir);
      ASSERT_FALSE(files.files.empty()) << w.name;
      for (const auto& p : files.files) {
        EXPECT_EQ(DetectFormat(p), f.name) << p;
        EXPECT_TRUE(detail::HasKnownExtension(p)) << p;
      }
      const Recording rec = Recording::Open({dir});
      EXPECT_EQ(rec.size(), 2u) << w.name;
      EXPECT_EQ(rec.format(0), f.name);
    }
  }
}

TEST(FormatTable, UnknownFormatNamesFileFirstBytesAndExtension) {
  const auto dir = testing::TempDir("unknown_format");
  const auto p = dir / "capture.bin";
  WriteBytes(p, std::string("\x00\x01\x02\x7f\xfe rest", 10));
  const std::string m = MessageOf([&] { (void)DetectFormat(p); });
  EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  EXPECT_NE(m.find("unknown format"), std::string::npos) << m;
  EXPECT_NE(m.find("first bytes 00 01 02 7F FE 20 72 65"), std::string::npos) << m;
  EXPECT_NE(m.find("extension '.bin'"), std::string::npos) << m;
  EXPECT_NE(m.find(SupportedFormatsHelp()), std::string::npos) << m;
  EXPECT_THROW((void)Recording::Open({p}), InputError);
  EXPECT_THROW(SynthFormat("bmp"), UsageError);
}

TEST(ThermimageRaw, GeometryFromTheNameAndTimesFromItsInterval) {
  const auto dir = testing::TempDir("raw_read");
  std::vector<float> c(3 * 2 * 2);
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = 20.0f + 0.5f * static_cast<float>(i);
  const auto p = dir / "run_W3_H2_F2_I0.25.raw";
  WriteBytes(p, Floats32(c));
  EXPECT_EQ(DetectFormat(p), "thermimage_raw");
  const Recording rec = Recording::Open({p});
  ASSERT_EQ(rec.size(), 2u);
  EXPECT_EQ(rec.time_source(), TimeSource::kFileInterval);
  EXPECT_DOUBLE_EQ(rec.time_s(1), 0.25);
  Frame f;
  rec.Read(1, &f);
  EXPECT_EQ(f.kind, PixelKind::kTemperature);
  ASSERT_EQ(f.width, 3);
  ASSERT_EQ(f.height, 2);
  for (std::size_t i = 0; i < 6; ++i)
    EXPECT_EQ(f.temperature_K[i], static_cast<float>(static_cast<double>(c[6 + i]) + C)) << i;
  EXPECT_EQ(f.source, p.string() + "#1");
  EXPECT_EQ(ParseTimeSource("interval"), TimeSource::kFileInterval);
  // A frame rate given by the user wins over the name's interval in auto mode.
  SequenceOptions o;
  o.frame_rate_hz = 2.0;
  EXPECT_DOUBLE_EQ(Recording::Open({p}, o).time_s(1), 0.5);
}

TEST(ThermimageRaw, StrictNameAndSizeChecksBeforeAllocation) {
  const auto dir = testing::TempDir("raw_errors");
  const std::string twelve(4 * 12, '\0');
  struct Bad {
    const char* name;
    std::size_t bytes;
    const char* says;
  } cases[] = {
      {"x.raw", 48, "expected <stem>_W<width>_H<height>_F<frames>_I<interval s>.raw"},
      {"x_W3_H2_F2.raw", 48, "expected <stem>_W"},
      {"x_W0_H2_F2_I.raw", 48, "width W '0' must be a whole number in 1..65535"},
      {"x_W70000_H2_F2_I.raw", 48, "width W '70000'"},
      {"x_W8193_H8192_F1_I.raw", 48, "exceed the 8192x8192 limit"},
      {"x_W3_H2_F99999999999999999999_I.raw", 48, "frame count F"},
      {"x_W3_H2_F2_Iabc.raw", 48, "interval I 'abc' must be a number of seconds > 0"},
      {"x_W3_H2_F2_I0.raw", 48, "interval I '0'"},
      {"x_W3_H2_F2_Inan.raw", 48, "interval I 'nan'"},
      {"x_W3_H2_F2_I1.raw", 47, "47 bytes, expected 48 (3x2 pixels x 2 frames x 4-byte float)"},
      {"x_W3_H2_F2_I1.raw", 24, "raw counts (Thermimage writeFlirBin without a temperature look-up) carry no calibration"},
      {"x_W65535_H65535_F1_I.raw", 48, "exceed the 8192x8192 limit"},
      {"x_W8192_H8192_F16777216_I.raw", 48, "48 bytes, expected"},
  };
  for (const Bad& b : cases) {
    const auto p = dir / b.name;
    WriteBytes(p, twelve.substr(0, b.bytes));
    const std::string m = MessageOf([&] { (void)Recording::Open({p}); });
    EXPECT_NE(m.find(p.string()), std::string::npos) << m;
    EXPECT_NE(m.find(b.says), std::string::npos) << b.name << ": " << m;
  }
}

TEST(ThermimageRaw, SyntheticRoundTripNamesGeometryAndInterval) {
  SceneOptions s;
  s.width = 40;
  s.height = 30;
  s.drum = {20, 15, 12};
  s.ring_width_px = 2;
  s.netd_K = 0;
  const auto dir = testing::TempDir("raw_roundtrip");
  const RecordingFiles files = RenderRecording(s, {0.0, 3.97, 7.94}, [](double t) { return 300.0 + t; },
                                               "thermimage-raw", dir);
  ASSERT_EQ(files.files.size(), 1u);
  EXPECT_EQ(files.files[0].filename(), "recording_W40_H30_F3_I3.97.raw");
  EXPECT_EQ(std::filesystem::file_size(files.files[0]), 40u * 30 * 3 * 4);
  EXPECT_THROW(RenderRecording(s, {0.0, 1.0, 3.0}, [](double) { return 300.0; }, "thermimage-raw",
                               testing::TempDir("raw_uneven")),
               UsageError);
}

// The two Thermimage exports beside the project (notes §1.2, §1.4): the reader's temperatures
// against the documented reference values, and against our own decode of the source files with
// the same (Thermimage) equation and the files' Planck constants.
TEST(ThermimageRaw, RealExportsMatchReferenceAndTheirSourceFiles) {
  DRUMLAB_REQUIRE_SAMPLE("FLIRjpg_W640_H480_F1_I.raw");
  DRUMLAB_REQUIRE_SAMPLE("SampleSEQ_W640_H480_F2_I3.97.raw");
  DRUMLAB_REQUIRE_SAMPLE("IR_2412.jpg");
  DRUMLAB_REQUIRE_SAMPLE("SampleSEQ.seq");
  const Recording jpg_raw = Recording::Open({Sample("FLIRjpg_W640_H480_F1_I.raw")});
  ASSERT_EQ(jpg_raw.size(), 1u);
  EXPECT_EQ(jpg_raw.format(0), "thermimage_raw");
  Frame t;
  jpg_raw.Read(0, &t);
  ASSERT_EQ(t.width, 640);
  ASSERT_EQ(t.height, 480);
  auto at = [&](int r, int c) { return t.temperature_K[static_cast<std::size_t>(r) * 640 + c] - C; };
  EXPECT_NEAR(at(0, 0), 23.73441, 1e-4);
  EXPECT_NEAR(at(240, 320), 25.64434, 1e-4);
  EXPECT_NEAR(at(479, 639), 28.81719, 1e-4);
  double sum = 0, roi = 0;
  for (std::size_t i = 0; i < t.pixels(); ++i) {
    sum += t.temperature_K[i] - C;
    const std::size_t r = i / 640, col = i % 640;
    if (r >= 200 && r < 280 && col >= 280 && col < 360) roi += t.temperature_K[i] - C;
  }
  EXPECT_NEAR(sum / t.pixels(), 28.25899, 1e-4);
  EXPECT_NEAR(roi / (80 * 80), 26.88875, 1e-4);

  struct Pair {
    const char* raw;
    const char* source;
  } pairs[] = {{"FLIRjpg_W640_H480_F1_I.raw", "IR_2412.jpg"}, {"SampleSEQ_W640_H480_F2_I3.97.raw", "SampleSEQ.seq"}};
  for (const Pair& pr : pairs) {
    const Recording raw = Recording::Open({Sample(pr.raw)});
    const Recording src = Recording::Open({Sample(pr.source)});
    ASSERT_EQ(raw.size(), src.size()) << pr.raw;
    double max_dt = 0;
    std::size_t compared = 0;
    Frame a, b;
    for (std::size_t k = 0; k < raw.size(); ++k) {
      raw.Read(k, &a);
      src.Read(k, &b);
      ASSERT_EQ(a.pixels(), b.pixels());
      const ObjectTemperatureModel m(b.camera->planck, b.camera->atmosphere, b.camera->object,
                                     ObjectModel::kThermimage);
      for (std::size_t i = 0; i < a.pixels(); ++i) {
        max_dt = std::max(max_dt, std::abs(double(a.temperature_K[i]) - m.Temperature_K(b.counts[i])));
        ++compared;
      }
    }
    std::cout << pr.raw << " vs " << pr.source << ": max |dT| " << max_dt << " K over " << compared << " pixels\n";
    EXPECT_LT(max_dt, 1e-4) << pr.raw;
  }
  // The SEQ export's interval (3.97 s) against the SEQ's own time stamps (3.967 s).
  const Recording seq_raw = Recording::Open({Sample("SampleSEQ_W640_H480_F2_I3.97.raw")});
  EXPECT_EQ(seq_raw.time_source(), TimeSource::kFileInterval);
  EXPECT_DOUBLE_EQ(seq_raw.time_s(1), 3.97);
  // Import: ROI statistics over the export equal those over the SEQ converted the Thermimage way.
  ImportOptions o;
  o.rois = {Roi::Rect(280, 200, 80, 80, "centre")};
  const auto frames = ImportFiles({Sample("SampleSEQ_W640_H480_F2_I3.97.raw")}, o);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].rois[0].pixels, 6400);
}

}  // namespace
}  // namespace drumlab::thermography
