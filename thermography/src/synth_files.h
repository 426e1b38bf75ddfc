// File naming and writing shared by the synthetic writers of the format table: the per-frame name
// frame_<index>_t<seconds>s.<ext>, a multi-frame file streamed to a temporary name and renamed at
// the end, and the sink for one-file-per-frame formats.
#ifndef DRUMLAB_THERMOGRAPHY_SRC_SYNTH_FILES_H_
#define DRUMLAB_THERMOGRAPHY_SRC_SYNTH_FILES_H_

#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>

#include "formats/format_table.h"

namespace drumlab::thermography::detail {

std::string FrameName(std::size_t i, double t, const char* ext);

// Streams a multi-frame file to `<path>.tmp`, renamed to `path` on Commit (atomic result).
class StreamWriter {
 public:
  explicit StreamWriter(std::filesystem::path path);
  ~StreamWriter();
  StreamWriter(const StreamWriter&) = delete;
  StreamWriter& operator=(const StreamWriter&) = delete;
  void Append(const std::string& s);
  void Commit();
  void Commit(const std::filesystem::path& final_path);  // a name known only at the end

 private:
  std::filesystem::path path_, tmp_;
  int fd_ = -1;
};

// One file per frame: write(path, frame) for dir / FrameName(index, time, ext).
std::unique_ptr<SynthSink> PerFrameSink(const std::filesystem::path& dir, const char* ext,
                                        std::function<void(const std::filesystem::path&, const Frame&)> write);
// One file for the recording: `encode` turns each frame into the bytes appended to dir / name.
std::unique_ptr<SynthSink> StreamSink(const std::filesystem::path& dir, const char* name,
                                      std::function<std::string(const Frame&)> encode);

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_SYNTH_FILES_H_
