// Through the executable: one writer per output folder, and every number of a command line checked
// before the first output is written.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "drumlab/core/folder_lock.h"
#include "recording.h"
#include "run_drumlab.h"

namespace drumlab {
namespace {

namespace fs = std::filesystem;

using testing::RunDrumlab;

fs::path TestDir(const std::string& name) {
  const fs::path dir = fs::path(DRUMLAB_BINARY_DIR) / "tests" / "robustness_tmp" / fmt::format("cli-{}-{}", name, ::getpid());
  fs::remove_all(dir);
  return dir;
}

const std::string kSource = DRUMLAB_SOURCE_DIR;
// A job of one condition on measured curves, so that it loads in a moment.
fs::path MakeJob(const fs::path& dir) {
  fs::create_directories(dir);
  std::ofstream(dir / "curves.csv") << "condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n"
                                       "rpm15_n600,15,600,0,0,0.1,3\nrpm15_n600,15,600,1800,2,0.1,3\n";
  std::ofstream(dir / "job.toml") << "name = \"locked\"\ndrum_config = \"" << kSource << "/data/paper/drum.toml\"\n"
                                  << "[experiments.rpm15_n600]\ncurves = \"curves.csv\"\nrpm = 15\nparticles = 600\n"
                                  << "[lambda]\nmode = \"fixed\"\nvalue = 0.3\n";
  return dir / "job.toml";
}

// This process holds the folder's lock, as a running writer would: each writer command is refused
// with exit 2, naming the folder and this PID, and writes nothing.
TEST(RobustnessFolderLock, EveryWriterCommandIsRefusedWhileAnotherHoldsItsFolder) {
  const fs::path dir = TestDir("locked");
  const FolderLock held(dir);
  const std::string refused = fmt::format("{} is in use by another drumlab process (PID {}, lock {})", dir.string(),
                                          ::getpid(), (dir / ".drumlab.lock").string());
  const std::string out = " --out " + dir.string();
  const fs::path recording = testing::MakeCsvRecording(TestDir("locked-frames"));
  const fs::path job = MakeJob(TestDir("locked-job"));
  for (const std::string& command :
       {"simulate " + kSource + "/data/paper/drum.toml" + out, "import " + recording.string() + " --roi 2,2,20,20" + out,
        "calibrate " + job.string() + out, "diagnose " + job.string() + out,
        "reproduce --data " + job.parent_path().string() + out, "synth frames --format csv --every-s 900" + out,
        "synth experiment " + kSource + "/data/embedded/truth.toml" + out}) {
    std::string output;
    EXPECT_EQ(RunDrumlab(command, &output), 2) << command << "\n" << output;
    EXPECT_NE(output.find(refused), std::string::npos) << command << "\n" << output;
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1) << "only the lock file";
  fs::remove_all(dir);
  fs::remove_all(recording);
  fs::remove_all(job.parent_path());
}

TEST(RobustnessFolderLock, ReportKeepsItsLockBesideTheFolderItReplaces) {
  const fs::path dir = TestDir("report");
  const FolderLock held(dir / "report", dir / ".report.lock");
  std::string output;
  EXPECT_EQ(RunDrumlab("report " + dir.string(), &output), 2) << output;
  EXPECT_NE(output.find(fmt::format("{} is in use by another drumlab process (PID {}, lock {})",
                                    (dir / "report").string(), ::getpid(), (dir / ".report.lock").string())),
            std::string::npos)
      << output;
  fs::remove_all(dir);
}

// `--every-s -1` used to fail after roi.csv and roi.h5 were written, `--every-s 1e-9` to allocate
// 2.1 GB of sampling times before bad_alloc.
TEST(RobustnessImport, ABadSamplingIntervalIsRefusedBeforeAnyOutput) {
  const fs::path dir = TestDir("every");
  const fs::path recording = testing::MakeCsvRecording(TestDir("every-frames"));
  std::string output;
  const std::string import = "import " + recording.string() + " --roi 2,2,20,20 --out " + dir.string();
  EXPECT_EQ(RunDrumlab(import + " --every-s -1", &output), 2) << output;
  EXPECT_NE(output.find("usage error: --every-s must be a finite number of seconds > 0, got -1"), std::string::npos)
      << output;
  EXPECT_FALSE(fs::exists(dir));
  output.clear();
  EXPECT_EQ(RunDrumlab(import + " --every-s nan", &output), 2) << output;
  EXPECT_FALSE(fs::exists(dir));
  output.clear();
  EXPECT_EQ(RunDrumlab(import + " --every-s 1e-9", &output), 2) << output;
  EXPECT_NE(output.find("usage error: sampling every 1e-09 s up to 1800 s gives 1.8e+12 sampling times, more than "
                        "the 1000000 allowed; sample at a longer interval"),
            std::string::npos)
      << output;
  EXPECT_FALSE(fs::exists(dir / "roi.csv"));
  EXPECT_FALSE(fs::exists(dir / "roi.h5"));
  output.clear();
  EXPECT_EQ(RunDrumlab(import + " --sample-tolerance-s -1 --every-s 300", &output), 2) << output;
  EXPECT_FALSE(fs::exists(dir / "roi.csv"));
  output.clear();
  EXPECT_EQ(RunDrumlab(import + " --every-s 300", &output), 0) << output;  // the recording itself is fine
  EXPECT_TRUE(fs::exists(dir / "samples.csv"));
  fs::remove_all(dir);
  fs::remove_all(recording);
}

// A repeat that cannot be read used to fail after the earlier repeats' roi.csv and roi.h5 were
// written: now every repeat is imported before the first file is written.
TEST(RobustnessImport, ABadRepeatLeavesNoOutputOfTheEarlierOnes) {
  const fs::path dir = TestDir("repeats");
  const fs::path good = testing::MakeCsvRecording(TestDir("repeats-good"));
  const fs::path bad = TestDir("repeats-bad");
  fs::create_directories(bad);
  std::ofstream(bad / "shot_0000.csv") << "1,2\n3\n";  // ragged matrix
  std::string output;
  EXPECT_EQ(RunDrumlab(fmt::format("import {} {} --repeats --roi 0,0,1,1 --out {}", good.string(), bad.string(),
                                   dir.string()),
                       &output),
            1)
      << output;
  EXPECT_NE(output.find((bad / "shot_0000.csv").string()), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(dir / "repeat_0")) << "no output of the good repeat";
  EXPECT_FALSE(fs::exists(dir / "summary.json"));
  fs::remove_all(dir);
  fs::remove_all(good);
  fs::remove_all(bad);
}

// Camera settings come from the file: a NaN emissivity in a SEQ file is the file's fault (exit 1,
// file named, nothing written), and the user can replace it with --emissivity.
TEST(RobustnessImport, NanCameraSettingsInAFileAreNamedAndCanBeOverridden) {
  const fs::path dir = TestDir("nan-camera");
  const fs::path frames = TestDir("nan-camera-frames");
  std::string output;
  ASSERT_EQ(RunDrumlab(fmt::format("synth frames --format seq --every-s 600 --duration-s 600 --stated-emissivity "
                                   "0.625 --width 64 --height 48 --drum 32,24,20 --out {}",
                                   frames.string()),
                       &output),
            0)
      << output;
  // Replace every float32 0.625 (exact in binary) with a NaN: the stated emissivity.
  const fs::path seq = frames / "seq" / "recording.seq";
  std::string bytes;
  {
    std::ifstream in(seq, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string emissivity("\x00\x00\x20\x3f", 4), nan("\x00\x00\xc0\x7f", 4);
  int patched = 0;
  for (std::size_t i = bytes.find(emissivity); i != std::string::npos; i = bytes.find(emissivity, i + 4), ++patched)
    bytes.replace(i, 4, nan);
  ASSERT_GE(patched, 1);
  const fs::path hostile = frames / "nan.seq";
  std::ofstream(hostile, std::ios::binary) << bytes;
  output.clear();
  const std::string import = fmt::format("import {} --roi 20,15,8,8 --out {}", hostile.string(), dir.string());
  EXPECT_EQ(RunDrumlab(import, &output), 1) << output;
  EXPECT_NE(output.find(hostile.string() + "#0: the camera settings stated in the file (after overrides): emissivity "
                                           "must be in (0, 1], got nan; state the value with its option"),
            std::string::npos)
      << output;
  EXPECT_FALSE(fs::exists(dir / "roi.csv"));
  output.clear();
  EXPECT_EQ(RunDrumlab(import + " --emissivity 0.625", &output), 0) << output;
  EXPECT_TRUE(fs::exists(dir / "summary.json"));
  output.clear();
  EXPECT_EQ(RunDrumlab(import + " --emissivity nan", &output), 2) << output;
  EXPECT_NE(output.find("usage error: object parameters: emissivity must be in (0, 1], got nan"), std::string::npos)
      << output;
  fs::remove_all(dir);
  fs::remove_all(frames);
}

}  // namespace
}  // namespace drumlab
