// drumlab calibrate JOB [--out DIR] [--set key=value]... [--store DIR] [--read-store DIR]... [--mode replay|lumped]
// Under `mpirun -np N` rank 0 drives the job and ranks 1..N-1 run the drum evaluations.
#include <iostream>
#include <memory>

#include "commands.h"
#include "drumlab/calibration/job.h"
#include "pipeline.h"

namespace drumlab::cli {

namespace {

struct CalibrateArgs {
  std::string job;
  std::vector<std::string> overrides;
  std::vector<std::string> drum_overrides;
  std::string out_dir;
  StoreArgs store;
  std::string mode;
  int threads_per_run = 1;
};

int RunCalibrate(const CalibrateArgs& args) {
  const calibration::Job job = calibration::LoadJob(args.job, args.overrides);
  CalibrateJobOptions options;
  options.out_dir = args.out_dir.empty() ? job.path.parent_path() / (job.path.stem().string() + "_calibration")
                                         : std::filesystem::path(args.out_dir);
  options.store = args.store.Store(job.path);
  options.drum_overrides = args.drum_overrides;
  options.mode = args.mode;
  options.threads_per_run = args.threads_per_run;
  CalibrateJobSummary result;
  CalibrateJob(options, job, &result);
  if (result.mpi_worker) return 0;
  const calibration::Summary& summary = result.summary;
  std::cout << "calibration " << summary.status << ": objective " << summary.objective << " after "
            << summary.evaluations << " evaluations (" << summary.new_evaluations << " new, "
            << summary.cached_evaluations << " from the log, " << summary.failed_evaluations << " failed) in "
            << summary.wall_s << " s\n";
  for (std::size_t i = 0; i < summary.names.size(); ++i) {
    // The value beside σ is the uncertainty's (on an emulator the posterior's mean); the optimum
    // follows where it differs.
    const auto& u = summary.uncertainty;
    if (i < u.std_scaled.size() && i < u.value.size()) {
      std::cout << "  " << summary.names[i] << " = " << u.value[i] << " ± " << u.std_scaled[i];
      if (u.value[i] != summary.best_x[i]) std::cout << " (optimum " << summary.best_x[i] << ")";
    } else {
      std::cout << "  " << summary.names[i] << " = " << summary.best_x[i];
    }
    std::cout << "\n";
  }
  for (const auto& [condition, lambda] : result.file.lambda) std::cout << "  lambda[" << condition << "] = " << lambda << "\n";
  for (const auto& w : summary.warnings) std::cout << "warning: " << w << "\n";
  std::cout << "results in " << options.out_dir.string() << "\n";
  return summary.status == "failed" ? 1 : 0;
}

}  // namespace

void AddCalibrate(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("calibrate",
                                  "fit friction, restitution, rolling resistance and lambda to measured curves");
  auto args = std::make_shared<CalibrateArgs>();
  app->add_option("job", args->job, "calibration job (TOML)")->required()->check(CLI::ExistingFile);
  app->add_option("--set", args->overrides, "override a job key, e.g. --set algorithm.max_evaluations=50")
      ->take_all();
  app->add_option("--drum-set", args->drum_overrides, "override a key of the job's drum config")->take_all();
  app->add_option("--out", args->out_dir, "output directory (default: <job>_calibration beside the job)");
  AddStoreOptions(*app, args->store);
  app->add_option("--mode", args->mode, "thermal evaluation: replay or lumped (default: the drum config's)")
      ->check(CLI::IsMember({"replay", "lumped"}));
  AddThreadsOption(*app, args->threads_per_run, "OpenMP threads of each drum run (a window not stored yet)");
  app->callback([&action, args] { action = [args] { return RunCalibrate(*args); }; });
}

}  // namespace drumlab::cli
