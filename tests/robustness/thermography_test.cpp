// Camera files and exports built to attack the readers: every bound is checked on the values the
// decoder will use, before it allocates, and every refusal names the file and where.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/thermography/import.h"
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/synth.h"
#include "drumlab/thermography/writers.h"
#include "fifo.h"

namespace drumlab::thermography {
namespace {

struct TiffEntry {
  std::uint16_t tag, type;
  std::uint32_t count, value;
};

// A little-endian TIFF: header, one IFD holding `entries` as given (duplicates and order
// included), then `pixel_bytes` zero bytes that StripOffsets (273) may point at (offset 0 is
// replaced by the data's offset).
std::vector<std::uint8_t> Tiff(std::vector<TiffEntry> entries, std::size_t pixel_bytes) {
  const std::uint32_t ifd = 8;
  const std::uint32_t data = ifd + 2 + 12 * static_cast<std::uint32_t>(entries.size()) + 4;
  std::vector<std::uint8_t> b = {'I', 'I', 42, 0};
  auto u16 = [&](std::uint32_t v) {
    b.push_back(static_cast<std::uint8_t>(v));
    b.push_back(static_cast<std::uint8_t>(v >> 8));
  };
  auto u32 = [&](std::uint32_t v) {
    u16(v & 0xffff);
    u16(v >> 16);
  };
  u32(ifd);
  u16(static_cast<std::uint32_t>(entries.size()));
  for (TiffEntry e : entries) {
    if (e.tag == 273 && e.value == 0) e.value = data;
    u16(e.tag);
    u16(e.type);
    u32(e.count);
    if (e.type == 3) {
      u16(e.value);
      u16(0);
    } else {
      u32(e.value);
    }
  }
  u32(0);
  b.resize(b.size() + pixel_bytes, 0);
  return b;
}

// A valid 16x8 single-channel 16-bit image but for the entries in `extra`, inserted after the
// entry at `at`.
std::vector<std::uint8_t> Tiff16x8(std::size_t at, const std::vector<TiffEntry>& extra, std::uint32_t spp = 1) {
  std::vector<TiffEntry> e = {{256, 4, 1, 16}, {257, 4, 1, 8},  {258, 3, 1, 16}, {259, 3, 1, 1},
                              {262, 3, 1, 1},  {273, 4, 1, 0},  {277, 3, 1, spp}, {278, 4, 1, 8},
                              {279, 4, 1, 16 * 8 * 2}};
  e.insert(e.begin() + static_cast<std::ptrdiff_t>(at), extra.begin(), extra.end());
  return Tiff(e, 16 * 8 * 2);
}

std::string DecodeError(const std::vector<std::uint8_t>& bytes) {
  try {
    (void)DecodeTLinearImage(bytes, "hostile.tiff");
  } catch (const InputError& e) {
    return e.what();
  }
  return "(decoded without an error)";
}

TEST(RobustnessTiff, TheHostileFilesBuilderMakesADecodableImage) {
  const Frame f = DecodeTLinearImage(Tiff16x8(0, {}), "ok.tiff");
  EXPECT_EQ(f.width, 16);
  EXPECT_EQ(f.height, 8);
}

TEST(RobustnessTiff, ADuplicatedImageWidthIsRefusedWithTheFileTagAndOffset) {
  // libtiff keeps the first of two ImageWidth tags: 8193 x 8192 pixels (134 MB) from a 300-byte
  // file when only the second one is checked.
  const std::string why = DecodeError(Tiff16x8(0, {{256, 4, 1, 8193}}));
  EXPECT_NE(why.find("hostile.tiff: offset 22: duplicate TIFF tag 256 (ImageWidth), first at offset 10"),
            std::string::npos)
      << why;
  // The same for the second copy after the first, and for the height.
  EXPECT_NE(DecodeError(Tiff16x8(1, {{256, 4, 1, 8193}})).find("duplicate TIFF tag 256"), std::string::npos);
  EXPECT_NE(DecodeError(Tiff16x8(1, {{257, 4, 1, 9000}})).find("duplicate TIFF tag 257 (ImageLength)"),
            std::string::npos);
  // Any tag: libtiff and this check must read the same values.
  EXPECT_NE(DecodeError(Tiff16x8(3, {{258, 3, 1, 8}})).find("duplicate TIFF tag 258"), std::string::npos);
}

TEST(RobustnessTiff, WhatTheDecoderAllocatesIsBoundedBeforeItRuns) {
  // Over the pixel limit, in the width or in tiles.
  EXPECT_NE(DecodeError(Tiff({{256, 4, 1, 100000}, {257, 4, 1, 100000}, {258, 3, 1, 16}}, 0))
                .find("100000x100000 pixels exceeds the 8192x8192 limit"),
            std::string::npos);
  EXPECT_NE(DecodeError(Tiff16x8(8, {{322, 4, 1, 65536}, {323, 4, 1, 65536}})).find("TIFF tile of 65536x65536"),
            std::string::npos);
  // A dimension that is not one SHORT or LONG value.
  EXPECT_NE(DecodeError(Tiff({{256, 4, 2, 16}, {257, 4, 1, 8}}, 0)).find("TIFF tag 256 (ImageWidth): expected one"),
            std::string::npos);
  EXPECT_NE(DecodeError(Tiff({{257, 4, 1, 8}}, 0)).find("no TIFF tag 256 (ImageWidth)"), std::string::npos);
  // Several samples per pixel multiply the buffer; only single-channel 16-bit images are read.
  EXPECT_NE(DecodeError(Tiff16x8(0, {}, 4)).find("expected a single-channel 16-bit"), std::string::npos);
}

namespace fs = std::filesystem;

fs::path TestDir(const std::string& name) {
  const fs::path dir = fs::path(DRUMLAB_BINARY_DIR) / "tests" / "robustness_tmp" /
                       ("thermography-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(RobustnessCameraFiles, AFifoIsRefusedWithoutBlockingWhateverItsName) {
  const fs::path dir = TestDir("fifo");
  for (const char* name : {"frame.jpg", "recording.seq", "export.csv"}) {
    SCOPED_TRACE(name);
    testing::MakeFifo(dir / name);
    const testing::FifoRead r =
        testing::ReadFifo(dir / name, [&] { (void)Recording::Open({dir / name}, SequenceOptions{}); });
    EXPECT_FALSE(r.blocked) << "reading a FIFO waited for a writer";
    EXPECT_EQ(r.error, (dir / name).string() + ": not a regular file (a FIFO)");
  }
  fs::remove_all(dir);
}

TEST(RobustnessCameraFiles, ADeviceIsRefusedBeforeReading) {
  try {
    (void)Recording::Open({"/dev/zero"}, SequenceOptions{});
    ADD_FAILURE() << "/dev/zero opened as a recording";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "/dev/zero: not a regular file (a character device)");
  }
}

TEST(RobustnessCameraFiles, NonUtf8CameraStringsReachTheJsonOutputsReplaced) {
  const fs::path dir = TestDir("utf8");
  SceneOptions scene;
  scene.width = 48;
  scene.height = 36;
  scene.drum = {24, 18, 14};
  scene.ring_width_px = 2;
  Frame f = RenderFrame(scene, 0.0, 305.0, 0).frame;
  ASSERT_TRUE(f.camera);
  f.camera->camera_model = "T1030sc\xFF";   // Latin-1 or garbage in a 32-byte field
  f.camera->lens_model = "FOL\xC0\xAF";     // an overlong '/'
  WriteFlirJpeg(dir / "frame.jpg", f);
  ImportOptions options;
  Roi roi;
  roi.x = roi.y = 10;
  roi.width = roi.height = 8;
  options.rois = {roi};
  ImportSummary summary;
  const std::vector<FrameResult> frames = ImportFiles({dir / "frame.jpg"}, options, &summary);
  // What `drumlab import` writes: summary.json, roi.h5 (the summary as an attribute).
  WriteJsonAtomically(dir / "summary.json", summary.ToJson(options));
  WriteImportHdf5(dir / "roi.h5", frames, options, summary);
  const auto j = nlohmann::json::parse(ReadFile(dir / "summary.json"));
  EXPECT_EQ(j["camera"]["camera_model"], "T1030sc\xEF\xBF\xBD");
  EXPECT_EQ(j["camera"]["lens_model"], "FOL\xEF\xBF\xBD\xEF\xBF\xBD");
  // The camera block also goes into the metadata of temperature-linear images.
  WriteTLinearTiff(dir / "frame.tiff", ToTemperatureLinear(f, 0.01));
  const std::string tiff = ReadFile(dir / "frame.tiff");
  const std::vector<std::uint8_t> bytes(tiff.begin(), tiff.end());
  EXPECT_EQ(DecodeTLinearImage(bytes, "frame.tiff").camera->camera_model, "T1030sc\xEF\xBF\xBD");
  fs::remove_all(dir);
}

std::string CsvError(const std::string& text, bool celsius = true) {
  ReadOptions options;
  options.csv_celsius = celsius;
  try {
    (void)ParseCsvMatrix(text, "m.csv", options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(read without an error)";
}

// Every CSV value is a temperature after the unit conversion: above 0 K, below 1e4 K, finite
// (1e308 used to overflow the float and vanish from the ROI, -300 °C became -26.85 K).
TEST(RobustnessCsv, ValuesThatAreNoTemperatureAreRefusedNamingLineAndColumn) {
  EXPECT_EQ(CsvError("20,21\n22,1e308\n"), "m.csv:2:4: value '1e308' °C is not a temperature above 0 K and below 10000 K");
  EXPECT_EQ(CsvError("20,21\n-300,22\n"), "m.csv:2:1: value '-300' °C is not a temperature above 0 K and below 10000 K");
  EXPECT_EQ(CsvError("20,inf\n"), "m.csv:1:4: value 'inf' °C is not a temperature above 0 K and below 10000 K");
  EXPECT_EQ(CsvError("20;nan\n"), "m.csv:1:4: value 'nan' °C is not a temperature above 0 K and below 10000 K");
  EXPECT_EQ(CsvError("300,0\n", false), "m.csv:1:5: value '0' K is not a temperature above 0 K and below 10000 K");
  EXPECT_EQ(CsvError("300,-0.0\n", false), "m.csv:1:5: value '-0.0' K is not a temperature above 0 K and below 10000 K");
  EXPECT_EQ(CsvError("300,12000\n", false),
            "m.csv:1:5: value '12000' K is not a temperature above 0 K and below 10000 K");
  // A first matrix row that is out of range is refused, not skipped as if it were a header line.
  EXPECT_EQ(CsvError("Frame;1\n-280;20\n20;20\n"),
            "m.csv:2:1: value '-280' °C is not a temperature above 0 K and below 10000 K");
  EXPECT_EQ(CsvError("-273.14,9726\n"), "(read without an error)");  // just inside both bounds
}

}  // namespace
}  // namespace drumlab::thermography
