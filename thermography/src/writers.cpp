#include "drumlab/thermography/writers.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bytes.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "fff.h"
#include "metadata.h"
#include "png16.h"

namespace drumlab::thermography {

using detail::PutU16;
using detail::PutU32;

namespace {

void RequireCounts(const Frame& f, PixelKind kind, const char* who) {
  if (f.kind != kind) throw UsageError(std::string(who) + ": frame must be " + ToString(kind) + ", got " + ToString(f.kind));
  if (f.width < 1 || f.height < 1 || f.width > 65535 || f.height > 65535 || f.counts.size() != f.pixels())
    throw UsageError(std::string(who) + ": frame size and pixel buffer do not match");
}

std::uint32_t Crc32(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0xffffffffu) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  for (std::size_t i = 0; i < n; ++i) crc = table[(crc ^ p[i]) & 0xff] ^ (crc >> 8);
  return crc;
}

}  // namespace

std::string EncodeFlirJpeg(const Frame& frame, RawEncoding encoding) {
  RequireCounts(frame, PixelKind::kRadiometric, "WriteFlirJpeg");
  if (!frame.camera) throw UsageError("WriteFlirJpeg: frame needs camera info (Planck constants)");
  if (encoding == RawEncoding::kJpegLs) throw UsageError("WriteFlirJpeg: JPEG-LS raw data is for CSQ only");
  const std::string fff = detail::EncodeFffFrame(frame, "drumlab", 100, /*big_endian_header=*/true, encoding);
  std::string out = "\xff\xd8";
  const std::size_t kChunk = 65535 - 2 - 8;  // segment length field counts itself
  const std::size_t chunks = (fff.size() + kChunk - 1) / kChunk;
  if (chunks > 256) throw UsageError("WriteFlirJpeg: FFF too large for 256 APP1 chunks");
  for (std::size_t k = 0; k < chunks; ++k) {
    const std::size_t n = std::min(kChunk, fff.size() - k * kChunk);
    std::string seg = "\xff\xe1";
    PutU16(seg, 2, static_cast<std::uint16_t>(n + 2 + 8), /*be=*/true);
    seg += std::string("FLIR\0\x01", 6);
    seg += static_cast<char>(k);
    seg += static_cast<char>(chunks - 1);
    seg.append(fff, k * kChunk, n);
    out += seg;
  }
  // Visible layer: an 8-bit grey rendering of the raw counts (min-max stretch).
  cv::Mat raw(frame.height, frame.width, CV_16UC1, const_cast<std::uint16_t*>(frame.counts.data()));
  double lo = 0, hi = 0;
  cv::minMaxLoc(raw, &lo, &hi);
  cv::Mat grey;
  raw.convertTo(grey, CV_8U, hi > lo ? 255.0 / (hi - lo) : 1.0, hi > lo ? -lo * 255.0 / (hi - lo) : 0.0);
  std::vector<std::uint8_t> jpg;
  if (!cv::imencode(".jpg", grey, jpg, {cv::IMWRITE_JPEG_QUALITY, 85}))
    throw RuntimeFailure("JPEG encoding of the visible layer failed");
  out.append(reinterpret_cast<const char*>(jpg.data()) + 2, jpg.size() - 2);
  return out;
}

void WriteFlirJpeg(const std::filesystem::path& path, const Frame& frame, RawEncoding encoding) {
  WriteFileAtomically(path, EncodeFlirJpeg(frame, encoding));
}

void WriteSeq(const std::filesystem::path& path, std::span<const Frame> frames) {
  std::string out;
  for (const Frame& f : frames) {
    RequireCounts(f, PixelKind::kRadiometric, "WriteSeq");
    out += detail::EncodeFffFrame(f, "drumlab", 100, false, RawEncoding::kLittleEndian);
  }
  WriteFileAtomically(path, out);
}

void WriteCsq(const std::filesystem::path& path, std::span<const Frame> frames) {
  std::string out;
  for (const Frame& f : frames) {
    RequireCounts(f, PixelKind::kRadiometric, "WriteCsq");
    std::string fr = detail::EncodeFffFrame(f, "RTP", 101, false, RawEncoding::kJpegLs);
    fr.resize((fr.size() + 7) / 8 * 8, '\0');  // zero padding after the JPEG-LS EOI, as the T1030sc writes
    out += fr;
  }
  WriteFileAtomically(path, out);
}

void WriteTLinearTiff(const std::filesystem::path& path, const Frame& f) {
  RequireCounts(f, PixelKind::kTemperatureLinear, "WriteTLinearTiff");
  std::string desc = detail::EncodeTLinearMetadata(f);
  desc.push_back('\0');
  struct Entry {
    std::uint16_t tag, type;
    std::uint32_t count, value;
  };
  const std::uint32_t kEntries = 11;
  const std::uint32_t ifd = 8, ifd_size = 2 + 12 * kEntries + 4;
  const std::uint32_t desc_off = ifd + ifd_size;
  const std::uint32_t data_off = (desc_off + static_cast<std::uint32_t>(desc.size()) + 1) & ~1u;
  const std::uint32_t data_len = static_cast<std::uint32_t>(f.pixels() * 2);
  const Entry e[kEntries] = {{256, 4, 1, static_cast<std::uint32_t>(f.width)},
                             {257, 4, 1, static_cast<std::uint32_t>(f.height)},
                             {258, 3, 1, 16},
                             {259, 3, 1, 1},
                             {262, 3, 1, 1},
                             {270, 2, static_cast<std::uint32_t>(desc.size()), desc_off},
                             {273, 4, 1, data_off},
                             {277, 3, 1, 1},
                             {278, 4, 1, static_cast<std::uint32_t>(f.height)},
                             {279, 4, 1, data_len},
                             {339, 3, 1, 1}};
  std::string s = "II*";
  s.push_back('\0');
  PutU32(s, 4, ifd);
  PutU16(s, ifd, kEntries);
  for (std::uint32_t i = 0; i < kEntries; ++i) {
    const std::size_t o = ifd + 2 + 12 * i;
    PutU16(s, o, e[i].tag);
    PutU16(s, o + 2, e[i].type);
    PutU32(s, o + 4, e[i].count);
    if (e[i].type == 3) {
      PutU16(s, o + 8, static_cast<std::uint16_t>(e[i].value));
      PutU16(s, o + 10, 0);
    } else {
      PutU32(s, o + 8, e[i].value);
    }
  }
  PutU32(s, ifd + 2 + 12 * kEntries, 0);
  s += desc;
  s.resize(data_off, '\0');
  s.resize(data_off + data_len);
  for (std::size_t i = 0; i < f.pixels(); ++i) PutU16(s, data_off + 2 * i, f.counts[i]);
  WriteFileAtomically(path, s);
}

void WriteTLinearPng(const std::filesystem::path& path, const Frame& f) {
  RequireCounts(f, PixelKind::kTemperatureLinear, "WriteTLinearPng");
  cv::Mat img(f.height, f.width, CV_16UC1, const_cast<std::uint16_t*>(f.counts.data()));
  std::vector<std::uint8_t> png;
  if (!cv::imencode(".png", img, png, {cv::IMWRITE_PNG_COMPRESSION, detail::kPngZlibLevel})) throw RuntimeFailure("PNG encoding failed");
  // tEXt "drumlab" chunk right after IHDR (8-byte signature + 25-byte IHDR chunk).
  const std::string text = std::string("drumlab") + '\0' + detail::EncodeTLinearMetadata(f);
  std::string chunk;
  PutU32(chunk, 0, static_cast<std::uint32_t>(text.size()), true);
  chunk += "tEXt" + text;
  const std::uint32_t crc =
      Crc32(reinterpret_cast<const std::uint8_t*>(chunk.data()) + 4, chunk.size() - 4) ^ 0xffffffffu;
  PutU32(chunk, chunk.size(), crc, true);
  std::string s(reinterpret_cast<const char*>(png.data()), png.size());
  s.insert(33, chunk);
  WriteFileAtomically(path, s);
}

void WriteCsvMatrix(const std::filesystem::path& path, int width, int height, std::span<const float> kelvin,
                    const CsvWriteOptions& o) {
  if (kelvin.size() != static_cast<std::size_t>(width) * height) throw UsageError("WriteCsvMatrix: size mismatch");
  if (o.decimal_comma && o.separator == ',') throw UsageError("WriteCsvMatrix: decimal commas need ';' separators");
  const double off = o.celsius ? kCelsiusOffsetK : 0.0;
  std::string s;
  s.reserve(kelvin.size() * 8);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      std::string v = fmt::format("{:.{}f}", kelvin[static_cast<std::size_t>(y) * width + x] - off, o.decimals);
      if (o.decimal_comma) std::replace(v.begin(), v.end(), '.', ',');
      if (x) s += o.separator;
      s += v;
    }
    s += '\n';
  }
  WriteFileAtomically(path, s);
}

}  // namespace drumlab::thermography
