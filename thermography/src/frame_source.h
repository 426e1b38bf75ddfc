// A file's frames, read on demand: what every camera format opens into (formats/format_table.h),
// and what a Recording walks without knowing the format.
#ifndef DRUMLAB_THERMOGRAPHY_SRC_FRAME_SOURCE_H_
#define DRUMLAB_THERMOGRAPHY_SRC_FRAME_SOURCE_H_

#include <cstddef>
#include <optional>

#include "drumlab/thermography/frame.h"

namespace drumlab::thermography::detail {

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual std::size_t size() const = 0;
  // Reads frame i into `frame` (buffers reused); `pixels` = false: metadata only (time stamps).
  // Thread-safe.
  virtual void Read(std::size_t i, Frame* frame, bool pixels = true) const = 0;
  // One file per frame: only then can a frame's time come from its file name.
  virtual bool single_frame() const = 0;
  // Seconds between frames where the file states it (Thermimage raw exports' _I<interval>).
  virtual std::optional<double> frame_interval_s() const { return std::nullopt; }
};

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_FRAME_SOURCE_H_
