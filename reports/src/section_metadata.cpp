// Run metadata: version, wall times and configuration of every stored result, and the files read.
#include <filesystem>
#include <string_view>
#include <system_error>

#include <fmt/format.h>

#include "conditions.h"
#include "sections.h"

namespace drumlab::reports::internal {

namespace {

// A metadata value at the top level or inside a nested run-info object.
const nlohmann::json* Meta(const nlohmann::json& j, const std::string& key) {
  if (const auto* v = Get(j, key)) return v;
  for (const char* nested : {"metadata", "run", "run_info", "mechanics", "timing"})
    if (const auto* n = Get(j, nested); n && n->is_object())
      if (const auto* v = Get(*n, key)) return v;
  return nullptr;
}

// "simulation of 15 rpm, 800 particles" for a simulation's summary, the label otherwise.
std::string MetadataLabel(const MetadataSource& m) {
  constexpr std::string_view kSimulations = "simulations/";
  if (m.label.rfind(kSimulations, 0) == 0) return "simulation of " + ConditionLabel(m.label.substr(kSimulations.size()));
  return m.label;
}

Table MetadataTable(const std::vector<MetadataSource>& metadata) {
  Table t;
  t.id = "metadata-table";
  t.header = {"result", "version", "git", "created (UTC)", "wall time [s]", "threads", "particles", "steps",
              "simulated time [s]", "particle steps/s", "energy balance error", "thermal mode", "regime"};
  for (const auto& m : metadata) {
    const nlohmann::json& j = m.summary;
    // The whole run's wall time where it is stored (simulate: total_wall_s), else the part stored.
    const nlohmann::json* wall = Meta(j, "total_wall_s");
    if (!wall) wall = Meta(j, "wall_time_s");
    if (!wall) wall = Meta(j, "wall_s");
    t.rows.push_back({Escape(MetadataLabel(m)), Cell(Meta(j, "version")), Cell(Meta(j, "git")),
                      Cell(Meta(j, "created_utc")), Cell(wall), Cell(Meta(j, "threads")), Cell(Meta(j, "particles")),
                      Cell(Meta(j, "steps")), Cell(Meta(j, "simulated_time_s")), Cell(Meta(j, "particle_steps_per_s")),
                      Cell(Meta(j, "energy_balance_relative_error")), Cell(Meta(j, "thermal_mode")),
                      Cell(Meta(j, "regime"))});
  }
  return t;
}

// Each result's configuration and every value it stores, collapsed.
std::string StoredDetails(const MetadataSource& m) {
  const auto* config = Get(m.summary, "config");
  std::string text;
  if (config) text = config->is_string() ? config->get<std::string>() : config->dump(2);
  return fmt::format("<details><summary>{}: configuration{}</summary>\n<pre>{}</pre>\n</details>\n",
                     Escape(MetadataLabel(m)), config ? "" : " (not stored)", Escape(text.empty() ? "—" : text)) +
         StoredValuesTable(m.summary, MetadataLabel(m) + ": all stored values");
}

std::string FilesRead(const JobResults& job) {
  std::string html = "<h3>Files read</h3>\n<ul class=\"inputs\">\n";
  for (const auto& p : job.inputs) {
    std::error_code ec;
    const auto rel = std::filesystem::relative(p, job.dir, ec);
    html += "<li><code>" + Escape(ec ? p.string() : rel.string()) + "</code></li>\n";
  }
  return html + "</ul>\n";
}

}  // namespace

Section MetadataSection(const JobResults& job) {
  SectionBuilder s("metadata", "Run metadata: configuration, version, wall times");
  if (job.metadata.empty()) {
    s.Missing("no summary.json found in the job directory");
  } else {
    s.SetAvailable();
    s.AddTable(MetadataTable(job.metadata));
    for (const auto& m : job.metadata) s.Add(StoredDetails(m));
  }
  if (!job.inputs.empty()) s.Add(FilesRead(job));
  return s.Finish();
}

}  // namespace drumlab::reports::internal
