// JPEG marker segments: the FLIR APP1 "FLIR\0" chunks of a radiometric JPEG reassembled, in chunk
// order, into the FFF stream they carry (notes §3.1).
#ifndef DRUMLAB_THERMOGRAPHY_SRC_JPEG_SEGMENTS_H_
#define DRUMLAB_THERMOGRAPHY_SRC_JPEG_SEGMENTS_H_

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace drumlab::thermography::detail {

// Walks the segments up to the first scan; InputError naming `name`, the offset and what was
// expected on a broken marker, a missing, duplicate or inconsistent chunk.
void ReassembleFlirApp1(std::span<const std::uint8_t> bytes, const std::string& name, std::vector<std::uint8_t>* fff);

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_JPEG_SEGMENTS_H_
