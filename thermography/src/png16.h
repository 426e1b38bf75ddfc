// 16-bit greyscale PNG, the one PNG kind thermal data come in (temperature-linear exports, FLIR
// RawData payloads). libpng via OpenCV spends most of a 640x480 frame in zlib and its generic
// row machinery; this reader inflates with libdeflate into a reused buffer and unfilters 2-byte
// pixels directly (PNG spec, ISO/IEC 15948 sections 5, 9, 10).
#ifndef DRUMLAB_THERMOGRAPHY_SRC_PNG16_H_
#define DRUMLAB_THERMOGRAPHY_SRC_PNG16_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "bytes.h"

namespace drumlab::thermography::detail {

// zlib level of the PNG writers: libpng's default (zlib's Z_DEFAULT_COMPRESSION) with its adaptive
// row filters, as a camera or FLIR tool that leaves libpng at its defaults writes.
inline constexpr int kPngZlibLevel = 6;

enum class PngSampleOrder {
  kBigEndian,    // as the PNG standard stores 16-bit samples
  kByteSwapped,  // FLIR RawData payloads store them low byte first (FLIR.pm; notes section 3.1)
};

struct PngInfo {
  int width = 0;
  int height = 0;
  bool interlaced = false;  // Adam7
  std::string text;         // text of the first tEXt chunk with the requested keyword, or ""
};

// Walks every chunk up to IEND before any pixel is decoded: IHDR first with a 16-bit greyscale
// image of at most `max_pixels`, every chunk inside the buffer and its CRC right. Throws
// InputError naming the file, the absolute offset and what was expected.
PngInfo ParsePng16(const ByteView& v, std::uint64_t max_pixels, std::string_view keyword = {});

// ParsePng16, then the pixels into `counts` (width x height, row-major, host order). Interlaced
// files (no camera writes them) go through OpenCV.
PngInfo DecodePng16(const ByteView& v, std::uint64_t max_pixels, PngSampleOrder order,
                    std::vector<std::uint16_t>* counts, std::string_view keyword = {});

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_PNG16_H_
