// One camera file read whole into a per-thread buffer reused from frame to frame, and the frame
// reset a single-frame decoder starts with; the FrameSource of every one-frame-per-file format.
#ifndef DRUMLAB_THERMOGRAPHY_SRC_SINGLE_FRAME_FILE_H_
#define DRUMLAB_THERMOGRAPHY_SRC_SINGLE_FRAME_FILE_H_

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "drumlab/thermography/frame.h"
#include "drumlab/thermography/readers.h"
#include "frame_source.h"

namespace drumlab::thermography::detail {

// Largest image any decoder accepts (checked before it allocates).
inline constexpr std::uint64_t kMaxPixels = 8192ull * 8192ull;

// The whole file into `out` (at most 1 GiB: a wrong path, a whole recording or an image dump
// must not fill the memory).
void ReadWholeFile(const std::filesystem::path& path, std::vector<std::uint8_t>* out);
// Per-thread buffer for a whole single-frame file.
std::vector<std::uint8_t>& FileBuffer();
// Clears what a single-frame reader may leave from the previous frame in a reused Frame.
void ResetFrame(Frame* f, const std::string& name, PixelKind kind);

inline bool HasMagic(std::span<const std::uint8_t> b, std::initializer_list<std::uint8_t> m) {
  if (b.size() < m.size()) return false;
  return std::equal(m.begin(), m.end(), b.begin());
}

using DecodeFunction = void (*)(std::span<const std::uint8_t> bytes, const std::string& name,
                                const ReadOptions& options, Frame* frame, bool pixels);
// A file holding one frame, decoded by `decode` on each Read. `has_time_stamp` = false: the
// format has none, a metadata-only Read does not read the file.
std::unique_ptr<FrameSource> OpenSingleFrameFile(const std::filesystem::path& path, const ReadOptions& options,
                                                 DecodeFunction decode, bool has_time_stamp);

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_SINGLE_FRAME_FILE_H_
