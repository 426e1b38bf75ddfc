#include "run_restart.h"

#include <optional>
#include <sstream>
#include <vector>

#include <fmt/format.h>

#include "drumlab/core/errors.h"

namespace drumlab::solver::internal {

namespace {

struct ConfigLine {
  std::size_t number = 0;  // 1-based, in its file
  std::string text;
};

// The lines that decide results: run.restart_every_s dropped (see the header).
std::vector<ConfigLine> ComparedLines(const std::string& toml) {
  std::vector<ConfigLine> out;
  std::istringstream in(toml);
  std::string line, section;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (line.starts_with('[')) section = line;
    if (section == "[run]" && line.starts_with("restart_every_s ")) continue;
    out.push_back({n, line});
  }
  return out;
}

}  // namespace

std::string FirstConfigDifference(const std::string& stored, const std::string& current) {
  const std::vector<ConfigLine> a = ComparedLines(stored), b = ComparedLines(current);
  for (std::size_t k = 0; k < std::max(a.size(), b.size()); ++k) {
    if (k < a.size() && k < b.size() && a[k].text == b[k].text) continue;
    const std::size_t number = k < b.size() ? b[k].number : a[k].number;
    return fmt::format("line {}: the restart has `{}`, the current config has `{}`", number,
                       k < a.size() ? a[k].text : "(end)", k < b.size() ? b[k].text : "(end)");
  }
  return "";
}

h5::File OpenRunRestart(const std::filesystem::path& out_dir, const SimulationConfig& config) {
  const std::filesystem::path path = out_dir / kRunRestartFile;
  if (!std::filesystem::exists(path)) {
    throw InputError(fmt::format("--resume: no restart file {} (the run wrote none: set run.restart_every_s)",
                                 path.string()));
  }
  std::optional<h5::File> file;
  std::string stored_config;
  std::int64_t threads = 0;
  try {
    file.emplace(h5::File::OpenReadOnly(path));
    const h5::Group g = file->OpenGroup("restart");
    if (g.StringAttribute("format") != kRunRestartFormat)
      throw InputError(fmt::format("format is not {}", kRunRestartFormat));
    stored_config = g.StringAttribute("config");
    threads = g.IntAttribute("threads");
  } catch (const std::exception& e) {
    throw InputError(fmt::format("--resume: {} is not a readable drumlab restart file: {}", path.string(), e.what()));
  }
  if (threads != config.run.threads) {
    throw UsageError(fmt::format("--resume: {} was written with {} threads, this run has {}; results are bit for bit "
                                 "only on the same thread count (set --threads {})",
                                 path.string(), threads, config.run.threads, threads));
  }
  const std::string diff = FirstConfigDifference(stored_config, ToToml(config));
  if (!diff.empty()) {
    throw UsageError(fmt::format("--resume: {} belongs to another config: effective config {}", path.string(), diff));
  }
  return std::move(*file);
}

void RemoveRestartTemporaries(const std::filesystem::path& out_dir) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(out_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.starts_with(std::string(kRunRestartFile) + ".") && name.ends_with(".tmp"))
      std::filesystem::remove(entry.path(), ec);
  }
}

}  // namespace drumlab::solver::internal
