// SEQ and CSQ files (concatenated FFF frames) as a FrameSource of the format table, over the
// public MultiFrameFile (multi_frame_file.cpp).
#ifndef DRUMLAB_THERMOGRAPHY_SRC_MULTI_FRAME_SOURCE_H_
#define DRUMLAB_THERMOGRAPHY_SRC_MULTI_FRAME_SOURCE_H_

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>

#include "drumlab/thermography/readers.h"
#include "frame_source.h"

namespace drumlab::thermography::detail {

// "FFF\0RTP": the first frame of a CSQ.
inline bool IsCsqHead(std::span<const std::uint8_t> head) {
  return head.size() >= 8 && std::memcmp(head.data(), "FFF\0RTP", 7) == 0;
}

std::unique_ptr<FrameSource> OpenMultiFrameFile(const std::filesystem::path& path, const ReadOptions& options);
// Fuzz body: index the buffer, decode up to 4 frames.
void FuzzMultiFrameFile(std::span<const std::uint8_t> data, const char* name,
                        const std::function<void(const Frame&)>& use);

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_MULTI_FRAME_SOURCE_H_
