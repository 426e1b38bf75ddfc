// What the sections of the per-condition figures (Figs. 2-5 and the diagnosis) share: the reasons a
// condition's part is missing, the grid of one panel per condition and its time axis. Internal.
#ifndef DRUMLAB_REPORTS_SRC_SECTION_COMMON_H_
#define DRUMLAB_REPORTS_SRC_SECTION_COMMON_H_

#include <cstddef>
#include <string>

#include "drumlab/reports/results.h"
#include "figures.h"

namespace drumlab::reports::internal {

// The measured curve of a condition; null when curves.csv has none.
const ExperimentCurve* FindMeasured(const JobResults& job, const std::string& condition);

// Why a condition's results.h5 lacks a part, as the page says it: the file named relative to its
// condition (so the reason reads the same for every condition), and for a condition whose thermal
// model was only replayed on a stored mechanics window (the summary holds no DEM "steps"), that
// only a DEM run stores the particles themselves (`needs_dem`).
std::string MissingReason(const SimulationResult& sim, std::string reason, bool needs_dem);

// The columns of a grid of one panel per condition: the paper's two side by side, at most three.
int GridColumns(std::size_t panels);
// The rows of cells the grid's cells fill.
std::size_t GridRows(const PanelGrid& grid);

// "set xrange" over [0, last time] in minutes, so every panel of a grid shares the time axis; a
// little wider, so the markers at both ends are not cut in half by the border.
std::string TimeRangeMinutes(double last_s);

// A round axis step (1, 2 or 5 times a power of ten) near `about`.
double RoundStep(double about);

}  // namespace drumlab::reports::internal

#endif  // DRUMLAB_REPORTS_SRC_SECTION_COMMON_H_
