// drumlab: one executable, one subcommand per job.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string_view>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/core/config.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/progress.h"
#include "drumlab/core/run_info.h"
#include "drumlab/calibration/job.h"
#include "drumlab/calibration/mpi_farm.h"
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

void AddThreadsOption(CLI::App& app, int& threads, const std::string& what) {
  app.add_option("--threads", threads, "threads: " + what)->check(CLI::NonNegativeNumber);
}

namespace {

// Every subcommand on one app.
void AddAllSubcommands(CLI::App& app, Action& action) {
  // Every option's default in --help (subcommands inherit the option defaults of their parent).
  app.option_defaults()->always_capture_default();
  AddSimulate(app, action);
  AddImport(app, action);
  AddSynth(app, action);
  AddCalibrate(app, action);
  AddDiagnose(app, action);
  AddReport(app, action);
  AddReproduce(app, action);
  AddThermography(app, action);
  AddConfig(app, action);
}

// The name closest to `word`, or "" when none is close (more than a third of it differs).
std::string Closest(std::string_view word, const std::vector<std::string>& names) {
  std::string best;
  std::size_t best_d = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const std::string& n : names) {
    const std::size_t d = config::EditDistance(word, n);
    if (d < best_d || (d == best_d && n.size() < best.size())) best_d = d, best = n;
  }
  return best;
}

std::string DidYouMean(const std::string& closest) {
  return closest.empty() ? std::string() : fmt::format("; did you mean `{}`?", closest);
}

// A mistyped subcommand or option, named with the closest known one; empty when the command line
// has none (the parse error is then CLI11's own).
std::string Misspelling(CLI::App& app, int argc, char** argv) {
  std::vector<std::string> subcommands;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    subcommands.push_back(sub->get_name());
  // The first word that is not an option is the subcommand.
  int first = 1;
  while (first < argc && argv[first][0] == '-') ++first;
  if (first >= argc) return {};
  const std::string word = argv[first];
  if (std::find(subcommands.begin(), subcommands.end(), word) == subcommands.end())
    return fmt::format("unknown subcommand `{}`{} (subcommands: {})", word, DidYouMean(Closest(word, subcommands)),
                       fmt::join(subcommands, ", "));
  // Options: those of the chain of subcommands given, and the root's.
  CLI::App* sub = app.get_subcommand(word);
  std::vector<std::string> known;
  std::string chain = word;
  auto add_options = [&known](const CLI::App* a) {
    for (const CLI::Option* o : a->get_options())
      for (const std::string& l : o->get_lnames()) known.push_back("--" + l);
  };
  add_options(&app);
  for (int i = 1; i < first; ++i) {
    const std::string name = std::string(argv[i]).substr(0, std::string(argv[i]).find('='));
    if (name.rfind("--", 0) == 0 && std::find(known.begin(), known.end(), name) == known.end())
      return fmt::format("unknown option `{}` for `drumlab`{}", name, DidYouMean(Closest(name, known)));
  }
  add_options(sub);
  for (int i = first + 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0) {
      // A nested subcommand (synth frames, thermography ...): its options count too.
      for (CLI::App* nested : sub->get_subcommands([](const CLI::App*) { return true; })) {
        if (nested->get_name() == arg) {
          sub = nested;
          chain += " " + arg;
          add_options(sub);
        }
      }
      continue;
    }
    const std::string name = arg.substr(0, arg.find('='));
    if (std::find(known.begin(), known.end(), name) == known.end())
      return fmt::format("unknown option `{}` for `drumlab {}`{}", name, chain, DidYouMean(Closest(name, known)));
  }
  return {};
}

}  // namespace

namespace {
// Sinks of folder logs whose command is ending with an error: main() writes the error into them.
std::vector<std::shared_ptr<spdlog::sinks::sink>>& FailedSinks() {
  static std::vector<std::shared_ptr<spdlog::sinks::sink>> sinks;
  return sinks;
}
}  // namespace

FolderLog::FolderLog(const std::filesystem::path& folder, bool flush_every_line)
    : exceptions_(std::uncaught_exceptions()), flush_level_(spdlog::default_logger()->flush_level()) {
  auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>((folder / "drumlab.log").string(), false);
  sink->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
  sink->set_level(spdlog::level::info);  // the file keeps the info lines also under --quiet
  if (flush_every_line) spdlog::default_logger()->flush_on(spdlog::level::info);
  spdlog::default_logger()->sinks().push_back(sink);
  sink_ = sink;
  spdlog::info("drumlab {} ({}) in {}", Version(), GitDescribe(), folder.string());
}

FolderLog::~FolderLog() {
  spdlog::default_logger()->flush_on(static_cast<spdlog::level::level_enum>(flush_level_));
  auto sink = std::static_pointer_cast<spdlog::sinks::sink>(sink_);
  auto& sinks = spdlog::default_logger()->sinks();
  sinks.erase(std::remove(sinks.begin(), sinks.end(), sink), sinks.end());
  if (std::uncaught_exceptions() > exceptions_) FailedSinks().push_back(sink);
}

void LogFailure(const std::string& message) {
  for (const auto& sink : FailedSinks()) {
    try {
      sink->log(spdlog::details::log_msg(spdlog::source_loc{}, "", spdlog::level::err, message));
      sink->flush();
    } catch (const std::exception&) {
      // The folder's disk may be what failed: the message is on stderr already.
    }
  }
  FailedSinks().clear();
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
  // Calibration jobs may name frame folders; the thermography import reads them, and the flow
  // observables of their flow recording (the bed analysis with its default options).
  calibration::SetFramesImporter([](const std::filesystem::path& folder, const std::string& condition) {
    calibration::FrameFolder out;
    out.curve = thermography::ImportConditionRecordings(folder, condition, 0.0, 0);
    if (const auto recording = thermography::ConditionFlowRecording(folder)) {
      out.flow_recording = recording->dir;
      const thermography::FlowSummary flow = *thermography::ImportConditionFlow(folder);
      for (const auto& [name, stat] : flow.observables)
        out.observables[name] = {stat.mean, stat.standard_error, flow.frames_used};
    }
    return out;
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
    // CLI11 uses 100+ for parse errors; our contract says 2.
    if (const std::string typo = cli::Misspelling(app, argc, argv); !typo.empty()) {
      std::cerr << "usage error: " << typo << "\nRun with --help for more information.\n";
      return 2;
    }
    app.exit(e);
    return 2;
  }

  // Only calibrate and reproduce farm drum runs out to MPI ranks; any other command would run once
  // per rank and the copies would fight over one output folder.
  if (calibration::LaunchedUnderMpi()) {
    const std::string command = app.get_subcommands().empty() ? "" : app.get_subcommands().front()->get_name();
    if (command != "calibrate" && command != "reproduce") {
      std::cerr << "usage error: drumlab " << command
                << " does not use MPI ranks (calibrate and reproduce do); run it without mpirun\n";
      return 2;
    }
  }
  spdlog::set_pattern("[%H:%M:%S.%e] [%l] %v");
  // A folder log that cannot be written (a full disk) is said once; the command goes on.
  spdlog::set_error_handler([](const std::string& message) {
    static bool said = false;
    if (!said) std::cerr << "warning: the log file cannot be written: " << message << '\n';
    said = true;
  });
  // The console shows what -q/-v ask for; the logger passes info lines on for the folder logs.
  const auto console = verbose > 0 ? spdlog::level::debug : (quiet ? spdlog::level::warn : spdlog::level::info);
  for (const auto& sink : spdlog::default_logger()->sinks()) sink->set_level(console);
  spdlog::set_level(std::min(console, spdlog::level::info));
  Progress::SetQuiet(quiet);
  if (!action) return 2;
  try {
    return action();
  } catch (const config::ConfigError& e) {
    std::cerr << e.what() << '\n';
    cli::LogFailure(e.what());
    return 2;
  } catch (const UsageError& e) {
    std::cerr << "usage error: " << e.what() << '\n';
    cli::LogFailure(std::string("usage error: ") + e.what());
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << '\n';
    cli::LogFailure(std::string("error: ") + e.what());
    return 1;
  }
}
