// Subcommand registration. Each subcommand lives in its own cli/cmd_<name>.cpp and adds itself to
// the root app; its callback stores the action that main() runs after parsing, so exceptions from
// the work are mapped to exit codes in one place (0 success, 1 runtime failure, 2 usage/config).
#ifndef DRUMLAB_CLI_COMMANDS_H_
#define DRUMLAB_CLI_COMMANDS_H_

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "drumlab/calibration/store.h"

namespace drumlab::cli {

using Action = std::function<int()>;

void AddSimulate(CLI::App& root, Action& action);
void AddImport(CLI::App& root, Action& action);
void AddSynth(CLI::App& root, Action& action);
void AddSynthFrames(CLI::App& synth, Action& action);
void AddSynthExperiment(CLI::App& synth, Action& action);
void AddCalibrate(CLI::App& root, Action& action);
void AddDiagnose(CLI::App& root, Action& action);
void AddReport(CLI::App& root, Action& action);
void AddReproduce(CLI::App& root, Action& action);
void AddThermography(CLI::App& root, Action& action);  // ISO 18434-1 helpers
void AddConfig(CLI::App& root, Action& action);        // the configuration reference

// Options every config-driven subcommand shares: the config file and --set overrides.
struct ConfigArgs {
  std::string config_path;
  std::vector<std::string> overrides;
  std::string out_dir;
};
void AddConfigOptions(CLI::App& app, ConfigArgs& args, bool config_required = true);

// `--store DIR` and `--read-store DIR`...: where a command keeps the DEM windows it runs and which
// shipped stores it also reads (a dataset's, never written). Store() is DIR, by default
// mechanics/ beside `job`.
struct StoreArgs {
  std::string dir;
  std::vector<std::string> read_only;
  calibration::WindowStore Store(const std::filesystem::path& job) const;
};
void AddStoreOptions(CLI::App& app, StoreArgs& args);

// `--threads N`, the one thread option of every command that runs work; `what` says what the
// threads do in that command (and what the default means).
void AddThreadsOption(CLI::App& app, int& threads, const std::string& what);

// The command's log in its output folder: while it lives, every log line (the thermo table, the
// timing breakdown, warnings) also goes to FOLDER/drumlab.log, appended, with the date. A command
// that ends with an error gets the error message there too (LogFailure, called by main()).
// `flush_every_line`: each line reaches the file at once, so the log of a killed run ends where
// the run did (simulate, which a resumed run continues); otherwise lines are buffered.
class FolderLog {
 public:
  explicit FolderLog(const std::filesystem::path& folder, bool flush_every_line = false);
  ~FolderLog();
  FolderLog(const FolderLog&) = delete;
  FolderLog& operator=(const FolderLog&) = delete;

 private:
  std::shared_ptr<void> sink_;
  int exceptions_ = 0;
  int flush_level_ = 0;  // the logger's, restored on destruction
};
void LogFailure(const std::string& message);

}  // namespace drumlab::cli

#endif  // DRUMLAB_CLI_COMMANDS_H_
