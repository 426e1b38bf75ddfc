// Evaluations farmed out to MPI ranks (issue 6 item 5): rank 0 runs the calibration driver, the
// other ranks run drum evaluations, one (point, condition) task at a time, handed out
// dynamically. Built when DRUMLAB_WITH_MPI is on (CMake finds MPI); otherwise MpiAvailable() is
// false and constructing an MpiFarm throws UsageError.
//
//   MpiFarm farm;                         // MPI_Init (threads funnelled)
//   if (farm.rank() > 0) { farm.Serve(problem); return 0; }
//   options.runner = &farm;  Calibrate(options, problem, &summary);   // ~MpiFarm stops the workers
#ifndef DRUMLAB_CALIBRATION_MPI_FARM_H_
#define DRUMLAB_CALIBRATION_MPI_FARM_H_

#include <vector>

#include "drumlab/calibration/calibrate.h"

namespace drumlab::calibration {

// Built with MPI support.
bool MpiAvailable();
// Launched by mpirun/mpiexec with more than one rank (from the launcher's environment).
bool LaunchedUnderMpi();
// This process's rank as its launcher set it (0 when not launched under MPI): lets a command
// choose its part before MPI_Init, which MpiFarm calls.
int LauncherRank();

class MpiFarm : public BatchRunner {
 public:
  MpiFarm();
  ~MpiFarm() override;
  MpiFarm(const MpiFarm&) = delete;
  MpiFarm& operator=(const MpiFarm&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  // Workers: evaluate tasks until rank 0 sends stop (or is destroyed).
  void Serve(const Problem& problem);
  // Rank 0: every (point, condition) of the batch, spread over the worker ranks.
  std::vector<std::vector<TaskOutcome>> RunTasks(const Problem& problem,
                                                 const std::vector<std::vector<double>>& points) override;
  int Slots() const override { return size_ > 1 ? size_ - 1 : 1; }
  // Rank 0: tells the workers to stop (also done by the destructor).
  void StopWorkers();

 private:
  int rank_ = 0;
  int size_ = 1;
  bool stopped_ = false;
};

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_MPI_FARM_H_
