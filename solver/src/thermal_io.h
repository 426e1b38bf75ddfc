// HDF5 form of the thermal results and stored windows (layout in docs/thermal.md). Private to
// the solver: the public API takes paths (thermal.h) so hdf5 stays out of public headers.
#ifndef DRUMLAB_SOLVER_SRC_THERMAL_IO_H_
#define DRUMLAB_SOLVER_SRC_THERMAL_IO_H_

#include "drumlab/h5/h5.h"
#include "drumlab/solver/thermal.h"

namespace drumlab::solver {

inline constexpr const char* kThermalWindowFormat = "drumlab.thermal_window";
inline constexpr std::int64_t kThermalWindowVersion = 1;

// Names as one string attribute, one per line (materials, walls, regimes); SplitLines gives none
// for expected == 0, else the lines (the caller checks the count).
std::string JoinLines(const std::vector<std::string>& names);
std::vector<std::string> SplitLines(const std::string& s, std::size_t expected);

void WriteThermalWindow(h5::Group& group, const ThermalWindow& window);
ThermalWindow ReadThermalWindow(const h5::Group& group);
// The curve at lambda plus both linear parts, so a reader can re-weight lambda.
void WriteThermalCurve(h5::Group& group, const ThermalCurve& curve, double lambda);
void WriteHeatTally(h5::Group& group, const HeatTally& tally, double lambda);

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_SRC_THERMAL_IO_H_
