// The restart file of a drum run (OUT/restart.h5, run.restart_every_s) and the checks that let
// `drumlab simulate --resume` continue it. Layout in docs/simulate.md ("Restarts").
#ifndef DRUMLAB_SOLVER_SRC_RUN_RESTART_H_
#define DRUMLAB_SOLVER_SRC_RUN_RESTART_H_

#include <filesystem>
#include <string>

#include "drumlab/h5/h5.h"
#include "drumlab/solver/config.h"

namespace drumlab::solver::internal {

inline constexpr const char* kRunRestartFile = "restart.h5";
inline constexpr const char* kRunRestartFormat = "drumlab-run-restart-1";

// The first line where two effective configs (ToToml) differ, as "line N: restart has `a`, the
// current config has `b`"; "" when they agree. run.restart_every_s is skipped: it only chooses
// where the DEM loop pauses to write (DemSimulation::SetRestartPoint), which changes no step.
std::string FirstConfigDifference(const std::string& stored, const std::string& current);

// Opens OUT/restart.h5 and proves it belongs to these inputs: the format, the thread count
// (determinism is per thread count) and the effective config. Throws InputError (missing,
// unreadable, not a restart) or UsageError (other inputs), naming the file; reads only.
h5::File OpenRunRestart(const std::filesystem::path& out_dir, const SimulationConfig& config);

// Removes restart.h5.<pid>.tmp files that a run killed while writing its restart left behind (one
// writer per folder: a temporary there belongs to no live run).
void RemoveRestartTemporaries(const std::filesystem::path& out_dir);

}  // namespace drumlab::solver::internal

#endif  // DRUMLAB_SOLVER_SRC_RUN_RESTART_H_
