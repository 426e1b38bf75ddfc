#include "single_frame_file.h"

#include "drumlab/core/files.h"

namespace drumlab::thermography::detail {

namespace {

// A single-frame file is at most an 8192x8192 CSV matrix of a few characters per value.
constexpr std::uint64_t kMaxSingleFrameFileBytes = std::uint64_t{1} << 30;

class SingleFrameFile final : public FrameSource {
 public:
  SingleFrameFile(std::filesystem::path path, const ReadOptions& options, DecodeFunction decode, bool has_time_stamp)
      : path_(std::move(path)), options_(options), decode_(decode), has_time_stamp_(has_time_stamp) {}
  std::size_t size() const override { return 1; }
  bool single_frame() const override { return true; }
  void Read(std::size_t, Frame* frame, bool pixels) const override {
    if (!pixels && !has_time_stamp_) {
      frame->unix_time_s.reset();
      return;
    }
    std::vector<std::uint8_t>& bytes = FileBuffer();
    ReadWholeFile(path_, &bytes);
    decode_(bytes, path_.string(), options_, frame, pixels);
  }

 private:
  std::filesystem::path path_;
  ReadOptions options_;
  DecodeFunction decode_;
  bool has_time_stamp_;
};

}  // namespace

void ReadWholeFile(const std::filesystem::path& path, std::vector<std::uint8_t>* out) {
  const InputFile file(path, kMaxSingleFrameFileBytes, "single-frame camera file");
  out->resize(static_cast<std::size_t>(file.size()));
  file.Read(0, out->size(), out->data());
}

std::vector<std::uint8_t>& FileBuffer() {
  thread_local std::vector<std::uint8_t> buf;
  return buf;
}

void ResetFrame(Frame* f, const std::string& name, PixelKind kind) {
  f->kind = kind;
  f->kelvin_per_count = 0.0;
  f->unix_time_s.reset();
  f->camera.reset();
  f->tools.clear();
  f->near_lossless = 0;
  f->source = name;
  if (kind == PixelKind::kTemperature) f->counts.clear();
  else f->temperature_K.clear();
}

std::unique_ptr<FrameSource> OpenSingleFrameFile(const std::filesystem::path& path, const ReadOptions& options,
                                                 DecodeFunction decode, bool has_time_stamp) {
  return std::make_unique<SingleFrameFile>(path, options, decode, has_time_stamp);
}

}  // namespace drumlab::thermography::detail
