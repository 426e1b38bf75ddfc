#include "drumlab/calibration/store.h"

#include <system_error>

namespace drumlab::calibration {

std::filesystem::path WindowStore::FolderHolding(const std::vector<std::filesystem::path>& names) const {
  auto holds = [&](const std::filesystem::path& folder) {
    for (const std::filesystem::path& n : names) {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(folder / n, ec)) return false;
    }
    return true;
  };
  if (holds(dir)) return dir;
  for (const std::filesystem::path& r : read_only) {
    if (holds(r)) return r;
  }
  return dir;
}

std::string WindowStore::Describe() const {
  std::string s = dir.string();
  if (read_only.empty()) return s;
  s += " (reading also";
  for (std::size_t i = 0; i < read_only.size(); ++i) s += (i == 0 ? " " : ", ") + read_only[i].string();
  return s + ")";
}

}  // namespace drumlab::calibration
