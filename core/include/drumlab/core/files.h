// File helpers: atomic writes (a result is either the old file or the complete new one, never a
// torn mix) and an append-only log with a flush per record.
#ifndef DRUMLAB_CORE_FILES_H_
#define DRUMLAB_CORE_FILES_H_

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace drumlab {

// Writes `content` to `path` through a temporary file in the same directory and a rename.
// Creates missing parent directories. Throws RuntimeFailure naming the path on any error.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

// Same for JSON (pretty-printed, 2-space indent, trailing newline).
void WriteJsonAtomically(const std::filesystem::path& path, const nlohmann::json& json);

// A regular file open for reading, closed on destruction. Anything else is refused before a byte
// is read, with an InputError "PATH: not a regular file (a FIFO)": a FIFO would block, a device
// such as /dev/zero never ends, a directory has no bytes. So is a file larger than `max_bytes`,
// naming the size, the bound and `kind` ("curves file").
class InputFile {
 public:
  InputFile(const std::filesystem::path& path, std::uint64_t max_bytes, std::string_view kind = "input file");
  ~InputFile();
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  std::uint64_t size() const { return size_; }
  // Reads bytes [offset, offset + n) into dst; throws InputError naming the path and the offset.
  void Read(std::uint64_t offset, std::size_t n, void* dst) const;

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

// What ReadFile reads at most unless told otherwise: far above any result, config or log drumlab
// writes, far below what would exhaust a node's memory.
inline constexpr std::uint64_t kMaxReadFileBytes = std::uint64_t{1} << 30;

// Reads a whole regular file of at most `max_bytes`; throws InputError naming the path when it
// cannot be read, is not a regular file or is larger.
std::string ReadFile(const std::filesystem::path& path, std::uint64_t max_bytes = kMaxReadFileBytes,
                     std::string_view kind = "input file");

// Appends one line per record and flushes it, so a killed process loses at most the record being
// written. Opening never truncates.
class AppendOnlyLog {
 public:
  explicit AppendOnlyLog(const std::filesystem::path& path);
  void Append(std::string_view line);  // a '\n' is added
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  std::ofstream out_;
};

}  // namespace drumlab

#endif  // DRUMLAB_CORE_FILES_H_
