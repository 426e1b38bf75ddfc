#include "png16.h"

#include <libdeflate.h>

#include <cstdlib>
#include <cstring>
#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace drumlab::thermography::detail {

namespace {

constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
constexpr std::size_t kBytesPerPixel = 2;

// Chunk walk shared by ParsePng16 and DecodePng16; with `idat` the IDAT data are gathered into it
// (offset of the first IDAT chunk's data in `first_idat`).
PngInfo Walk(const ByteView& v0, std::uint64_t max_pixels, std::string_view keyword, std::vector<std::uint8_t>* idat,
             std::uint64_t* first_idat) {
  ByteView v = v0;
  v.set_big_endian(true);
  v.Require(0, 8, "PNG signature");
  if (std::memcmp(v.data(), kSignature, 8) != 0) Fail(v.file(), v.base(), "expected the PNG signature 89 50 4E 47 0D 0A 1A 0A");
  v.Require(8, 8 + 13 + 4, "PNG IHDR chunk");
  if (v.U32(8, "PNG IHDR length") != 13 || std::memcmp(v.data() + 12, "IHDR", 4) != 0)
    Fail(v.file(), v.base() + 8, "expected the 13-byte PNG IHDR chunk first");
  PngInfo info;
  const std::uint64_t w = v.U32(16, "PNG IHDR width"), h = v.U32(20, "PNG IHDR height");
  if (w == 0 || h == 0 || w * h > max_pixels)
    Fail(v.file(), v.base() + 16, "PNG image of " + std::to_string(w) + "x" + std::to_string(h) +
                                      " pixels is empty or exceeds the size limit of " + std::to_string(max_pixels));
  if (v.U8(24, "PNG bit depth") != 16 || v.U8(25, "PNG colour type") != 0)
    Fail(v.file(), v.base() + 24, "expected a 16-bit greyscale PNG (bit depth 16, colour type 0), got bit depth " +
                                      std::to_string(v.data()[24]) + ", colour type " + std::to_string(v.data()[25]));
  if (v.data()[26] != 0 || v.data()[27] != 0)
    Fail(v.file(), v.base() + 26, "expected PNG compression method 0 and filter method 0");
  if (v.data()[28] > 1) Fail(v.file(), v.base() + 28, "expected PNG interlace method 0 or 1, got " + std::to_string(v.data()[28]));
  info.width = static_cast<int>(w);
  info.height = static_cast<int>(h);
  info.interlaced = v.data()[28] == 1;
  if (idat) idat->clear();
  bool found_text = false;
  std::size_t pos = 8;
  for (;;) {
    const std::uint32_t len = v.U32(pos, "PNG chunk length");
    if (len > 0x7fffffffu) Fail(v.file(), v.base() + pos, "PNG chunk length above 2^31 - 1");
    v.Require(pos + 4, std::size_t{len} + 8, "PNG chunk type, data and CRC");
    const std::uint8_t* type = v.data() + pos + 4;
    const std::uint32_t stored = v.U32(pos + 8 + len, "PNG chunk CRC");
    if (libdeflate_crc32(0, type, std::size_t{len} + 4) != stored)
      Fail(v.file(), v.base() + pos + 8 + len,
           "CRC of the PNG " + std::string(reinterpret_cast<const char*>(type), 4) + " chunk at offset " +
               std::to_string(v.base() + pos) + " does not match its data (corrupt file)");
    if (std::memcmp(type, "IDAT", 4) == 0 && idat) {
      if (idat->empty()) *first_idat = v.base() + pos + 8;
      idat->insert(idat->end(), type + 4, type + 4 + len);
    } else if (!keyword.empty() && !found_text && std::memcmp(type, "tEXt", 4) == 0) {
      const std::string_view data(reinterpret_cast<const char*>(type + 4), len);
      const std::size_t nul = data.find('\0');
      if (nul != std::string_view::npos && data.substr(0, nul) == keyword) {
        info.text.assign(data.substr(nul + 1));
        found_text = true;
      }
    }
    if (std::memcmp(type, "IEND", 4) == 0) break;
    pos += 12 + std::size_t{len};
  }
  return info;
}

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

libdeflate_decompressor* ThreadDecompressor() {
  thread_local std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> d(libdeflate_alloc_decompressor());
  return d.get();
}

inline std::uint8_t Paeth(int a, int b, int c) {
  const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
  if (pa <= pb && pa <= pc) return static_cast<std::uint8_t>(a);
  return static_cast<std::uint8_t>(pb <= pc ? b : c);
}

// Reverses one row's filter in place; `prior` is the previous unfiltered row (zeros for the first),
// n = 2 * width. Sub, Average and Paeth depend on the pixel to the left: its two bytes are carried
// in registers (hi, lo) instead of being re-read from the row just written, which would put a
// store-to-load round trip on that dependency chain. Returns false for an unknown filter type.
bool Unfilter(std::uint8_t type, std::uint8_t* row, const std::uint8_t* prior, std::size_t n) {
  auto u8 = [](int v) { return static_cast<std::uint8_t>(v); };
  int hi = 0, lo = 0;  // the pixel to the left (0 left of the first)
  switch (type) {
    case 0: return true;
    case 1:
      for (std::size_t i = 0; i < n; i += 2) {
        row[i] = u8(hi = u8(row[i] + hi));
        row[i + 1] = u8(lo = u8(row[i + 1] + lo));
      }
      return true;
    case 2:
      for (std::size_t i = 0; i < n; ++i) row[i] = u8(row[i] + prior[i]);
      return true;
    case 3:
      for (std::size_t i = 0; i < n; i += 2) {
        row[i] = u8(hi = u8(row[i] + ((hi + prior[i]) >> 1)));
        row[i + 1] = u8(lo = u8(row[i + 1] + ((lo + prior[i + 1]) >> 1)));
      }
      return true;
    case 4: {
      int hi_up_left = 0, lo_up_left = 0;
      for (std::size_t i = 0; i < n; i += 2) {
        row[i] = u8(hi = u8(row[i] + Paeth(hi, prior[i], hi_up_left)));
        row[i + 1] = u8(lo = u8(row[i + 1] + Paeth(lo, prior[i + 1], lo_up_left)));
        hi_up_left = prior[i];
        lo_up_left = prior[i + 1];
      }
      return true;
    }
    default: return false;
  }
}

// The Average filter of two consecutive rows at once (`second` below `first`, whose unfiltered
// bytes are its prior row), carrying the left pixels in registers as Unfilter does.
void UnfilterAveragePair(std::uint8_t* first, std::uint8_t* second, const std::uint8_t* prior, std::size_t n) {
  int hi0 = 0, lo0 = 0, hi1 = 0, lo1 = 0;
  for (std::size_t i = 0; i < n; i += 2) {
    hi0 = static_cast<std::uint8_t>(first[i] + ((hi0 + prior[i]) >> 1));
    lo0 = static_cast<std::uint8_t>(first[i + 1] + ((lo0 + prior[i + 1]) >> 1));
    hi1 = static_cast<std::uint8_t>(second[i] + ((hi1 + hi0) >> 1));
    lo1 = static_cast<std::uint8_t>(second[i + 1] + ((lo1 + lo0) >> 1));
    first[i] = static_cast<std::uint8_t>(hi0);
    first[i + 1] = static_cast<std::uint8_t>(lo0);
    second[i] = static_cast<std::uint8_t>(hi1);
    second[i + 1] = static_cast<std::uint8_t>(lo1);
  }
}

void DecodeWithOpenCv(const ByteView& v, const PngInfo& info, PngSampleOrder order, std::vector<std::uint16_t>* counts) {
  cv::Mat img;
  try {
    img = cv::imdecode(cv::Mat(1, static_cast<int>(v.size()), CV_8UC1, const_cast<std::uint8_t*>(v.data())),
                       cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    Fail(v.file(), v.base(), std::string("corrupt interlaced PNG: ") + e.what());
  }
  if (img.empty() || img.type() != CV_16UC1 || img.cols != info.width || img.rows != info.height)
    Fail(v.file(), v.base(), "corrupt interlaced PNG: OpenCV could not decode it as the 16-bit grey image IHDR states");
  counts->resize(static_cast<std::size_t>(info.width) * info.height);
  for (int y = 0; y < img.rows; ++y) {
    const std::uint16_t* row = img.ptr<std::uint16_t>(y);
    std::uint16_t* out = counts->data() + static_cast<std::size_t>(y) * info.width;
    if (order == PngSampleOrder::kBigEndian) {
      std::memcpy(out, row, static_cast<std::size_t>(info.width) * 2);
    } else {
      for (int x = 0; x < info.width; ++x) out[x] = static_cast<std::uint16_t>(row[x] << 8 | row[x] >> 8);
    }
  }
}

}  // namespace

PngInfo ParsePng16(const ByteView& v, std::uint64_t max_pixels, std::string_view keyword) {
  return Walk(v, max_pixels, keyword, nullptr, nullptr);
}

PngInfo DecodePng16(const ByteView& v, std::uint64_t max_pixels, PngSampleOrder order,
                    std::vector<std::uint16_t>* counts, std::string_view keyword) {
  thread_local std::vector<std::uint8_t> idat;
  thread_local std::vector<std::uint8_t> rows;  // inflated: per row one filter byte + 2 * width bytes
  thread_local std::vector<std::uint8_t> zero_row;
  std::uint64_t first_idat = 0;
  const PngInfo info = Walk(v, max_pixels, keyword, &idat, &first_idat);
  if (info.interlaced) {
    DecodeWithOpenCv(v, info, order, counts);
    return info;
  }
  if (idat.empty()) Fail(v.file(), v.base(), "PNG has no IDAT chunk (no pixel data)");
  const std::size_t w = static_cast<std::size_t>(info.width), h = static_cast<std::size_t>(info.height);
  const std::size_t stride = w * kBytesPerPixel;
  const std::size_t expected = h * (stride + 1);
  rows.resize(expected);
  libdeflate_decompressor* d = ThreadDecompressor();
  if (!d) throw std::bad_alloc();
  std::size_t inflated = 0;
  switch (libdeflate_zlib_decompress(d, idat.data(), idat.size(), rows.data(), rows.size(), &inflated)) {
    case LIBDEFLATE_SUCCESS: break;
    case LIBDEFLATE_INSUFFICIENT_SPACE:
      Fail(v.file(), first_idat, "PNG IDAT data inflate to more than the " + std::to_string(expected) + " bytes of " +
                                     std::to_string(h) + " rows of 1 + " + std::to_string(stride) + " bytes");
    default: Fail(v.file(), first_idat, "corrupt zlib stream in the PNG IDAT data (inflate failed or Adler-32 mismatch)");
  }
  if (inflated != expected)
    Fail(v.file(), first_idat, "PNG IDAT data inflate to " + std::to_string(inflated) + " bytes, expected " +
                                   std::to_string(expected) + " (" + std::to_string(h) + " rows of 1 + " +
                                   std::to_string(stride) + " bytes; truncated?)");
  zero_row.assign(stride, 0);
  counts->resize(w * h);
  const std::uint8_t* prior = zero_row.data();
  const int hi = order == PngSampleOrder::kBigEndian ? 0 : 1;
  for (std::size_t y = 0; y < h;) {
    std::uint8_t* row = rows.data() + y * (stride + 1);
    std::uint8_t* next = row + stride + 1;
    // Two Average rows in a row (libpng's usual choice for noisy thermal images) are reversed
    // together: twice the independent dependency chains for the same loop.
    const std::size_t done = y + 1 < h && row[0] == 3 && next[0] == 3 ? 2 : 1;
    if (done == 2) UnfilterAveragePair(row + 1, next + 1, prior, stride);
    else if (!Unfilter(row[0], row + 1, prior, stride))
      Fail(v.file(), first_idat, "PNG row " + std::to_string(y) + " has filter type " + std::to_string(row[0]) +
                                     ", expected 0..4 (None, Sub, Up, Average, Paeth)");
    for (std::size_t k = 0; k < done; ++k) {
      const std::uint8_t* px = row + 1 + k * (stride + 1);
      std::uint16_t* out = counts->data() + (y + k) * w;
      for (std::size_t x = 0; x < w; ++x)
        out[x] = static_cast<std::uint16_t>(px[2 * x + hi] << 8 | px[2 * x + 1 - hi]);
      prior = px;
    }
    y += done;
  }
  return info;
}

}  // namespace drumlab::thermography::detail
