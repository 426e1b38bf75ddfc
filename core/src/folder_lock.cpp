#include "drumlab/core/folder_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"

namespace drumlab {

FolderLock::FolderLock(const std::filesystem::path& folder, const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  if (ec) throw RuntimeFailure(fmt::format("cannot create directory {}: {}", path.parent_path().string(), ec.message()));
  // Never through a link planted as the lock file; O_CLOEXEC: a child such as gnuplot must not
  // inherit, and so keep, the lock.
  fd_ = OpenOutputFile(path, OutputMode::kAppend);
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    char buffer[32] = {};
    const ssize_t n = ::pread(fd_, buffer, sizeof buffer - 1, 0);
    ::close(fd_);
    if (error != EWOULDBLOCK)
      throw RuntimeFailure(fmt::format("cannot lock {}: {}", path.string(), std::strerror(error)));
    std::string pid(buffer, n > 0 ? static_cast<std::size_t>(n) : 0);
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
    // The holder writes its PID just after locking, so it may not be there yet.
    throw UsageError(fmt::format("{} is in use by another drumlab process (PID {}, lock {}); wait for it to end or "
                                 "choose another --out",
                                 folder.string(), pid.empty() ? "not yet written" : pid, path.string()));
  }
  const std::string pid = fmt::format("{}\n", ::getpid());
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    const int error = errno;
    ::close(fd_);
    throw RuntimeFailure(fmt::format("cannot write {}: {}", path.string(), std::strerror(error)));
  }
  // The folder is ours now: what a killed writer left there goes (a report's staging folder sits
  // beside the report, where its lock file is).
  RemoveStaleTemporaries(path.parent_path());
}

FolderLock::~FolderLock() { ::close(fd_); }

}  // namespace drumlab
