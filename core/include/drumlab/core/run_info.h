// Version and provenance recorded beside every result.
#ifndef DRUMLAB_CORE_RUN_INFO_H_
#define DRUMLAB_CORE_RUN_INFO_H_

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

namespace drumlab {

std::string Version();       // project version, e.g. "0.1.0"
std::string GitDescribe();   // `git describe --always --dirty` at build time

// Which drumlab wrote a result, and when (a record, core/record.h: the "metadata" of result files).
struct RunInfo {
  std::string version;
  std::string git;
  std::string created_utc;
  std::uint64_t host_threads = 0;
  std::string compiler;
  std::string build_type;

  template <class V>
  void Visit(V& v) {
    v.Field("version", version);
    v.Field("git", git);
    v.Field("created_utc", created_utc);
    v.Field("host_threads", host_threads);
    v.Field("compiler", compiler);
    v.Field("build_type", build_type);
  }
  bool operator==(const RunInfo&) const = default;
};
// This drumlab, now.
RunInfo CurrentRunInfo();
// CurrentRunInfo() as JSON: {"version", "git", "created_utc", "host_threads", "compiler", "build_type"}.
nlohmann::json RunMetadata();
// ISO 8601 UTC time stamp, e.g. "2026-12-14T21:42:30Z".
std::string UtcTimestamp();

}  // namespace drumlab

#endif  // DRUMLAB_CORE_RUN_INFO_H_
