// The libdeflate PNG reader (png16.cpp) against OpenCV/libpng, bit for bit: files OpenCV writes
// at every zlib level, files written here with each of the five row filters forced, an Adam7 file
// (OpenCV fallback), the real sample frames in PNG form; and its errors.
#include <libdeflate.h>

#include <random>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "drumlab/core/errors.h"
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/writers.h"
#include "png16.h"
#include "test_data.h"

namespace drumlab::thermography {
namespace {

using Bytes = std::vector<std::uint8_t>;
using detail::PngSampleOrder;

constexpr std::uint64_t kLimit = 1u << 26;

// A smooth thermal-like scene plus sensor noise: gives libpng's adaptive filter choice a mix.
std::vector<std::uint16_t> Scene(int w, int h, std::uint32_t seed, double noise_counts) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise_counts);
  std::vector<std::uint16_t> c(static_cast<std::size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      c[static_cast<std::size_t>(y) * w + x] = static_cast<std::uint16_t>(
          std::clamp(18000.0 + 900.0 * std::sin(0.05 * x) * std::cos(0.07 * y) + 40.0 * y + n(rng), 0.0, 65535.0));
  return c;
}

Bytes EncodeWithOpenCv(const std::vector<std::uint16_t>& c, int w, int h, std::vector<int> params) {
  cv::Mat img(h, w, CV_16UC1, const_cast<std::uint16_t*>(c.data()));
  Bytes png;
  EXPECT_TRUE(cv::imencode(".png", img, png, params));
  return png;
}

std::vector<std::uint16_t> DecodeWithOpenCv(const Bytes& png) {
  const cv::Mat img = cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8UC1, const_cast<std::uint8_t*>(png.data())),
                                   cv::IMREAD_UNCHANGED);
  EXPECT_EQ(img.type(), CV_16UC1);
  std::vector<std::uint16_t> c(img.total());
  for (int y = 0; y < img.rows; ++y)
    std::memcpy(c.data() + static_cast<std::size_t>(y) * img.cols, img.ptr<std::uint16_t>(y), img.cols * 2u);
  return c;
}

std::vector<std::uint16_t> Decode(const Bytes& png, PngSampleOrder order = PngSampleOrder::kBigEndian) {
  std::vector<std::uint16_t> c;
  detail::DecodePng16(detail::ByteView(png, "test.png"), kLimit, order, &c);
  return c;
}

void PutChunk(Bytes* out, const char* type, const Bytes& data) {
  const std::uint32_t n = static_cast<std::uint32_t>(data.size());
  for (int s = 24; s >= 0; s -= 8) out->push_back(static_cast<std::uint8_t>(n >> s));
  const std::size_t start = out->size();
  out->insert(out->end(), type, type + 4);
  out->insert(out->end(), data.begin(), data.end());
  const std::uint32_t crc = libdeflate_crc32(0, out->data() + start, out->size() - start);
  for (int s = 24; s >= 0; s -= 8) out->push_back(static_cast<std::uint8_t>(crc >> s));
}

// A PNG built from already filtered rows (filter byte + 2w bytes each), zlib level 6, IDAT split
// into 8192-byte chunks as libpng writes them.
Bytes WrapPng(int w, int h, const Bytes& filtered, std::uint8_t interlace = 0) {
  Bytes png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  Bytes ihdr(13, 0);
  for (int i = 0; i < 4; ++i) {
    ihdr[i] = static_cast<std::uint8_t>(w >> (24 - 8 * i));
    ihdr[4 + i] = static_cast<std::uint8_t>(h >> (24 - 8 * i));
  }
  ihdr[8] = 16;
  ihdr[12] = interlace;
  PutChunk(&png, "IHDR", ihdr);
  libdeflate_compressor* c = libdeflate_alloc_compressor(detail::kPngZlibLevel);
  Bytes z(libdeflate_zlib_compress_bound(c, filtered.size()));
  z.resize(libdeflate_zlib_compress(c, filtered.data(), filtered.size(), z.data(), z.size()));
  libdeflate_free_compressor(c);
  for (std::size_t off = 0; off < z.size(); off += 8192)
    PutChunk(&png, "IDAT", Bytes(z.begin() + static_cast<std::ptrdiff_t>(off),
                                 z.begin() + static_cast<std::ptrdiff_t>(std::min(z.size(), off + 8192))));
  PutChunk(&png, "IEND", {});
  return png;
}

int PaethPredictor(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

// Rows get filter types 0 1 2 3 3 4 0 1 ... (two Average rows in a row take the reader's paired
// path); the encoder side of PNG spec section 9.2.
Bytes FilterRows(const std::vector<std::uint16_t>& c, int w, int h) {
  const std::size_t stride = 2u * w;
  Bytes raw(stride * h), out;
  for (std::size_t i = 0; i < c.size(); ++i) {
    raw[2 * i] = static_cast<std::uint8_t>(c[i] >> 8);
    raw[2 * i + 1] = static_cast<std::uint8_t>(c[i]);
  }
  for (int y = 0; y < h; ++y) {
    constexpr std::uint8_t kTypes[] = {0, 1, 2, 3, 3, 4};
    const std::uint8_t type = kTypes[y % 6];
    out.push_back(type);
    for (std::size_t i = 0; i < stride; ++i) {
      const int x = raw[y * stride + i];
      const int a = i >= 2 ? raw[y * stride + i - 2] : 0;
      const int b = y > 0 ? raw[(y - 1) * stride + i] : 0;
      const int cc = y > 0 && i >= 2 ? raw[(y - 1) * stride + i - 2] : 0;
      const int pred = type == 0 ? 0 : type == 1 ? a : type == 2 ? b : type == 3 ? (a + b) / 2 : PaethPredictor(a, b, cc);
      out.push_back(static_cast<std::uint8_t>(x - pred));
    }
  }
  return out;
}

TEST(Png16, EqualsOpenCvAtEveryZlibLevelAndSize) {
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{1, 1}, {3, 7}, {17, 5}, {640, 480}}) {
    const auto c = Scene(w, h, static_cast<std::uint32_t>(w * h), 3.0);
    for (int level = 0; level <= 9; level += w == 640 ? 3 : 1) {
      const Bytes png = EncodeWithOpenCv(c, w, h, {cv::IMWRITE_PNG_COMPRESSION, level});
      EXPECT_EQ(Decode(png), DecodeWithOpenCv(png)) << w << "x" << h << " level " << level;
      EXPECT_EQ(Decode(png), c);
    }
    const Bytes fast = EncodeWithOpenCv(c, w, h, {});  // OpenCV's own default: Sub filter, level 1, RLE
    EXPECT_EQ(Decode(fast), c) << w << "x" << h;
  }
}

TEST(Png16, EveryRowFilterTypeAndByteSwappedSamples) {
  const int w = 61, h = 23;
  const auto c = Scene(w, h, 7, 200.0);
  const Bytes png = WrapPng(w, h, FilterRows(c, w, h));
  EXPECT_EQ(DecodeWithOpenCv(png), c);  // the hand-made file is valid for libpng too
  EXPECT_EQ(Decode(png), c);
  const auto swapped = Decode(png, PngSampleOrder::kByteSwapped);
  for (std::size_t i = 0; i < c.size(); ++i)
    ASSERT_EQ(swapped[i], static_cast<std::uint16_t>(c[i] << 8 | c[i] >> 8)) << i;
}

TEST(Png16, InterlacedGoesThroughOpenCv) {
  const int w = 13, h = 11;
  const auto c = Scene(w, h, 3, 50.0);
  // Adam7 passes (x0, y0, dx, dy), each a sub-image of unfiltered rows (PNG spec section 8.2).
  const int passes[7][4] = {{0, 0, 8, 8}, {4, 0, 8, 8}, {0, 4, 4, 8}, {2, 0, 4, 4}, {0, 2, 2, 4}, {1, 0, 2, 2}, {0, 1, 1, 2}};
  Bytes rows;
  for (const auto& p : passes) {
    if (p[0] >= w || p[1] >= h) continue;
    for (int y = p[1]; y < h; y += p[3]) {
      rows.push_back(0);
      for (int x = p[0]; x < w; x += p[2]) {
        rows.push_back(static_cast<std::uint8_t>(c[y * w + x] >> 8));
        rows.push_back(static_cast<std::uint8_t>(c[y * w + x]));
      }
    }
  }
  std::vector<std::uint16_t> out;
  const auto info = detail::DecodePng16(detail::ByteView(WrapPng(w, h, rows, 1), "adam7.png"), kLimit,
                                        PngSampleOrder::kBigEndian, &out);
  EXPECT_TRUE(info.interlaced);
  EXPECT_EQ(out, c);
}

TEST(Png16, ErrorsNameFileOffsetAndWhatWasExpected) {
  const int w = 40, h = 30;
  const auto c = Scene(w, h, 5, 3.0);
  const Bytes good = EncodeWithOpenCv(c, w, h, {cv::IMWRITE_PNG_COMPRESSION, 6});
  auto message = [](const Bytes& b) {
    try {
      std::vector<std::uint16_t> out;
      detail::DecodePng16(detail::ByteView(b, "bad.png"), kLimit, PngSampleOrder::kBigEndian, &out);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // A flipped bit in the compressed data: the IDAT CRC catches it, at the CRC's offset.
  Bytes flipped = good;
  flipped[60] ^= 0x10;
  const std::string crc = message(flipped);
  EXPECT_NE(crc.find("bad.png: offset "), std::string::npos) << crc;
  EXPECT_NE(crc.find("CRC of the PNG IDAT chunk"), std::string::npos) << crc;
  // Every truncation is an InputError naming the file (never a crash).
  for (std::size_t n = 0; n < good.size(); n += 7) {
    const std::string m = message(Bytes(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n)));
    EXPECT_EQ(m.rfind("bad.png: offset ", 0), 0u) << n << ": " << m;
  }
  // Valid chunks, wrong content: an unknown filter type, a stream one row short.
  Bytes rows = FilterRows(c, w, h);
  rows[5 * (2 * w + 1)] = 9;  // after the Average pair of rows 3 and 4
  const std::string filter = message(WrapPng(w, h, rows));
  EXPECT_NE(filter.find("PNG row 5 has filter type 9, expected 0..4"), std::string::npos) << filter;
  const std::string shortm = message(WrapPng(w, h + 1, FilterRows(c, w, h)));
  EXPECT_NE(shortm.find("inflate to " + std::to_string(h * (2 * w + 1)) + " bytes, expected"), std::string::npos)
      << shortm;
  // Not 16-bit grey: named, before any pixel is decoded.
  cv::Mat rgb(4, 4, CV_8UC3, cv::Scalar(1, 2, 3));
  Bytes colour;
  cv::imencode(".png", rgb, colour);
  EXPECT_NE(message(colour).find("expected a 16-bit greyscale PNG"), std::string::npos);
}

// The real sample frames hold raw little-endian pixels (no sample file has a PNG payload): their
// counts written as FLIR's byte-swapped PNG payload must come back identical, and the payload
// decode must equal OpenCV's.
TEST(Png16, RealSampleCountsThroughFlirPngPayload) {
  DRUMLAB_REQUIRE_SAMPLE("IR_2412.jpg");
  DRUMLAB_REQUIRE_SAMPLE("SampleSEQ.seq");
  std::vector<Frame> frames = {ReadFlirJpeg(testing::Sample("IR_2412.jpg"))};
  const MultiFrameFile seq = MultiFrameFile::Open(testing::Sample("SampleSEQ.seq"));
  for (std::size_t i = 0; i < seq.size(); ++i) frames.push_back(seq.Read(i));
  for (const Frame& f : frames) {
    const std::string jpg = EncodeFlirJpeg(f, RawEncoding::kPng);
    const Frame back = DecodeFlirJpeg(Bytes(jpg.begin(), jpg.end()), f.source + " as PNG payload");
    EXPECT_EQ(back.counts, f.counts) << f.source;
    // The same counts as a standard big-endian PNG, against libpng.
    const Bytes png = EncodeWithOpenCv(f.counts, f.width, f.height, {cv::IMWRITE_PNG_COMPRESSION, 6});
    EXPECT_EQ(Decode(png), DecodeWithOpenCv(png)) << f.source;
  }
}

}  // namespace
}  // namespace drumlab::thermography
