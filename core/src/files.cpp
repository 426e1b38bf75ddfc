#include "drumlab/core/files.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sstream>

#include <fmt/format.h>
#include <unistd.h>

#include "drumlab/core/errors.h"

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
    const bool closed = std::fclose(f) == 0;
    if (!ok || !closed) {
      std::filesystem::remove(tmp, ec);
      throw RuntimeFailure(fmt::format("cannot write {}: {}", path.string(), std::strerror(errno)));
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw RuntimeFailure(fmt::format("cannot move {} into place: {}", path.string(), ec.message()));
  }
}

void WriteJsonAtomically(const std::filesystem::path& path, const nlohmann::json& json) {
  WriteFileAtomically(path, json.dump(2) + "\n");
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open file for reading", path.string()));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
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
