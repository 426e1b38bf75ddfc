#include "section_common.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "section_builder.h"

namespace drumlab::reports::internal {

const ExperimentCurve* FindMeasured(const JobResults& job, const std::string& condition) {
  for (const auto& c : job.measured)
    if (c.condition == condition) return &c;
  return nullptr;
}

std::string MissingReason(const SimulationResult& sim, std::string reason, bool needs_dem) {
  const std::string file = (sim.dir / "results.h5").string();
  for (std::size_t at = reason.find(file); at != std::string::npos; at = reason.find(file, at))
    reason.replace(at, file.size(), "results.h5");
  const std::string mode = GetString(sim.summary, "thermal_mode");
  if (needs_dem && !Get(sim.summary, "steps") && (mode == "replay" || mode == "lumped"))
    reason += fmt::format(" (the DEM was not run: the thermal model was replayed on a stored mechanics window, "
                          "thermal_mode = {}, and only a DEM run stores the particles and the heat of each interval)",
                          mode);
  return reason;
}

int GridColumns(std::size_t panels) { return static_cast<int>(std::clamp<std::size_t>(panels, 1, 3)); }

std::size_t GridRows(const PanelGrid& grid) {
  const auto columns = static_cast<std::size_t>(grid.columns);
  return (grid.cells.size() + columns - 1) / columns;
}

std::string TimeRangeMinutes(double last_s) {
  return fmt::format("set xrange [{}:{}]\n", Dat(-0.02 * last_s / 60.0), Dat(1.02 * last_s / 60.0));
}

double RoundStep(double about) {
  if (!(about > 0.0) || !std::isfinite(about)) return 1.0;
  const double decade = std::pow(10.0, std::floor(std::log10(about)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * decade >= about) return m * decade;
  return 10.0 * decade;
}

}  // namespace drumlab::reports::internal
