// The format table (thermography/src/formats/): every row complete and unique, the CMake list of
// format files and fuzz targets equal to the table, detection of every synthetic writer's output,
// unknown files refused with what was recognised.
#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"
#include "drumlab/thermography/formats.h"
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/synth.h"
#include "formats/format_table.h"
#include "test_data.h"

namespace drumlab::thermography {
namespace {

using detail::FormatTable;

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

}  // namespace
}  // namespace drumlab::thermography
