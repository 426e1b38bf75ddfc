// Packing ensembles: the mean of K drum runs that differ only in their packing (seed). Every
// thermal quantity here is linear in the generated heat, so the ensemble-mean curve is the curve
// of the ensemble-mean heating; per-particle fields (Fig. 4) stay those of the first packing.
#ifndef DRUMLAB_SOLVER_SRC_ENSEMBLE_H_
#define DRUMLAB_SOLVER_SRC_ENSEMBLE_H_

#include <vector>

#include "drumlab/solver/dem.h"
#include "drumlab/solver/thermal.h"

namespace drumlab::solver::internal {

ThermalCurve MeanCurve(const std::vector<const ThermalCurve*>& curves);
HeatTally MeanTally(const std::vector<const HeatTally*>& tallies);
LumpedModel MeanLumped(const std::vector<const LumpedModel*>& models);
// Scalars averaged; the regime is the most frequent one (the first packing's on a tie).
MechanicsSummary MeanMechanics(const std::vector<const MechanicsSummary*>& summaries);

// Mean and sample standard deviation (0 for one value).
struct MeanStd {
  double mean = 0.0, std = 0.0;
};
MeanStd MeanAndStd(const std::vector<double>& values);

}  // namespace drumlab::solver::internal

#endif  // DRUMLAB_SOLVER_SRC_ENSEMBLE_H_
