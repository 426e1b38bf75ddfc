// One writer per output folder: an advisory flock on FOLDER/.drumlab.lock, held for the lifetime of
// the object. The kernel drops the lock when its holder dies, so a killed run never blocks the next.
#ifndef DRUMLAB_CORE_FOLDER_LOCK_H_
#define DRUMLAB_CORE_FOLDER_LOCK_H_

#include <filesystem>

namespace drumlab {

class FolderLock {
 public:
  // Creates `folder` if needed and takes its lock, writing this process's PID into the lock file.
  // Throws UsageError naming the folder and the holder's PID when another process holds it, and
  // RuntimeFailure when the lock file cannot be created.
  explicit FolderLock(const std::filesystem::path& folder) : FolderLock(folder, folder / kFileName) {}
  // A folder replaced as a whole (the report) keeps its lock file beside it, at `lock_file`.
  FolderLock(const std::filesystem::path& folder, const std::filesystem::path& lock_file);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

  static constexpr const char* kFileName = ".drumlab.lock";

 private:
  int fd_ = -1;
};

}  // namespace drumlab

#endif  // DRUMLAB_CORE_FOLDER_LOCK_H_
