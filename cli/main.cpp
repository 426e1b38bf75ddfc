// drumlab: one executable, one subcommand per job.
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <mutex>
#include <iostream>
#include <string_view>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/base_sink.h>
#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/core/config.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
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

calibration::WindowStore StoreArgs::Store(const std::filesystem::path& job) const {
  calibration::WindowStore store(dir.empty() ? job.parent_path() / "mechanics" : std::filesystem::path(dir));
  for (const std::string& r : read_only) store.read_only.emplace_back(r);
  return store;
}

void AddStoreOptions(CLI::App& app, StoreArgs& args) {
  app.add_option("--store", args.dir, "stored mechanics, where new DEM windows go (default: mechanics/ beside the job)");
  app.add_option("--read-store", args.read_only, "a store that is read but never written (repeatable)")
      ->check(CLI::ExistingDirectory);
}

void AddThreadsOption(CLI::App& app, int& threads, const std::string& what) {
  // The bound of `run.threads`, checked here so no command sizes anything by a runaway count.
  app.add_option("--threads", threads, "threads: " + what)->check(CLI::Range(0, config::kMaxThreads));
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

// The descriptors of the folder logs now open, plus one (0: a free slot), for the signal handler,
// which may take no lock.
std::array<std::atomic<int>, 16> folder_log_fds{};

// FOLDER/drumlab.log, opened as every output file is (OpenOutputFile: never through a link), each
// line written at once.
class FolderLogSink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  explicit FolderLogSink(const std::filesystem::path& path)
      : path_(path), fd_(OpenOutputFile(path, OutputMode::kAppend)) {
    for (auto& slot : folder_log_fds) {
      int expected = 0;
      if (slot.compare_exchange_strong(expected, fd_ + 1)) break;
    }
  }
  ~FolderLogSink() override {
    for (auto& slot : folder_log_fds) {
      int expected = fd_ + 1;
      slot.compare_exchange_strong(expected, 0);
    }
    ::close(fd_);
  }

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    spdlog::memory_buf_t line;
    formatter_->format(msg, line);
    if (!WriteAll(fd_, std::string_view(line.data(), line.size())))
      throw spdlog::spdlog_ex(fmt::format("cannot append to {}: {}", path_.string(), std::strerror(errno)));
  }
  void flush_() override {}

 private:
  std::filesystem::path path_;
  int fd_;
};

// Sinks of folder logs whose command is ending with an error: main() writes the error into them.
std::vector<std::shared_ptr<spdlog::sinks::sink>>& FailedSinks() {
  static std::vector<std::shared_ptr<spdlog::sinks::sink>> sinks;
  return sinks;
}
}  // namespace

FolderLog::FolderLog(const std::filesystem::path& folder, bool flush_every_line)
    : exceptions_(std::uncaught_exceptions()), flush_level_(spdlog::default_logger()->flush_level()) {
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);  // a failure is named by the open that follows
  auto sink = std::make_shared<FolderLogSink>(folder / "drumlab.log");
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

namespace {

// Async-signal-safe: the message is put together with plain copies, written with write(2).
void AppendText(char* buffer, std::size_t size, std::size_t* used, const char* text) {
  for (; *text != '\0' && *used + 1 < size; ++text) buffer[(*used)++] = *text;
}

// SIGINT, SIGTERM and SIGHUP end the command as an error that names the signal, on stderr and in
// every open folder log; exit status 128 + N, as a shell reports a process killed by N. Results
// already written are complete (each is renamed into place whole); a temporary a write left
// behind is removed by the next command that locks the folder.
extern "C" void OnTerminatingSignal(int signal_number) {
  const char* name = signal_number == SIGINT ? "SIGINT" : signal_number == SIGTERM ? "SIGTERM" : "SIGHUP";
  char exit_status[4] = {static_cast<char>('0' + (128 + signal_number) / 100),
                         static_cast<char>('0' + (128 + signal_number) / 10 % 10),
                         static_cast<char>('0' + (128 + signal_number) % 10), '\0'};
  char message[256];
  std::size_t n = 0;
  AppendText(message, sizeof message, &n, "interrupted by ");
  AppendText(message, sizeof message, &n, name);
  AppendText(message, sizeof message, &n, ": the results written so far are complete, the others are missing (exit ");
  AppendText(message, sizeof message, &n, exit_status);
  AppendText(message, sizeof message, &n, ")\n");
  const std::string_view text(message, n);
  for (auto& slot : folder_log_fds) {
    const int fd = slot.load() - 1;
    if (fd < 0) continue;
    WriteAll(fd, "[signal] [error] ");
    WriteAll(fd, text);
  }
  WriteAll(STDERR_FILENO, "error: ");
  WriteAll(STDERR_FILENO, text);
  ::_exit(128 + signal_number);
}

void InstallSignalHandlers() {
  struct sigaction action {};
  action.sa_handler = OnTerminatingSignal;
  sigemptyset(&action.sa_mask);
  for (const int s : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(s, &action, nullptr);
  // Past `ulimit -f` a write fails with EFBIG, and that error names the file, instead of the
  // process ending silently on SIGXFSZ.
  ::signal(SIGXFSZ, SIG_IGN);
}

// What the command wrote to the standard output must have arrived (`drumlab config > /dev/full`).
int FlushStandardOutput(int status) {
  // errno is not reset: a write that failed before (the stream's buffer filled) set it last.
  std::cout.flush();
  const bool stdio_ok = std::fflush(stdout) == 0 && std::ferror(stdout) == 0;
  const int error = errno;
  if (std::cout.good() && stdio_ok) return status;
  std::cerr << "error: cannot write the standard output: " << (error != 0 ? std::strerror(error) : "write failed")
            << '\n';
  return status == 0 ? 1 : status;
}

}  // namespace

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

  // First, so that a signal at any moment ends the command as a named error.
  cli::InstallSignalHandlers();
  cli::Action action;
  cli::AddAllSubcommands(app, action);
  // Calibration jobs may name frame folders; the thermography import reads them, and the flow
  // observables of their flow recording (the bed analysis with its default options).
  calibration::SetFramesImporter([](const std::filesystem::path& folder, const std::string& condition) {
    calibration::FrameFolder out;
    out.curve = thermography::ImportConditionRecordings(folder, condition, 0.0, 0);
    if (const auto recording = thermography::ConditionFlowRecording(folder)) {
      out.flow_recording = recording->dir;
      out.camera = {recording->drum.center_x_px, recording->drum.center_y_px, recording->drum.radius_px,
                    recording->rotation == thermography::RotationSense::kClockwise, true, recording->curve_roi};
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
    return cli::FlushStandardOutput(action());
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
