#include "drumlab/core/run_info.h"

#include <ctime>
#include <thread>

#include <fmt/format.h>

#include "drumlab/core/record.h"

namespace drumlab {

namespace detail {
extern const char* const kGitDescribe;  // git_describe.cpp, written at build time
}  // namespace detail

std::string Version() { return DRUMLAB_VERSION; }
std::string GitDescribe() { return detail::kGitDescribe; }

std::string UtcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return buffer;
}

RunInfo CurrentRunInfo() {
  return {Version(), GitDescribe(), UtcTimestamp(), std::thread::hardware_concurrency(),
          fmt::format("{} {}", "gcc", __VERSION__), DRUMLAB_BUILD_TYPE};
}

nlohmann::json RunMetadata() { return record::ToJson(CurrentRunInfo()); }

}  // namespace drumlab
