#include "drumlab/core/files.h"

#include <cerrno>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/text.h"

namespace drumlab {

int OpenOutputFile(const std::filesystem::path& path, OutputMode mode) {
  int flags = O_NOFOLLOW | O_CLOEXEC | O_CREAT;
  if (mode == OutputMode::kReplace) {
    // Unlinking removes a planted link (symbolic or hard) itself, never what it points to; O_EXCL
    // then refuses a name that reappeared in between, so the file opened is the one created.
    if (::unlink(path.c_str()) != 0 && errno != ENOENT)
      throw RuntimeFailure(fmt::format("cannot replace {}: {}", path.string(), std::strerror(errno)));
    flags |= O_WRONLY | O_EXCL | O_TRUNC;
  } else {
    // O_NONBLOCK: a FIFO planted as a log would otherwise wait for a reader; fstat refuses it.
    flags |= O_RDWR | O_APPEND | O_NONBLOCK;
  }
  const int fd = ::open(path.c_str(), flags, 0644);
  if (fd < 0) {
    const int error = errno;
    if (error == ELOOP)
      throw RuntimeFailure(fmt::format("cannot write {}: it is a symbolic link, and drumlab does not write through "
                                       "links in an output folder; remove it",
                                       path.string()));
    throw RuntimeFailure(fmt::format("cannot write {}: {}", path.string(), std::strerror(error)));
  }
  if (mode == OutputMode::kAppend) {
    struct stat st {};
    const char* why = nullptr;
    if (::fstat(fd, &st) != 0) why = std::strerror(errno);
    else if (!S_ISREG(st.st_mode)) why = "not a regular file";
    else if (st.st_nlink != 1) why = "it has other hard links, and drumlab does not write through links; remove it";
    if (why != nullptr) {
      ::close(fd);
      throw RuntimeFailure(fmt::format("cannot write {}: {}", path.string(), why));
    }
    ::fcntl(fd, F_SETFL, O_APPEND);  // writes of a regular file ignore O_NONBLOCK; clear it anyway
  }
  return fd;
}

bool WriteAll(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = EIO;
      return false;
    }
    data.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view content) {
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  if (ec) throw RuntimeFailure(fmt::format("cannot create directory {}: {}", path.parent_path().string(), ec.message()));
  // Same directory as the target, so the rename stays on one file system and is atomic. rename()
  // replaces a link at `path` itself, never its target.
  const std::filesystem::path tmp = path.string() + fmt::format(".{}.tmp", ::getpid());
  const int fd = OpenOutputFile(tmp, OutputMode::kReplace);
  const bool ok = WriteAll(fd, content) && ::fsync(fd) == 0;
  // errno of the first failure: close and unlink may overwrite it.
  int error = ok ? 0 : errno;
  if (::close(fd) != 0 && ok) error = errno;
  if (error != 0) {
    ::unlink(tmp.c_str());
    throw RuntimeFailure(fmt::format("cannot write {}: {}", path.string(), std::strerror(error)));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    error = errno;
    ::unlink(tmp.c_str());
    throw RuntimeFailure(fmt::format("cannot move {} into place: {}", path.string(), std::strerror(error)));
  }
}

std::filesystem::path ChildPath(const std::filesystem::path& folder, std::string_view name, std::string_view what) {
  const char* why = nullptr;
  if (name.empty()) why = "is empty";
  else if (name == "." || name == "..") why = "is a reference to a folder";
  else if (name.size() > 255) why = "is longer than the 255 bytes a file name may have";
  for (const char c : name) {
    if (why != nullptr) break;
    if (c == '/' || c == '\\') why = "holds a path separator";
    else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) why = "holds a control character";
  }
  if (why != nullptr)
    throw InputError(fmt::format("{} `{}` {}, so it cannot name a file or folder in {}; rename it", what,
                                 ValidUtf8(name.substr(0, 60)), why, folder.string()));
  return folder / std::filesystem::path(std::string(name));
}

namespace {

// The PID in `text` after `prefix`, or 0 when `text` is not that prefix followed by digits only.
pid_t PidAfter(std::string_view text, std::string_view prefix) {
  if (text.size() <= prefix.size() || text.substr(0, prefix.size()) != prefix) return 0;
  text.remove_prefix(prefix.size());
  if (text.size() > 9) return 0;
  pid_t pid = 0;
  for (const char c : text) {
    if (c < '0' || c > '9') return 0;
    pid = pid * 10 + (c - '0');
  }
  return pid;
}

// What left a temporary: the PID in `NAME.<pid>.tmp`, `.NAME.tmp-<pid>` or `.NAME.old-<pid>`.
pid_t TemporaryOwner(const std::string& name) {
  if (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) {
    const std::string stem = name.substr(0, name.size() - 4);
    const std::size_t dot = stem.rfind('.');
    if (dot != std::string::npos && dot > 0) return PidAfter(std::string_view(stem).substr(dot), ".");
  }
  if (name.size() > 1 && name[0] == '.') {
    for (const char* tag : {".tmp-", ".old-"}) {
      const std::size_t at = name.rfind(tag);
      if (at != std::string::npos && at > 0) return PidAfter(std::string_view(name).substr(at), tag);
    }
  }
  return 0;
}

}  // namespace

void RemoveStaleTemporaries(const std::filesystem::path& folder) {
  std::error_code ec;
  for (std::filesystem::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const pid_t pid = TemporaryOwner(it->path().filename().string());
    if (pid <= 0 || pid == ::getpid()) continue;
    if (::kill(pid, 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to signal): keep it
    std::error_code ignored;
    std::filesystem::remove_all(it->path(), ignored);  // removes links themselves, never their targets
  }
}

nlohmann::json::parser_callback_t JsonDepthBound(std::string_view source) {
  // The callback sees the depth of every value before it is built; throwing ends the parse there.
  return [source = std::string(source)](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
    if (depth > kMaxJsonDepth)
      throw InputError(fmt::format("{}: JSON nested more than {} levels deep", source, kMaxJsonDepth));
    return true;
  };
}

nlohmann::json ParseJson(std::string_view text, std::string_view source) {
  try {
    return nlohmann::json::parse(text.begin(), text.end(), JsonDepthBound(source));
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(fmt::format("{}: not valid JSON: {}", source, e.what()));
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
  fd_ = OpenOutputFile(path, OutputMode::kAppend);
}

AppendOnlyLog::~AppendOnlyLog() { ::close(fd_); }

void AppendOnlyLog::Append(std::string_view line) {
  std::string record(line);
  record += '\n';
  if (!WriteAll(fd_, record))
    throw RuntimeFailure(fmt::format("cannot append to log {}: {}", path_.string(), std::strerror(errno)));
}

}  // namespace drumlab
