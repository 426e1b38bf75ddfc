#include "tiff_ifd.h"

#include <map>
#include <optional>

#include <fmt/format.h>

#include "single_frame_file.h"

namespace drumlab::thermography::detail {

namespace {

const char* TiffTagName(std::uint16_t tag) {
  switch (tag) {
    case 256: return "ImageWidth";
    case 257: return "ImageLength";
    case 258: return "BitsPerSample";
    case 270: return "ImageDescription";
    case 277: return "SamplesPerPixel";
    case 322: return "TileWidth";
    case 323: return "TileLength";
    default: return "tag";
  }
}

}  // namespace

std::string TiffDescription(const ByteView& v0) {
  ByteView v = v0;
  v.set_big_endian(v.data()[0] == 'M');
  const std::uint32_t ifd = v.U32(4, "TIFF first IFD offset");
  const std::uint16_t n = v.U16(ifd, "TIFF IFD entry count");
  std::map<std::uint16_t, std::size_t> entry;  // tag -> offset of its IFD entry
  for (std::uint16_t i = 0; i < n; ++i) {
    const std::size_t e = ifd + 2 + 12u * i;
    const std::uint16_t tag = v.U16(e, "TIFF tag");
    if (const auto [first, added] = entry.emplace(tag, e); !added)
      Fail(v.file(), v.base() + e,
           fmt::format("duplicate TIFF tag {} ({}), first at offset {}", tag, TiffTagName(tag), v.base() + first->second));
  }
  // The single SHORT or LONG value of `tag`, or `absent` (TIFF's default) when it is not there.
  auto value = [&](std::uint16_t tag, std::optional<std::uint32_t> absent) -> std::uint64_t {
    const auto it = entry.find(tag);
    if (it == entry.end()) {
      if (!absent) Fail(v.file(), ifd, fmt::format("no TIFF tag {} ({})", tag, TiffTagName(tag)));
      return *absent;
    }
    const std::size_t e = it->second;
    const std::uint16_t type = v.U16(e + 2, "TIFF type");
    const std::uint32_t count = v.U32(e + 4, "TIFF count");
    if ((type != 3 && type != 4) || count != 1)
      Fail(v.file(), v.base() + e,
           fmt::format("TIFF tag {} ({}): expected one SHORT or LONG value, got type {} count {}", tag,
                       TiffTagName(tag), type, count));
    return type == 3 ? v.U16(e + 8, "TIFF value") : v.U32(e + 8, "TIFF value");
  };
  const std::uint64_t width = value(256, std::nullopt), height = value(257, std::nullopt);
  if (width * height > kMaxPixels)
    Fail(v.file(), ifd, fmt::format("TIFF image of {}x{} pixels exceeds the 8192x8192 limit", width, height));
  if (entry.count(322) || entry.count(323)) {
    const std::uint64_t tile_w = value(322, std::nullopt), tile_h = value(323, std::nullopt);
    if (tile_w * tile_h > kMaxPixels)
      Fail(v.file(), ifd, fmt::format("TIFF tile of {}x{} pixels exceeds the 8192x8192 limit", tile_w, tile_h));
  }
  // More samples or bits per pixel would multiply what the decoder allocates.
  const std::uint64_t samples = value(277, 1);
  const std::uint64_t bits = samples == 1 ? value(258, 1) : 0;
  if (samples != 1 || bits != 16)
    Fail(v.file(), ifd,
         fmt::format("expected a single-channel 16-bit temperature-linear TIFF, got {} samples per pixel{}", samples,
                     samples == 1 ? fmt::format(" of {} bits", bits) : std::string()));
  if (const auto it = entry.find(270); it != entry.end()) {
    const std::size_t e = it->second;
    const std::uint32_t count = v.U32(e + 4, "TIFF ImageDescription count");
    const std::uint32_t off = count <= 4 ? static_cast<std::uint32_t>(e + 8) : v.U32(e + 8, "TIFF ImageDescription offset");
    return v.Str(off, count, "TIFF ImageDescription");
  }
  return {};
}


}  // namespace drumlab::thermography::detail
