// File helpers: atomic writes (a result is either the old file or the complete new one, never a
// torn mix), an append-only log with a flush per record, and the three doors every file passes
// through: OpenOutputFile for what drumlab writes (never through a link planted in an output
// folder), InputFile / ReadFile for what it reads (regular files only, bounded by their size) and
// ChildPath for a name from data that becomes a file or folder name (confined to its folder).
#ifndef DRUMLAB_CORE_FILES_H_
#define DRUMLAB_CORE_FILES_H_

#include <cstdint>
#include <filesystem>
#include <fstream>  // for the files that include this header for their streams
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace drumlab {

// Writes `content` to `path` through a temporary file in the same directory and a rename.
// Creates missing parent directories. Throws RuntimeFailure naming the path on any error.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

// How OpenOutputFile opens.
enum class OutputMode {
  kReplace,  // a new file: whatever had the name (a file, a link, a hard link) is unlinked first
  kAppend,   // a log or a lock: created if missing, never truncated, opened for reading too
};

// The one way drumlab opens a file it writes: O_NOFOLLOW | O_CLOEXEC, and in kReplace mode
// O_CREAT | O_EXCL after unlinking the old name, so a symbolic link or a hard link planted in an
// output folder never leads a write to a file outside it. In kAppend mode the file must be a
// regular file with one link. Returns the descriptor; throws RuntimeFailure naming the path.
int OpenOutputFile(const std::filesystem::path& path, OutputMode mode);

// Writes all of `data` to `fd` (retrying short writes and EINTR); false with errno set on failure.
bool WriteAll(int fd, std::string_view data);

// `folder / name` for a name that comes from data (an experiment or a condition name from a job
// file or a curves CSV). Refuses, with an InputError that names `what` and the name, a name that
// is empty, ".", "..", longer than 255 bytes, or holds a '/', a '\\' or a control character, so
// the result is always a direct child of `folder`.
std::filesystem::path ChildPath(const std::filesystem::path& folder, std::string_view name, std::string_view what);

// Removes, in `folder`, what a drumlab process that has died left behind: `NAME.<pid>.tmp` files of
// WriteFileAtomically and `.NAME.tmp-<pid>` / `.NAME.old-<pid>` folders of a report being swapped
// in. Entries of a process still alive are kept. Called by FolderLock once it holds the folder.
void RemoveStaleTemporaries(const std::filesystem::path& folder);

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

// What ParseJson accepts at most: drumlab's own files nest a few levels deep.
inline constexpr int kMaxJsonDepth = 64;

// nlohmann::json::parse of `text` (the content of `source`), refusing deeper nesting than
// kMaxJsonDepth before it is built: two million '[' would otherwise exhaust the stack of every
// recursive walk over the result. Throws InputError naming `source` (and the byte of a syntax error).
nlohmann::json ParseJson(std::string_view text, std::string_view source);
// The parser callback ParseJson bounds the depth with, for a parse that handles nlohmann's
// parse_error itself (the evaluation log tells a line cut short by a kill from a damaged one).
nlohmann::json::parser_callback_t JsonDepthBound(std::string_view source);

// Appends one line per record and writes it at once, so a killed process loses at most the record
// being written. Opening never truncates, and never follows a link (OpenOutputFile, kAppend).
class AppendOnlyLog {
 public:
  explicit AppendOnlyLog(const std::filesystem::path& path);
  ~AppendOnlyLog();
  AppendOnlyLog(const AppendOnlyLog&) = delete;
  AppendOnlyLog& operator=(const AppendOnlyLog&) = delete;
  void Append(std::string_view line);  // a '\n' is added
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

}  // namespace drumlab

#endif  // DRUMLAB_CORE_FILES_H_
