// drumlab simulate CONFIG [--set k=v]... --out DIR [--window FILE] [--resume]
#include <iostream>
#include <memory>

#include "commands.h"
#include "drumlab/core/config.h"
#include "drumlab/core/errors.h"
#include "drumlab/solver/config.h"
#include "drumlab/solver/run.h"
#include "pipeline.h"

namespace drumlab::cli {

namespace {

struct SimulateArgs {
  ConfigArgs config;
  std::string window_from;
  bool no_window = false;
  bool resume = false;
  int threads = 0;
};

int RunSimulate(const SimulateArgs& args) {
  // The configuration is checked first, so every problem in it is reported even without --out.
  config::Document doc = config::Document::FromFile(args.config.config_path);
  doc.Override(args.config.overrides);
  solver::RunOptions options;
  options.config = solver::LoadSimulationConfig(doc, {"calibration", "diagnosis"});
  if (args.threads > 0) options.config.run.threads = args.threads;
  if (args.config.out_dir.empty()) throw UsageError("simulate: --out DIR is required");
  options.out_dir = args.config.out_dir;
  options.window_from = args.window_from;
  options.store_window = !args.no_window;
  options.resume = args.resume;
  solver::RunSummary summary;
  Simulate(options, &summary);
  std::cout << summary.BriefReport() << "results in " << options.out_dir.string() << "\n";
  return 0;
}

}  // namespace

void AddSimulate(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand(
      "simulate",
      "run the thermal DEM of the drum from a config. run.duration_s is the drum time after settling: in "
      "thermal.mode = direct the DEM runs all of it; in replay and lumped the DEM runs settling + "
      "thermal.window_start_s + thermal.window_length_s and the thermal model integrates run.duration_s on that "
      "window");
  auto args = std::make_shared<SimulateArgs>();
  AddConfigOptions(*app, args->config);
  app->add_option("--window", args->window_from,
                  "thermal-only run on a stored window (results.h5 of an earlier run or a window file); "
                  "thermal.mode must be replay or lumped")
      ->check(CLI::ExistingFile);
  app->add_flag("--no-window", args->no_window, "do not store the recorded window in results.h5");
  app->add_flag("--resume", args->resume,
                "continue the run in --out from its restart.h5 (written every run.restart_every_s): the config "
                "and --threads must be those of the run (refused naming the first differing config line, "
                "nothing changed); the outputs are cut back to the restart and continued, ending as an "
                "uninterrupted run's");
  AddThreadsOption(*app, args->threads, "OpenMP threads of the drum run (0 = the config's run.threads)");
  app->callback([&action, args] { action = [args] { return RunSimulate(*args); }; });
}

}  // namespace drumlab::cli
