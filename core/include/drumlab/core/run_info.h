// Version and provenance recorded beside every result.
#ifndef DRUMLAB_CORE_RUN_INFO_H_
#define DRUMLAB_CORE_RUN_INFO_H_

#include <string>

#include <nlohmann/json.hpp>

namespace drumlab {

std::string Version();       // project version, e.g. "0.1.0"
std::string GitDescribe();   // `git describe --always --dirty` at build time
// {"version", "git", "created_utc", "host_threads", "compiler", "build_type"}.
nlohmann::json RunMetadata();
// ISO 8601 UTC time stamp, e.g. "2026-12-14T21:42:30Z".
std::string UtcTimestamp();

}  // namespace drumlab

#endif  // DRUMLAB_CORE_RUN_INFO_H_
