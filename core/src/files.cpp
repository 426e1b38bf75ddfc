#include "drumlab/core/files.h"

#include <cerrno>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/text.h"

namespace drumlab {

void WriteFileAtomically(const std::filesystem::path& path, std::string_view content) {
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  if (ec) throw RuntimeFailure(fmt::format("cannot create directory {}: {}", path.parent_path().string(), ec.message()));
  // Same directory as the target, so the rename stays on one file system and is atomic.
  const std::filesystem::path tmp = path.string() + fmt::format(".{}.tmp", ::getpid());
  {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (f == nullptr) throw RuntimeFailure(fmt::format("cannot write {}: {}", tmp.string(), std::strerror(errno)));
    const bool ok = std::fwrite(content.data(), 1, content.size(), f) == content.size() && std::fflush(f) == 0 &&
                    ::fsync(::fileno(f)) == 0;
    // errno of the first failure: fclose and remove may overwrite it.
    int error = ok ? 0 : errno;
    if (std::fclose(f) != 0 && ok) error = errno;
    if (!ok || error != 0) {
      std::filesystem::remove(tmp, ec);
      throw RuntimeFailure(fmt::format("cannot write {}: {}", path.string(), std::strerror(error)));
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw RuntimeFailure(fmt::format("cannot move {} into place: {}", path.string(), ec.message()));
  }
}

void WriteJsonAtomically(const std::filesystem::path& path, const nlohmann::json& json) {
  WriteFileAtomically(path, DumpJson(json, 2) + "\n");
}

namespace {

const char* FileKind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a plain file";
}

}  // namespace

InputFile::InputFile(const std::filesystem::path& path, std::uint64_t max_bytes, std::string_view kind)
    : path_(path) {
  // O_NONBLOCK: opening a FIFO would otherwise wait for a writer; reads of a regular file ignore it.
  fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) throw InputError(fmt::format("{}: cannot open for reading: {}", path.string(), std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd_, &st) != 0) {
    const int error = errno;
    ::close(fd_);
    throw InputError(fmt::format("{}: cannot stat: {}", path.string(), std::strerror(error)));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd_);
    throw InputError(fmt::format("{}: not a regular file ({})", path.string(), FileKind(st.st_mode)));
  }
  size_ = static_cast<std::uint64_t>(st.st_size);
  if (size_ > max_bytes) {
    ::close(fd_);
    throw InputError(fmt::format("{}: {} bytes, more than the {} bytes ({:.0f} MiB) a {} may have", path.string(),
                                 size_, max_bytes, static_cast<double>(max_bytes) / (1 << 20), kind));
  }
}

InputFile::~InputFile() { ::close(fd_); }

void InputFile::Read(std::uint64_t offset, std::size_t n, void* dst) const {
  auto* out = static_cast<char*>(dst);
  for (std::size_t done = 0; done < n;) {
    const ssize_t r = ::pread(fd_, out + done, n - done, static_cast<off_t>(offset + done));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0)
      throw InputError(fmt::format("{}: offset {}: {}", path_.string(), offset + done,
                                   r == 0 ? "unexpected end of file (truncated while reading?)" : std::strerror(errno)));
    done += static_cast<std::size_t>(r);
  }
}

std::string ReadFile(const std::filesystem::path& path, std::uint64_t max_bytes, std::string_view kind) {
  const InputFile file(path, max_bytes, kind);
  std::string text(static_cast<std::size_t>(file.size()), '\0');
  file.Read(0, text.size(), text.data());
  return text;
}

AppendOnlyLog::AppendOnlyLog(const std::filesystem::path& path) : path_(path) {
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  out_.open(path, std::ios::app | std::ios::binary);
  if (!out_) throw RuntimeFailure(fmt::format("cannot open log {} for appending", path.string()));
}

void AppendOnlyLog::Append(std::string_view line) {
  out_ << line << '\n';
  out_.flush();
  if (!out_) throw RuntimeFailure(fmt::format("cannot append to log {}", path_.string()));
}

}  // namespace drumlab
