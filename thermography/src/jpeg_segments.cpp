#include "jpeg_segments.h"

#include <cstring>
#include <map>

#include "bytes.h"

namespace drumlab::thermography::detail {

void ReassembleFlirApp1(std::span<const std::uint8_t> bytes, const std::string& name, std::vector<std::uint8_t>* fff) {
  ByteView v(bytes, name, 0, /*big_endian=*/true);  // JPEG marker lengths are big-endian
  if (v.size() < 4 || v.data()[0] != 0xff || v.data()[1] != 0xd8)
    Fail(name, 0, "expected JPEG start-of-image FF D8");
  std::map<int, std::pair<std::size_t, std::size_t>> chunks;  // chunk number -> (offset, length)
  int last_chunk = -1;
  std::size_t pos = 2;
  while (pos < v.size()) {
    if (v.U8(pos, "JPEG marker") != 0xff) Fail(name, pos, "expected a JPEG marker (FF xx)");
    std::size_t m = pos + 1;
    while (m < v.size() && v.data()[m] == 0xff) ++m;  // fill bytes
    const std::uint8_t marker = v.U8(m, "JPEG marker code");
    pos = m + 1;
    if (marker == 0xd9 || marker == 0xda) break;  // EOI / start of scan: FLIR segments come before
    if ((marker >= 0xd0 && marker <= 0xd7) || marker == 0x01) continue;
    const std::size_t len = v.U16(pos, "JPEG segment length");
    if (len < 2) Fail(name, pos, "JPEG segment length must be >= 2");
    v.Require(pos, len, "JPEG segment");
    if (marker == 0xe1 && len >= 2 + 8 && std::memcmp(v.data() + pos + 2, "FLIR\0", 5) == 0) {
      const int number = v.data()[pos + 2 + 6];
      const int last = v.data()[pos + 2 + 7];
      if (last_chunk >= 0 && last != last_chunk)
        Fail(name, pos + 2 + 7, "FLIR APP1 chunk " + std::to_string(number) + " says the last chunk is " +
                                    std::to_string(last) + ", earlier chunks said " + std::to_string(last_chunk));
      last_chunk = last;
      if (!chunks.emplace(number, std::make_pair(pos + 2 + 8, len - 2 - 8)).second)
        Fail(name, pos + 2 + 6, "duplicate FLIR APP1 chunk " + std::to_string(number));
    }
    pos += len;
  }
  if (chunks.empty()) Fail(name, 0, "no FLIR APP1 segment: not a FLIR radiometric JPEG");
  fff->clear();
  for (int k = 0; k <= last_chunk; ++k) {
    auto it = chunks.find(k);
    if (it == chunks.end())
      Fail(name, v.size(), "FLIR APP1 chunk " + std::to_string(k) + " of 0.." + std::to_string(last_chunk) +
                               " is missing (truncated file?)");
    fff->insert(fff->end(), bytes.begin() + static_cast<std::ptrdiff_t>(it->second.first),
                bytes.begin() + static_cast<std::ptrdiff_t>(it->second.first + it->second.second));
  }
}

}  // namespace drumlab::thermography::detail
