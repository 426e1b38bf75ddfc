// drumlab calibrate JOB [--out DIR] [--set key=value]... [--store DIR] [--mode replay|lumped]
// Under `mpirun -np N` rank 0 drives the job and ranks 1..N-1 run the drum evaluations.
#include <iostream>
#include <memory>

#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/job.h"
#include "drumlab/calibration/mpi_farm.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/folder_lock.h"

namespace drumlab::cli {

namespace {

struct CalibrateArgs {
  std::string job;
  std::vector<std::string> overrides;
  std::vector<std::string> drum_overrides;
  std::string out_dir;
  std::string store_dir;
  std::string mode;
  int threads_per_run = 1;
};

int RunCalibrate(const CalibrateArgs& args) {
  using namespace calibration;
  const Job job = LoadJob(args.job, args.overrides);
  const std::filesystem::path out =
      args.out_dir.empty() ? job.path.parent_path() / (job.path.stem().string() + "_calibration") : std::filesystem::path(args.out_dir);
  const std::filesystem::path store = args.store_dir.empty() ? job.path.parent_path() / "mechanics" : std::filesystem::path(args.store_dir);
  JobModel jm = MakeJobModel(job.drum_config, args.drum_overrides, store, args.mode, args.threads_per_run);
  const Problem problem = MakeProblem(job, jm.model.get(), jm.base.effects);
  Options options = OptionsFromJob(job, out);

  std::unique_ptr<MpiFarm> farm;
  if (LaunchedUnderMpi()) {
    if (!MpiAvailable()) throw UsageError("launched under MPI but this drumlab was built without DRUMLAB_WITH_MPI");
    farm = std::make_unique<MpiFarm>();
    if (farm->rank() > 0) {
      farm->Serve(problem);
      return 0;
    }
    spdlog::info("MPI: rank 0 drives the job, {} worker ranks run the evaluations", farm->size() - 1);
    options.runner = farm.get();
  }
  const FolderLock lock(out);  // by the rank that writes only
  const FolderLog log(out);
  Summary summary;
  Calibrate(options, problem, &summary);
  if (farm) farm->StopWorkers();
  WriteResults(out, problem, summary);
  std::cout << "calibration " << summary.status << ": objective " << summary.objective << " after "
            << summary.evaluations << " evaluations (" << summary.new_evaluations << " new, "
            << summary.cached_evaluations << " from the log, " << summary.failed_evaluations << " failed) in "
            << summary.wall_s << " s\n";
  for (std::size_t i = 0; i < summary.names.size(); ++i) {
    std::cout << "  " << summary.names[i] << " = " << summary.best_x[i];
    if (i < summary.uncertainty.std_scaled.size()) std::cout << " ± " << summary.uncertainty.std_scaled[i];
    std::cout << "\n";
  }
  for (std::size_t c = 0; c < summary.lambda.size(); ++c) {
    std::cout << "  lambda[" << problem.data[c].condition.name << "] = " << summary.lambda[c] << "\n";
  }
  for (const auto& w : summary.warnings) std::cout << "warning: " << w << "\n";
  std::cout << "results in " << out.string() << "\n";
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
  app->add_option("--store", args->store_dir, "stored mechanics (default: mechanics/ beside the job)");
  app->add_option("--mode", args->mode, "thermal evaluation: replay or lumped (default: the drum config's)")
      ->check(CLI::IsMember({"replay", "lumped"}));
  app->add_option("--threads-per-run", args->threads_per_run, "OpenMP threads of each drum run")
      ->check(CLI::PositiveNumber);
  app->callback([&action, args] { action = [args] { return RunCalibrate(*args); }; });
}

}  // namespace drumlab::cli
