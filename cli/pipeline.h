// The steps of the main job as functions in the style of Ceres (Options, Summary, a free
// function): each subcommand that runs one step (calibrate, diagnose, simulate, report) parses its
// command line into the options and calls it, and `drumlab reproduce` chains the same functions
// with typed inputs and results. Each step takes its output folder's lock and log.
#ifndef DRUMLAB_CLI_PIPELINE_H_
#define DRUMLAB_CLI_PIPELINE_H_

#include <filesystem>
#include <string>
#include <vector>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/job.h"
#include "drumlab/calibration/store.h"
#include "drumlab/diagnosis/diagnose.h"
#include "drumlab/reports/report.h"
#include "drumlab/solver/run.h"

namespace drumlab::cli {

// drumlab calibrate: OUT/summary.json, calibration.h5, evaluations.jsonl.
struct CalibrateJobOptions {
  std::filesystem::path out_dir;
  calibration::WindowStore store;           // stored mechanics
  std::vector<std::string> drum_overrides;  // --set of the job's drum config
  std::string mode;                         // "replay", "lumped", "" = the drum config's
  int threads_per_run = 1;
};
struct CalibrateJobSummary {
  calibration::Summary summary;
  calibration::SummaryFile file;            // what OUT/summary.json holds
  calibration::MechanicalParameters theta;  // the calibrated mechanics
  bool mpi_worker = false;                  // this rank ran evaluations for rank 0 and wrote nothing
};
// Under mpirun rank 0 drives the job and the other ranks serve its evaluations.
void CalibrateJob(const CalibrateJobOptions& options, const calibration::Job& job, CalibrateJobSummary* summary);

// drumlab diagnose: OUT/diagnosis.json, diagnosis.md, summary.json.
struct DiagnoseJobOptions {
  std::filesystem::path out_dir;
  calibration::WindowStore store;
  std::vector<std::string> drum_overrides;
  std::string mode = "lumped";
  int threads_per_run = 1;  // of a drum run, when a window is not stored yet
  std::vector<double> x;  // the mechanics: the job's fitted parameters in its order; empty = its start values
};
struct DiagnoseJobSummary {
  diagnosis::DiagnosisFile file;  // what OUT/diagnosis.json holds
};
void DiagnoseJob(const DiagnoseJobOptions& options, const calibration::Job& job, DiagnoseJobSummary* summary);

// drumlab simulate: solver::Run in options.out_dir (a --resume checked before the folder changes).
void Simulate(const solver::RunOptions& options, solver::RunSummary* summary);

// drumlab report: the report folder is swapped in whole, so its lock file sits beside it.
void Report(const reports::ReportOptions& options, reports::ReportSummary* summary);

}  // namespace drumlab::cli

#endif  // DRUMLAB_CLI_PIPELINE_H_
