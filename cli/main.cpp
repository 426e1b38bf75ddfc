// drumlab: one executable, one subcommand per job.
#include <cstdio>
#include <exception>
#include <iostream>

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/core/config.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/progress.h"
#include "drumlab/core/run_info.h"
#include "drumlab/calibration/job.h"
#include "drumlab/thermography/experiment_frames.h"

namespace drumlab::cli {

void AddConfigOptions(CLI::App& app, ConfigArgs& args, bool config_required) {
  auto* config = app.add_option("config", args.config_path, "run configuration (TOML)");
  if (config_required) config->required();
  config->check(CLI::ExistingFile);
  app.add_option("--set", args.overrides,
                 "override a configuration key, e.g. --set drum.rpm=15 (repeatable)")
      ->take_all();
  app.add_option("--out", args.out_dir, "output directory (summary.json and results)");
}

namespace {

// Every subcommand on one app; used by main() and by jobs that chain subcommands in process.
void AddAllSubcommands(CLI::App& app, Action& action) {
  AddSimulate(app, action);
  AddImport(app, action);
  AddSynth(app, action);
  AddCalibrate(app, action);
  AddDiagnose(app, action);
  AddReport(app, action);
  AddReproduce(app, action);
  AddThermography(app, action);
}

}  // namespace

int RunSubcommand(const std::vector<std::string>& args) {
  CLI::App app{"drumlab"};
  app.require_subcommand(1);
  Action action;
  AddAllSubcommands(app, action);
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes argv reversed
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    throw UsageError(fmt::format("{}: {}", args.empty() ? "" : args.front(), e.what()));
  }
  if (!action) throw UsageError("no subcommand");
  return action();
}

}  // namespace drumlab::cli

int main(int argc, char** argv) {
  using namespace drumlab;
  CLI::App app{"drumlab: thermal DEM of a rotating drum, FLIR thermography import, calibration, "
               "gap diagnosis and reports"};
  app.set_version_flag("--version", Version() + " (" + GitDescribe() + ")");
  app.require_subcommand(1);
  bool quiet = false;
  int verbose = 0;
  app.add_flag("-q,--quiet", quiet, "no progress output");
  app.add_flag("-v,--verbose", verbose, "more log output (repeatable)");

  cli::Action action;
  cli::AddAllSubcommands(app, action);
  // Calibration jobs may name frame folders; the thermography import reads them.
  calibration::SetFramesImporter([](const std::filesystem::path& folder, const std::string& condition) {
    return thermography::ImportConditionRecordings(folder, condition, 0.0, 0);
  });

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;  // CLI11 uses 100+ for parse errors; our contract says 2
  }

  spdlog::set_pattern("[%H:%M:%S.%e] [%l] %v");
  spdlog::set_level(verbose > 0 ? spdlog::level::debug : (quiet ? spdlog::level::warn : spdlog::level::info));
  Progress::SetQuiet(quiet);
  if (!action) return 2;
  try {
    return action();
  } catch (const config::ConfigError& e) {
    std::cerr << e.what() << '\n';
    return 2;
  } catch (const UsageError& e) {
    std::cerr << "usage error: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 1;
  }
}
