// The executable's contract: subcommands listed, exit codes, configuration errors that name the
// file, the key and a suggestion.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "run_drumlab.h"

namespace {

struct Result {
  int exit_code = -1;
  std::string output;
};

Result RunDrumlab(const std::string& args) {
  Result r;
  r.exit_code = drumlab::testing::RunShell(std::string(DRUMLAB_BINARY_DIR) + "/drumlab " + args, &r.output);
  return r;
}

const std::string kPaper = std::string(DRUMLAB_SOURCE_DIR) + "/data/paper/drum.toml";

TEST(Cli, HelpListsEverySubcommand) {
  const Result r = RunDrumlab("--help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* sub : {"simulate", "import", "synth", "calibrate", "diagnose", "report", "reproduce"})
    EXPECT_NE(r.output.find(sub), std::string::npos) << sub;
}

// A subcommand's --help shows each option's default (it showed none).
TEST(Cli, HelpShowsTheDefaults) {
  const Result r = RunDrumlab("reproduce --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("--out TEXT=out/reproduce"), std::string::npos) << r.output;
  // What run.duration_s means in each thermal mode (replay ran the whole window without saying so).
  const Result sim = RunDrumlab("simulate --help");
  EXPECT_NE(sim.output.find("in replay and lumped the DEM runs settling"), std::string::npos) << sim.output;
}

// One thread option: every command that runs work takes --threads (calibrate had
// --threads-per-run, simulate only --set run.threads, reproduce none).
TEST(Cli, EveryCommandThatRunsWorkTakesThreads) {
  for (const char* sub : {"simulate", "import", "calibrate", "diagnose", "reproduce", "synth experiment"}) {
    const Result r = RunDrumlab(std::string(sub) + " --help");
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_NE(r.output.find("--threads"), std::string::npos) << sub << "\n" << r.output;
    EXPECT_EQ(r.output.find("--threads-per-run"), std::string::npos) << sub;
  }
}

// The embedded job runs no DEM window: its calibration reads the design and the confirmation
// windows shipped in data/embedded/mechanics, the diagnosis the windows at the fit, both through
// --read-store, so the store they write into stays empty. The diagnosis keeps its inputs beside
// its results: the job after --set and the effective drum config after --drum-set.
TEST(Cli, TheEmbeddedJobRunsNoDemWindowAndStoresItsInputs) {
  const std::string out = ::testing::TempDir() + "drumlab_cli_embedded_" + std::to_string(::getpid());
  const std::filesystem::path store = out + "_store";
  std::filesystem::remove_all(out);
  std::filesystem::remove_all(store);
  const std::string data = std::string(DRUMLAB_SOURCE_DIR) + "/data/embedded";
  const std::string stores = " --store " + store.string() + " --read-store " + data + "/mechanics";
  const Result cal = RunDrumlab("calibrate " + data + "/job.toml --out " + out + "/calibration" + stores);
  ASSERT_EQ(cal.exit_code, 0) << cal.output;
  const Result r = RunDrumlab("diagnose " + data + "/job.toml --out " + out + "/diagnosis --calibration " + out +
                              "/calibration" + stores + " --set diagnosis.min_gap_shrink=0.6 --drum-set thermal.lambda=0.4");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::vector<std::string> ran;
  if (std::filesystem::exists(store)) {
    for (const auto& e : std::filesystem::recursive_directory_iterator(store)) {
      if (e.path().extension() == ".h5") ran.push_back(e.path().filename().string());
    }
  }
  EXPECT_TRUE(ran.empty()) << ran.size() << " DEM windows ran that data/embedded/mechanics should hold, e.g. "
                           << ran.front() << " (scripts/make-embedded-data)";
  auto read = [](const std::string& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string job = read(out + "/diagnosis/job.toml"), drum = read(out + "/diagnosis/drum.toml");
  EXPECT_NE(job.find("min_gap_shrink = 0.6\n"), std::string::npos) << job;
  EXPECT_NE(drum.find("lambda = 0.4\n"), std::string::npos) << drum;
  std::filesystem::remove_all(out);
  std::filesystem::remove_all(store);
}

TEST(Cli, UnknownKeyExitsTwoNamingFileKeyAndSuggestion) {
  const Result r = RunDrumlab("simulate " + kPaper + " --set drum.rpmm=3");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("drum.toml"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("`drum.rpmm`: unknown key; did you mean `drum.rpm`?"), std::string::npos) << r.output;
}

TEST(Cli, UsageErrorsExitTwo) {
  EXPECT_EQ(RunDrumlab("").exit_code, 2);
  EXPECT_EQ(RunDrumlab("frobnicate").exit_code, 2);
  EXPECT_EQ(RunDrumlab("simulate /nonexistent/drum.toml").exit_code, 2);
  EXPECT_EQ(RunDrumlab("simulate " + kPaper + " --set thermal.mode=fast").exit_code, 2);
}

// A mistyped subcommand said only "A subcommand is required", a mistyped option listed the
// arguments reversed; both now name the word and the closest known one.
TEST(Cli, MistypedSubcommandsAndOptionsGetASuggestion) {
  Result r = RunDrumlab("simulat " + kPaper);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("unknown subcommand `simulat`; did you mean `simulate`?"), std::string::npos) << r.output;
  r = RunDrumlab("simulate " + kPaper + " --ot /tmp/x");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("unknown option `--ot` for `drumlab simulate`; did you mean `--out`?"), std::string::npos)
      << r.output;
  r = RunDrumlab("synth frames --formt seq --out /tmp/x");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("unknown option `--formt` for `drumlab synth frames`; did you mean `--format`?"),
            std::string::npos)
      << r.output;
  r = RunDrumlab("frobnicate");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("unknown subcommand `frobnicate` (subcommands: simulate"), std::string::npos) << r.output;
}

// docs/configuration.md is `drumlab config`'s output: regenerate it when a key changes.
TEST(Cli, TheConfigurationReferenceInTheDocsMatchesTheStructs) {
  const Result r = RunDrumlab("config");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(std::string(DRUMLAB_SOURCE_DIR) + "/docs/configuration.md");
  const std::string docs((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(docs, r.output) << "run: build/drumlab config > docs/configuration.md";
  for (const char* key : {"`drum.rpm`", "`thermal.lambda`", "`materials.steel.density_kg_m3`",
                          "`diagnosis.min_gap_shrink`", "`synth.outside.heater_W`"})
    EXPECT_NE(r.output.find(key), std::string::npos) << key;
}

TEST(Cli, RuntimeFailureExitsOne) {
  // A corrupt camera file is a runtime failure (the input is bad, the usage is fine).
  const std::string path = std::string(DRUMLAB_BINARY_DIR) + "/tests/cli_corrupt_" + std::to_string(::getpid()) + ".seq";
  { FILE* f = std::fopen(path.c_str(), "wb"); std::fputs("FFF\0not a real sequence", f); std::fclose(f); }
  const Result r = RunDrumlab("import " + path + " --roi 0,0,2,2 --out " + path + ".out");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find(path), std::string::npos) << r.output;
  std::remove(path.c_str());
}

}  // namespace
