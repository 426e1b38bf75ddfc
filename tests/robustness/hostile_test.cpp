// Hostile input, second round (issue 27): one test per class, each at its root mechanism and, where
// the class is about the executable, through it.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "drumlab/calibration/job.h"
#include "drumlab/core/config.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/folder_lock.h"
#include "drumlab/h5/h5.h"
#include "drumlab/thermography/experiment_frames.h"
#include "fifo.h"
#include "recording.h"
#include "run_drumlab.h"

namespace drumlab {
namespace {

namespace fs = std::filesystem;

using testing::RunDrumlab;
using testing::RunShell;

const std::string kSource = DRUMLAB_SOURCE_DIR;

fs::path TestDir(const std::string& name) {
  const fs::path dir =
      fs::path(DRUMLAB_BINARY_DIR) / "tests" / "robustness_tmp" / fmt::format("hostile-{}-{}", name, ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// A user's file outside the output folder, and a link to it planted in the folder under `name`.
struct PlantedLink {
  PlantedLink(const fs::path& out, const std::string& name) : victim(out.parent_path() / (name + ".victim")) {
    std::ofstream(victim) << "precious\n";
    fs::create_directories(out);
    fs::create_symlink(victim, out / name);
  }
  bool VictimIntact() const { return Slurp(victim) == "precious\n"; }
  fs::path victim;
};

// Links: the lock, the logs, HDF5 files and the temporaries of atomic writes never write through a
// link planted in an output folder.
TEST(RobustnessLinks, NoOutputIsWrittenThroughALinkPlantedInTheFolder) {
  const fs::path out = TestDir("links") / "out";
  {
    const PlantedLink lock(out, FolderLock::kFileName);
    try {
      const FolderLock held(out);
      ADD_FAILURE() << "locked through a link";
    } catch (const RuntimeFailure& e) {
      EXPECT_NE(std::string(e.what()).find("symbolic link"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(lock.VictimIntact());
  }
  {
    const PlantedLink log(out, "evaluations.jsonl");
    EXPECT_THROW(AppendOnlyLog(out / "evaluations.jsonl").Append("{}"), RuntimeFailure);
    EXPECT_TRUE(log.VictimIntact());
  }
  {
    // A hard link to a user's file is as bad as a symbolic one for a log that appends.
    std::ofstream(out.parent_path() / "hard.victim") << "precious\n";
    fs::create_hard_link(out.parent_path() / "hard.victim", out / "timeseries.csv");
    EXPECT_THROW(AppendOnlyLog(out / "timeseries.csv").Append("x"), RuntimeFailure);
    EXPECT_EQ(Slurp(out.parent_path() / "hard.victim"), "precious\n");
  }
  {
    const PlantedLink h5(out, "snapshots.h5");
    { h5::File f = h5::File::Create(out / "snapshots.h5"); }
    EXPECT_TRUE(h5.VictimIntact());
    EXPECT_FALSE(fs::is_symlink(out / "snapshots.h5"));
  }
  {
    const PlantedLink tmp(out, fmt::format("summary.json.{}.tmp", ::getpid()));
    WriteFileAtomically(out / "summary.json", "{}\n");
    EXPECT_TRUE(tmp.VictimIntact());
    EXPECT_EQ(Slurp(out / "summary.json"), "{}\n");
  }
  // Through the executable: drumlab.log planted as a link.
  const fs::path job_out = TestDir("links-import") / "out";
  const PlantedLink log(job_out, "drumlab.log");
  const fs::path recording = testing::MakeCsvRecording(TestDir("links-frames"));
  std::string output;
  EXPECT_EQ(RunDrumlab("import " + recording.string() + " --roi 2,2,20,20 --out " + job_out.string(), &output), 1)
      << output;
  EXPECT_NE(output.find((job_out / "drumlab.log").string()), std::string::npos) << output;
  EXPECT_TRUE(log.VictimIntact());
}

// Names from data: a name becomes a path only as a direct child of its folder; a condition name
// cannot forge CSV rows; an experiment name with a dot is a name like any other.
TEST(RobustnessNames, ANameFromDataIsAChildOfItsFolderOrRefused) {
  const fs::path out = "/tmp/out";
  EXPECT_EQ(ChildPath(out, "rpm35_n800", "condition"), out / "rpm35_n800");
  EXPECT_EQ(ChildPath(out, "rpm3.5_n800", "condition"), out / "rpm3.5_n800");
  for (const std::string& bad : std::vector<std::string>{"", ".", "..", "../etc", "/etc/passwd", "a/b", "a\\b", "a\nb", std::string("a\0b", 3),
                                std::string(256, 'x')}) {
    EXPECT_THROW(ChildPath(out, bad, "condition"), InputError) << bad;
  }
  EXPECT_EQ(ConditionNameProblem("rpm35_n800"), "");
  EXPECT_NE(ConditionNameProblem("rpm35\nrpm35_n800,35,800,0,99"), "");
  EXPECT_NE(ConditionNameProblem("../../x"), "");

  std::string output;
  const fs::path recording = testing::MakeCsvRecording(TestDir("names-frames"));
  const fs::path dir = TestDir("names-import");
  EXPECT_EQ(RunDrumlab("import " + recording.string() + " --roi 2,2,20,20 --every-s 300 --rpm 15 --particles 600 "
                       "--condition \"$(printf 'a\\nforged,15,600,0,99,0,3')\" --curves-csv " + (dir / "c.csv").string() +
                       " --out " + (dir / "out").string(), &output),
            2)
      << output;
  EXPECT_NE(output.find("--condition"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(dir / "c.csv"));

  // A job whose experiment name holds a dot (a quoted TOML key) loads.
  const fs::path job_dir = TestDir("names-job");
  std::ofstream(job_dir / "curves.csv") << "condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n"
                                           "rpm1.5_n600,15,600,0,0,0.1,3\nrpm1.5_n600,15,600,1800,2,0.1,3\n";
  std::ofstream(job_dir / "job.toml") << "name = \"dotted\"\ndrum_config = \"" << kSource << "/data/paper/drum.toml\"\n"
                                      << "[experiments.\"rpm1.5_n600\"]\ncurves = \"curves.csv\"\nrpm = 15\n"
                                      << "particles = 600\n[lambda]\nmode = \"fixed\"\nvalue = 0.3\n";
  const calibration::Job job = calibration::LoadJob(job_dir / "job.toml");
  ASSERT_EQ(job.data.size(), 1u);
  EXPECT_EQ(job.data[0].curve.condition, "rpm1.5_n600");
}

// Inputs: a FIFO, a device or a directory is refused by name before anything blocks, and a read is
// bounded by the file's size.
TEST(RobustnessInputs, NonRegularInputsAreRefusedBeforeTheyBlock) {
  const fs::path dir = TestDir("inputs");
  const fs::path fifo = dir / "drum.toml";
  testing::MakeFifo(fifo);
  const testing::FifoRead config = testing::ReadFifo(fifo, [&] { config::Document::FromFile(fifo); });
  EXPECT_FALSE(config.blocked);
  EXPECT_NE(config.error.find("not a regular file (a FIFO)"), std::string::npos) << config.error;
  const fs::path h5_fifo = dir / "window.h5";
  testing::MakeFifo(h5_fifo);
  const testing::FifoRead h5 = testing::ReadFifo(h5_fifo, [&] { h5::File::OpenReadOnly(h5_fifo); });
  EXPECT_FALSE(h5.blocked);
  EXPECT_NE(h5.error.find("not a regular file"), std::string::npos) << h5.error;
  try {
    config::Document::FromFile("/dev/zero");
    ADD_FAILURE() << "/dev/zero read as a config";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/zero: not a regular file (a character device)"), std::string::npos)
        << e.what();
  }
  std::string output;
  EXPECT_EQ(RunDrumlab("synth frames --format csv --every-s 900 --particles /dev/zero --out " + (dir / "f").string(),
                       &output),
            1)
      << output;
  EXPECT_NE(output.find("/dev/zero: not a regular file"), std::string::npos) << output;
}

// Options: counts and coordinates are bounded where the options are parsed, with the config's bounds.
TEST(RobustnessOptions, CountsAndCoordinatesFromOptionsAreBoundedWhereParsed) {
  const fs::path dir = TestDir("options");
  const fs::path recording = testing::MakeCsvRecording(dir / "frames");
  const std::string import = "import " + recording.string() + " --out " + (dir / "out").string() + " ";
  const struct {
    std::string args, named;
  } cases[] = {
      {"simulate " + kSource + "/data/paper/drum.toml --threads 1000000 --out " + (dir / "sim").string(), "--threads"},
      {import + "--roi 2,2,20,20 --threads 1000000", "--threads"},
      {import + "--roi 0,0,4294967300,10", "4294967300"},
      {import + "--roi 'poly:0,0;nan,1;2,2'", "nan"},
      {import + "--roi 2,2,20,20 --drum 1e308,1e308,1e308", "1e308"},
      {"thermography emissivity " + (recording / "shot_0000.csv").string() +
           " --roi 2,2,4,4 --reference-roi 8,8,4,4 --distance-m 1e30",
       "distance"},
  };
  for (const auto& c : cases) {
    std::string output;
    EXPECT_EQ(RunDrumlab(c.args, &output), 2) << c.args << "\n" << output;
    EXPECT_NE(output.find(c.named), std::string::npos) << c.args << "\n" << output;
    EXPECT_EQ(output.find("-2147483648"), std::string::npos) << output;
    EXPECT_EQ(output.find("nan K"), std::string::npos) << output;
  }
}

// Nesting: JSON deeper than drumlab's own files is refused before it is built, by name.
TEST(RobustnessNesting, DeepJsonIsRefusedNamingTheFileBeforeAnyRecursion) {
  EXPECT_EQ(ParseJson("{\"a\": [[1]]}", "x.json")["a"][0][0], 1);
  // Balanced, so that a parser without a bound builds it whole (and a recursive walk overflows).
  const std::string deep = std::string(2'000'000, '[') + std::string(2'000'000, ']');
  try {
    ParseJson(deep, "summary.json");
    ADD_FAILURE() << "two million brackets parsed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("summary.json: JSON nested more than"), std::string::npos) << e.what();
  }
  // Through `report`, which reads every summary.json under its folder.
  const fs::path job = TestDir("nesting");
  fs::create_directories(job / "simulations" / "rpm15_n600");
  std::ofstream(job / "simulations" / "rpm15_n600" / "summary.json") << deep;
  std::string output;
  const int status = RunDrumlab("report " + job.string(), &output);
  EXPECT_TRUE(status == 0 || status == 1) << status << "\n" << output;
}

// Signals: SIGINT ends a command as an error that names it, in drumlab.log too, with exit 130;
// past `ulimit -f` a write fails naming its file instead of SIGXFSZ killing the process.
TEST(RobustnessSignals, SigintAndTheFileSizeLimitEndAsNamedErrors) {
  const fs::path dir = TestDir("signals");
  const fs::path out = dir / "sim";
  // A run of a few minutes, interrupted once its log exists.
  const std::string command = fmt::format(
      "{}/drumlab -q simulate {}/data/paper/drum.toml --set particles.count=200 --set run.threads=1 --out {} "
      ">{} 2>&1",
      DRUMLAB_BINARY_DIR, kSource, out.string(), (dir / "stderr.txt").string());
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", ("exec " + command).c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  for (int i = 0; i < 600 && !fs::exists(out / "drumlab.log"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_NE(Slurp(dir / "stderr.txt").find("interrupted by SIGINT"), std::string::npos) << Slurp(dir / "stderr.txt");
  EXPECT_NE(Slurp(out / "drumlab.log").find("interrupted by SIGINT"), std::string::npos);
  EXPECT_FALSE(fs::exists(out / "summary.json"));

  std::string output;
  const int limited = RunShell(fmt::format("ulimit -f 4; {}/drumlab -q synth frames --format csv --every-s 300 "
                                           "--duration-s 1800 --out {}",
                                           DRUMLAB_BINARY_DIR, (dir / "frames").string()),
                               &output);
  EXPECT_EQ(limited, 1) << output;
  EXPECT_NE(output.find("File too large"), std::string::npos) << output;
  EXPECT_NE(output.find((dir / "frames").string()), std::string::npos) << output;
}

// The silent-wrong and unclear cases of the issue, each refused naming what is wrong.
TEST(RobustnessClarity, QuotedKeysFullOutputsStaleTemporariesAndOutOfRangeValuesAreNamed) {
  const fs::path dir = TestDir("clarity");
  std::string output;
  // `"drum.rpm" = 3` is a key named drum.rpm with a dot in it: unknown, not drum.rpm.
  std::ofstream(dir / "quoted.toml") << "\"drum.rpm\" = 3\n";
  EXPECT_EQ(RunDrumlab("simulate " + (dir / "quoted.toml").string() + " --out " + (dir / "q").string(), &output), 2)
      << output;
  EXPECT_NE(output.find("key `\"drum.rpm\"`: unknown key"), std::string::npos) << output;
  // A non-integer or out-of-range count.
  for (const std::string v : {"40.5", "4294967336"}) {
    output.clear();
    EXPECT_EQ(RunDrumlab("simulate " + kSource + "/data/paper/drum.toml --set drum.inner_diameter_m=0.08 " +
                             "--set particles.count=" + v + " --out " + (dir / "n").string(),
                         &output),
              2)
        << output;
    EXPECT_NE(output.find("particles.count"), std::string::npos) << output;
    EXPECT_EQ(output.find("fill"), std::string::npos) << output;
  }
  // A recording manifest's reading times out of range name the file and the key.
  const fs::path frames = dir / "frames";
  fs::create_directories(frames);
  std::ofstream(frames / "recording.toml") << "condition = \"c\"\nrpm = 15\nparticles = 600\nroi = \"2,2,4,4\"\n"
                                              "drum = \"12,12,10\"\nevery_s = 300\nend_s = 1e300\nrepeats = 1\n"
                                              "format = \"csv\"\n";
  try {
    thermography::ImportConditionRecordings(frames, "", 0.0, 0);
    ADD_FAILURE() << "end_s = 1e300 accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("recording.toml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("end_s"), std::string::npos) << e.what();
  }
  // Standard output that cannot be written.
  output.clear();
  // (In a subshell, so that its stderr still reaches `output`.)
  EXPECT_EQ(RunShell(fmt::format("({}/drumlab config > /dev/full)", DRUMLAB_BINARY_DIR), &output), 1) << output;
  EXPECT_NE(output.find("cannot write the standard output"), std::string::npos) << output;
  // What a killed report and a killed atomic write left behind goes at the next lock of the folder.
  const pid_t dead = [] {
    const pid_t child = ::fork();
    if (child == 0) ::_exit(0);
    ::waitpid(child, nullptr, 0);
    return child;
  }();
  const fs::path job = dir / "job";
  fs::create_directories(job / fmt::format(".report.tmp-{}", dead) / "figures");
  std::ofstream(job / fmt::format("summary.json.{}.tmp", dead)) << "{";
  std::ofstream(job / fmt::format("summary.json.{}.tmp", ::getpid())) << "{";  // a live writer's: kept
  { const FolderLock lock(job, job / ".report.lock"); }
  EXPECT_FALSE(fs::exists(job / fmt::format(".report.tmp-{}", dead)));
  EXPECT_FALSE(fs::exists(job / fmt::format("summary.json.{}.tmp", dead)));
  EXPECT_TRUE(fs::exists(job / fmt::format("summary.json.{}.tmp", ::getpid())));
}

}  // namespace
}  // namespace drumlab
