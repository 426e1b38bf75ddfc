// Truncated and corrupted files of every binary format give InputError (file, offset, what was
// expected), never a crash or another exception type.
#include <functional>
#include <random>

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/synth.h"
#include "drumlab/thermography/writers.h"
#include "test_data.h"

namespace drumlab::thermography {
namespace {

using Bytes = std::vector<std::uint8_t>;
using Decoder = std::function<void(const Bytes&)>;

struct Format {
  std::string name;
  Bytes bytes;
  Decoder decode;
};

std::vector<Format> Formats() {
  SceneOptions s;
  s.width = 48;
  s.height = 36;
  s.drum = {24, 18, 14};
  s.ring_width_px = 2;
  const Frame f0 = RenderFrame(s, 0.0, 305.0, 0).frame;
  const Frame f1 = RenderFrame(s, 1.0, 306.0, 1).frame;
  const auto dir = testing::TempDir("robust");
  std::vector<Frame> two = {f0, f1};
  WriteSeq(dir / "t.seq", two);
  WriteCsq(dir / "t.csq", two);
  WriteTLinearTiff(dir / "t.tiff", ToTemperatureLinear(f0, 0.01));
  WriteTLinearPng(dir / "t.png", ToTemperatureLinear(f0, 0.01));
  auto jpeg = [](const std::string& n) {
    return [n](const Bytes& b) { (void)DecodeFlirJpeg(b, n); };
  };
  auto multi = [](const std::string& n) {
    return [n](const Bytes& b) {
      const MultiFrameFile m = MultiFrameFile::FromBuffer(b, n);
      for (std::size_t i = 0; i < m.size(); ++i) (void)m.Read(i);
    };
  };
  auto image = [](const std::string& n) {
    return [n](const Bytes& b) { (void)DecodeTLinearImage(b, n); };
  };
  const std::string le = EncodeFlirJpeg(f0, RawEncoding::kLittleEndian);
  const std::string png = EncodeFlirJpeg(f0, RawEncoding::kPng);
  return {{"jpeg_le.jpg", Bytes(le.begin(), le.end()), jpeg("jpeg_le.jpg")},
          {"jpeg_png.jpg", Bytes(png.begin(), png.end()), jpeg("jpeg_png.jpg")},
          {"t.seq", testing::Bytes(dir / "t.seq"), multi("t.seq")},
          {"t.csq", testing::Bytes(dir / "t.csq"), multi("t.csq")},
          {"t.tiff", testing::Bytes(dir / "t.tiff"), image("t.tiff")},
          {"t.png", testing::Bytes(dir / "t.png"), image("t.png")}};
}

// Runs `decode`; returns "" on success, the InputError message, or fails the test on anything else.
std::string Outcome(const Format& f, const Bytes& b) {
  try {
    f.decode(b);
    return "";
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << f.name << ": unexpected exception type: " << e.what();
    return "?";
  }
}

TEST(Robustness, IntactFilesDecode) {
  for (const Format& f : Formats()) EXPECT_EQ(Outcome(f, f.bytes), "") << f.name;
}

TEST(Robustness, TruncationGivesInputErrorWithFileAndOffset) {
  for (const Format& f : Formats()) {
    int errors = 0;
    for (int k = 0; k < 64; ++k) {
      const std::size_t cut = f.bytes.size() * k / 64;
      const Bytes b(f.bytes.begin(), f.bytes.begin() + static_cast<std::ptrdiff_t>(cut));
      const std::string msg = Outcome(f, b);
      if (msg.empty()) continue;  // e.g. a JPEG cut inside its visible layer, a SEQ at a frame boundary
      ++errors;
      EXPECT_NE(msg.find(f.name), std::string::npos) << msg;
    }
    EXPECT_GE(errors, 32) << f.name;
    // Cut in the middle of the pixel data: always an error, naming the offset.
    const Bytes half(f.bytes.begin(), f.bytes.begin() + static_cast<std::ptrdiff_t>(f.bytes.size() * 2 / 3));
    const std::string msg = Outcome(f, half);
    EXPECT_FALSE(msg.empty()) << f.name;
    if (f.name.find(".seq") != std::string::npos || f.name.find(".csq") != std::string::npos ||
        f.name.find("jpeg") != std::string::npos) {
      EXPECT_NE(msg.find("offset"), std::string::npos) << msg;
    }
  }
}

TEST(Robustness, RandomCorruptionNeverCrashes) {
  std::mt19937 rng(12345);
  for (const Format& f : Formats()) {
    for (int trial = 0; trial < 150; ++trial) {
      Bytes b = f.bytes;
      const int flips = 1 + static_cast<int>(rng() % 8);
      // Half the trials hit the first 4 KiB (headers, directories, metadata).
      for (int k = 0; k < flips; ++k) {
        const std::size_t span = (trial % 2) ? b.size() : std::min<std::size_t>(b.size(), 4096);
        b[rng() % span] = static_cast<std::uint8_t>(rng());
      }
      (void)Outcome(f, b);
    }
  }
}

TEST(Robustness, SpecificMessages) {
  const auto fs = Formats();
  // SEQ: directory points past the end.
  Bytes seq = fs[2].bytes;
  seq.resize(seq.size() - 100);
  std::string m = Outcome(fs[2], seq);
  EXPECT_NE(m.find("t.seq: offset "), std::string::npos) << m;
  EXPECT_NE(m.find("extends past"), std::string::npos) << m;
  // SEQ: bad version in the first frame.
  seq = fs[2].bytes;
  seq[0x14] = 7;
  seq[0x15] = 0;
  m = Outcome(fs[2], seq);
  EXPECT_NE(m.find("offset 20: expected FFF version"), std::string::npos) << m;
  // JPEG without FLIR segments.
  const Bytes plain = {0xff, 0xd8, 0xff, 0xd9};
  m = Outcome(fs[0], plain);
  EXPECT_NE(m.find("no FLIR APP1 segment"), std::string::npos) << m;
  // Not a JPEG at all.
  m = Outcome(fs[0], Bytes{'G', 'I', 'F', '8'});
  EXPECT_NE(m.find("offset 0: expected JPEG start-of-image"), std::string::npos) << m;
  // Garbage after the last SEQ frame.
  seq = fs[2].bytes;
  for (int i = 0; i < 10; ++i) seq.push_back(0x55);
  m = Outcome(fs[2], seq);
  EXPECT_NE(m.find("not a frame"), std::string::npos) << m;
  // Zero padding after the last frame is accepted.
  seq = fs[2].bytes;
  seq.resize(seq.size() + 64, 0);
  EXPECT_EQ(Outcome(fs[2], seq), "");
}

TEST(Robustness, FuzzFindingsStayFixed) {
  // libFuzzer (tlinear_png): a tEXt chunk whose length runs 1.6 GB past the end made libpng
  // allocate for it; the chunk walk now rejects it before libpng sees the file.
  const auto fs = Formats();
  Bytes png = fs[5].bytes;
  const std::size_t text = 33;  // our tEXt chunk follows IHDR
  ASSERT_EQ(std::string(png.begin() + text + 4, png.begin() + text + 8), "tEXt");
  png[text] = 0x65;
  std::string m = Outcome(fs[5], png);
  EXPECT_NE(m.find("t.png: offset 37: truncated"), std::string::npos) << m;
  // Not 16-bit grey: refused before decoding.
  png = fs[5].bytes;
  png[25] = 2;
  m = Outcome(fs[5], png);
  EXPECT_NE(m.find("expected a 16-bit greyscale PNG"), std::string::npos) << m;
  // libFuzzer (csv): rows of quotes only gave a 0-column matrix and memcpy(nullptr, ...).
  EXPECT_THROW(ParseCsvMatrix("\"\"\"\n\"\n", "quotes.csv"), InputError);
}

TEST(Robustness, SpuriousFrameMarkerInsidePixelDataIsSkipped) {
  // A frame followed by padding whose bytes contain "FFF\0" but no valid header, then a frame.
  const auto fs = Formats();
  const Bytes& seq = fs[2].bytes;
  const MultiFrameFile m0 = MultiFrameFile::FromBuffer(seq, "x.seq");
  ASSERT_EQ(m0.size(), 2u);
  Bytes b(seq.begin(), seq.begin() + static_cast<std::ptrdiff_t>(m0.offsets()[1]));
  const Bytes junk = {1, 2, 'F', 'F', 'F', 0, 9, 9, 9, 9, 9, 9, 9, 9, 9, 9};
  b.insert(b.end(), junk.begin(), junk.end());
  b.insert(b.end(), seq.begin() + static_cast<std::ptrdiff_t>(m0.offsets()[1]), seq.end());
  const MultiFrameFile m = MultiFrameFile::FromBuffer(b, "y.seq");
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m.offsets()[1], m0.offsets()[1] + junk.size());
  EXPECT_EQ(m.Read(1).counts, m0.Read(1).counts);
}

TEST(Robustness, RealFilesTruncated) {
  DRUMLAB_REQUIRE_SAMPLE("IR_2412.jpg");
  DRUMLAB_REQUIRE_SAMPLE("SampleSEQ.seq");
  DRUMLAB_REQUIRE_SAMPLE("SampleCSQ.csq");
  Bytes jpg = testing::Bytes(testing::Sample("IR_2412.jpg"));
  jpg.resize(300000);
  try {
    (void)DecodeFlirJpeg(jpg, "IR_2412.jpg");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("IR_2412.jpg: offset"), std::string::npos) << e.what();
  }
  for (const char* name : {"SampleSEQ.seq", "SampleCSQ.csq"}) {
    Bytes b = testing::Bytes(testing::Sample(name));
    b.resize(b.size() - 5000);
    EXPECT_THROW(
        {
          const MultiFrameFile m = MultiFrameFile::FromBuffer(b, name);
          for (std::size_t i = 0; i < m.size(); ++i) (void)m.Read(i);
        },
        InputError)
        << name;
  }
}

}  // namespace
}  // namespace drumlab::thermography
