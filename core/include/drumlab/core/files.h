// File helpers: atomic writes (a result is either the old file or the complete new one, never a
// torn mix) and an append-only log with a flush per record.
#ifndef DRUMLAB_CORE_FILES_H_
#define DRUMLAB_CORE_FILES_H_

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

// Reads a whole file; throws InputError naming the path when it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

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
