// Packing ensembles: the mean of K drum runs that differ only in their packing (seed). Every
// thermal quantity here is linear in the generated heat, so the ensemble-mean curve is the curve
// of the ensemble-mean heating; per-particle fields (Fig. 4) stay those of the first packing.
#ifndef DRUMLAB_SOLVER_SRC_ENSEMBLE_H_
#define DRUMLAB_SOLVER_SRC_ENSEMBLE_H_

#include <functional>
#include <vector>

#include "drumlab/solver/config.h"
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

// How many packings of `config` run side by side, each on one thread (issue 26): a drum of fewer
// than kSideBySideBelowParticles particles runs one per thread, up to run.threads packings at
// once; a larger drum runs its packings one after the other on all its threads (returns 1). One
// drum per thread keeps each core busy on its own data; two threads on one drum of 800 particles
// keep 87 % of each when the cores hand cache lines over fast and 63-65 % when they do not, 83 %
// at 8,000 (bench/README.md, 2026-12-25).
inline constexpr int kSideBySideBelowParticles = 3000;
int PackingsSideBySide(const SimulationConfig& config);

// Calls run(k) for k = 0 .. count - 1, on `workers` threads side by side (1: in order on this
// thread). Each call must depend on k alone (its own drum, seed and output folder), so every
// packing's result is the sequential one. After all calls have ended, the exception of the lowest
// failing k is rethrown.
void RunSideBySide(int count, int workers, const std::function<void(int k)>& run);

}  // namespace drumlab::solver::internal

#endif  // DRUMLAB_SOLVER_SRC_ENSEMBLE_H_
