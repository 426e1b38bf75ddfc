// drumlab diagnose JOB --out DIR [--calibration CAL_DIR] [--set k=v]... [--mode lumped|replay]
#include <iostream>
#include <memory>

#include "commands.h"
#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/job.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/record.h"
#include "pipeline.h"

namespace drumlab::cli {

namespace {

struct DiagnoseArgs {
  std::string job;
  std::vector<std::string> overrides;
  std::vector<std::string> drum_overrides;
  std::string out_dir;
  std::string calibration_dir;
  StoreArgs store;
  std::string mode = "lumped";
  int threads = 1;
};

int RunDiagnose(const DiagnoseArgs& args) {
  if (args.out_dir.empty()) throw UsageError("diagnose: --out DIR is required");
  const calibration::Job job = calibration::LoadJob(args.job, args.overrides);
  DiagnoseJobOptions options;
  options.out_dir = args.out_dir;
  options.store = args.store.Store(job.path);
  options.drum_overrides = args.drum_overrides;
  options.mode = args.mode;
  options.threads_per_run = args.threads;
  // Mechanics: the calibrated best point, else the job's start values (the drum config's own
  // coefficients when the job fits none).
  if (!args.calibration_dir.empty()) {
    const auto path = std::filesystem::path(args.calibration_dir) / "summary.json";
    options.x = record::ReadJsonFile<calibration::SummaryFile>(path).BestX(job.parameters, path.string());
  }
  DiagnoseJobSummary result;
  DiagnoseJob(options, job, &result);
  std::cout << result.file.summary.ToMarkdown() << "\nresults in " << options.out_dir.string() << "\n";
  return 0;
}

}  // namespace

void AddDiagnose(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("diagnose", "diagnose the remaining sim-to-real gap");
  auto args = std::make_shared<DiagnoseArgs>();
  app->add_option("job", args->job, "calibration job (TOML)")->required()->check(CLI::ExistingFile);
  app->add_option("--set", args->overrides, "override a job key")->take_all();
  app->add_option("--drum-set", args->drum_overrides, "override a key of the job's drum config")->take_all();
  app->add_option("--out", args->out_dir, "output directory (diagnosis.json, diagnosis.md, summary.json)");
  app->add_option("--calibration", args->calibration_dir, "output of `drumlab calibrate` (its best mechanics)")
      ->check(CLI::ExistingDirectory);
  AddStoreOptions(*app, args->store);
  app->add_option("--mode", args->mode, "thermal evaluation: lumped (default) or replay")
      ->check(CLI::IsMember({"replay", "lumped"}));
  AddThreadsOption(*app, args->threads, "OpenMP threads of each drum run (a window not stored yet)");
  app->callback([&action, args] { action = [args] { return RunDiagnose(*args); }; });
}

}  // namespace drumlab::cli
