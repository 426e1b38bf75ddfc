#include "synth_files.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"

namespace drumlab::thermography::detail {

std::string FrameName(std::size_t i, double t, const char* ext) { return fmt::format("frame_{:06d}_t{:.3f}s.{}", i, t, ext); }

// Never through a link planted at the temporary's name (OpenOutputFile).
StreamWriter::StreamWriter(std::filesystem::path path)
    : path_(std::move(path)), tmp_(path_.string() + ".tmp"), fd_(OpenOutputFile(tmp_, OutputMode::kReplace)) {}

StreamWriter::~StreamWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void StreamWriter::Append(const std::string& s) {
  if (!WriteAll(fd_, s)) throw RuntimeFailure(fmt::format("{}: write failed: {}", tmp_.string(), std::strerror(errno)));
}

void StreamWriter::Commit() { Commit(path_); }

void StreamWriter::Commit(const std::filesystem::path& final_path) {
  const int fd = std::exchange(fd_, -1);
  if (::close(fd) != 0) throw RuntimeFailure(fmt::format("{}: write failed: {}", tmp_.string(), std::strerror(errno)));
  std::filesystem::rename(tmp_, final_path);
}

namespace {

class PerFrame final : public SynthSink {
 public:
  PerFrame(std::filesystem::path dir, const char* ext, std::function<void(const std::filesystem::path&, const Frame&)> write)
      : dir_(std::move(dir)), ext_(ext), write_(std::move(write)) {}
  void Add(const Frame& f, std::size_t index) override {
    auto p = dir_ / FrameName(index, f.time_s, ext_);
    write_(p, f);
    files_.push_back(p);
  }
  void Finish(RecordingFiles* files) override { files->files = files_; }

 private:
  std::filesystem::path dir_;
  const char* ext_;
  std::function<void(const std::filesystem::path&, const Frame&)> write_;
  std::vector<std::filesystem::path> files_;
};

class Stream final : public SynthSink {
 public:
  Stream(const std::filesystem::path& path, std::function<std::string(const Frame&)> encode)
      : path_(path), writer_(path), encode_(std::move(encode)) {}
  void Add(const Frame& f, std::size_t) override { writer_.Append(encode_(f)); }
  void Finish(RecordingFiles* files) override {
    writer_.Commit();
    files->files = {path_};
  }

 private:
  std::filesystem::path path_;
  StreamWriter writer_;
  std::function<std::string(const Frame&)> encode_;
};

}  // namespace

std::unique_ptr<SynthSink> PerFrameSink(const std::filesystem::path& dir, const char* ext,
                                        std::function<void(const std::filesystem::path&, const Frame&)> write) {
  return std::make_unique<PerFrame>(dir, ext, std::move(write));
}

std::unique_ptr<SynthSink> StreamSink(const std::filesystem::path& dir, const char* name,
                                      std::function<std::string(const Frame&)> encode) {
  return std::make_unique<Stream>(dir / name, std::move(encode));
}

}  // namespace drumlab::thermography::detail
