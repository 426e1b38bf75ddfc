// A small tmpfs for the disk-full cases: mounted where the test may mount (root in a container
// that allows it), else mounted() is false and the test skips.
#ifndef DRUMLAB_TESTS_ROBUSTNESS_TMPFS_H_
#define DRUMLAB_TESTS_ROBUSTNESS_TMPFS_H_

#include <fcntl.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace drumlab::testing {

class SmallTmpfs {
 public:
  SmallTmpfs(const std::filesystem::path& dir, std::size_t bytes) : dir_(dir) {
    std::filesystem::create_directories(dir_);
    const std::string options = "size=" + std::to_string(bytes);
    mounted_ = ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, options.c_str()) == 0;
    if (!mounted_) why_ = std::strerror(errno);
  }
  ~SmallTmpfs() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  SmallTmpfs(const SmallTmpfs&) = delete;
  SmallTmpfs& operator=(const SmallTmpfs&) = delete;

  bool mounted() const { return mounted_; }
  const std::string& why_not() const { return why_; }
  const std::filesystem::path& dir() const { return dir_; }

  // Fills the file system with one file, then gives `free_bytes` (a multiple of 4096) back.
  void Fill(std::size_t free_bytes) {
    const std::filesystem::path filler = dir_ / "filler";
    const int fd = ::open(filler.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd < 0) return;
    const std::vector<char> page(4096, 'x');
    off_t size = 0;
    while (::write(fd, page.data(), page.size()) == static_cast<ssize_t>(page.size())) size += 4096;
    if (::ftruncate(fd, size > static_cast<off_t>(free_bytes) ? size - static_cast<off_t>(free_bytes) : 0) != 0) {
      why_ = std::strerror(errno);
    }
    ::close(fd);
  }

  // Names in the folder other than the filler (what a failed writer left behind).
  std::vector<std::string> Left(const std::filesystem::path& sub = {}) const {
    std::vector<std::string> names;
    std::error_code ec;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir_ / sub, ec)) {
      if (e.path().filename() != "filler" && !e.is_directory()) names.push_back(e.path().filename().string());
    }
    return names;
  }

 private:
  std::filesystem::path dir_;
  bool mounted_ = false;
  std::string why_;
};

}  // namespace drumlab::testing

#endif  // DRUMLAB_TESTS_ROBUSTNESS_TMPFS_H_
