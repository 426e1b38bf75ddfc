// A full disk (issue 15 item 4): every writer ends with exit 1 and a message naming the file, never
// a crash, and leaves no temporary or partial file. Runs on a small tmpfs; skips where it cannot
// be mounted.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"
#include "drumlab/h5/h5.h"
#include "recording.h"
#include "run_drumlab.h"
#include "tmpfs.h"

namespace drumlab {
namespace {

namespace fs = std::filesystem;

using testing::RunDrumlab;

fs::path MountDir(const std::string& name) {
  return fs::path(DRUMLAB_BINARY_DIR) / "tests" / "robustness_tmp" / ("diskfull-" + name + "-" + std::to_string(::getpid()));
}

#define MOUNT_OR_SKIP(disk)                                                          \
  if (!(disk).mounted()) GTEST_SKIP() << "cannot mount a tmpfs: " << (disk).why_not()

const std::string kSmallRun = std::string(DRUMLAB_SOURCE_DIR) +
                              "/data/embedded/drum.toml --set particles.count=30 --set run.settle_max_s=0.1 "
                              "--set thermal.window_start_s=0.1 --set thermal.window_length_s=0.1 "
                              "--set run.duration_s=10 --set particles.packings=1";

TEST(RobustnessDiskFull, ImportExitsOneNamingRoiH5AndLeavesNoTemporary) {
  testing::SmallTmpfs disk(MountDir("import"), 256 << 10);
  MOUNT_OR_SKIP(disk);
  const fs::path recording = testing::MakeCsvRecording(MountDir("import-frames"));
  disk.Fill(12 << 10);  // room for the lock file, drumlab.log (written line by line) and roi.csv, not for roi.h5
  std::string output;
  const fs::path out = disk.dir() / "imp";
  EXPECT_EQ(RunDrumlab("import " + recording.string() + " --roi 2,2,20,20 --out " + out.string(), &output), 1)
      << output;
  EXPECT_NE(output.find("cannot write " + (out / "roi.h5").string() + ": No space left on device"),
            std::string::npos)
      << output;
  const auto left = disk.Left("imp");
  EXPECT_EQ(std::count_if(left.begin(), left.end(), [](const std::string& n) { return n.ends_with(".tmp"); }), 0);
  EXPECT_FALSE(fs::exists(out / "roi.h5"));
  EXPECT_FALSE(fs::exists(out / "summary.json"));
  fs::remove_all(recording);
}

TEST(RobustnessDiskFull, SimulateExitsOneNamingResultsH5AndLeavesNoTemporary) {
  testing::SmallTmpfs disk(MountDir("simulate"), 256 << 10);
  MOUNT_OR_SKIP(disk);
  disk.Fill(40 << 10);  // config.toml and timeseries.csv fit, results.h5 (45 KB) does not
  std::string output;
  const fs::path out = disk.dir() / "sim";
  EXPECT_EQ(RunDrumlab("simulate " + kSmallRun + " --out " + out.string(), &output), 1) << output;
  EXPECT_NE(output.find("cannot write " + (out / "results.h5").string() + ": No space left on device"),
            std::string::npos)
      << output;
  for (const auto& name : disk.Left("sim")) EXPECT_FALSE(name.ends_with(".tmp")) << name;
  EXPECT_FALSE(fs::exists(out / "results.h5"));
}

TEST(RobustnessDiskFull, SnapshotsOnAFullDiskExitOneNamingSnapshotsH5AndAreRemoved) {
  testing::SmallTmpfs disk(MountDir("snapshots"), 256 << 10);
  MOUNT_OR_SKIP(disk);
  disk.Fill(40 << 10);  // the snapshots (70 KB) outgrow it during the run
  std::string output;
  const fs::path out = disk.dir() / "sim";
  EXPECT_EQ(RunDrumlab("simulate " + kSmallRun + " --set output.snapshot_interval_s=0.02 --out " + out.string(),
                       &output),
            1)
      << output;
  EXPECT_NE(output.find((out / "snapshots.h5").string()), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(out / "snapshots.h5"));
  EXPECT_FALSE(fs::exists(out / "snapshots.xdmf"));
  EXPECT_FALSE(fs::exists(out / "snapshots_xdmf2.xmf"));
}

// In a child process, as the crash was in HDF5's exit handler, after the error had been reported.
TEST(RobustnessDiskFull, H5WriteAtomicallyThrowsNamingTheFileAndTheProcessExitsCleanly) {
  testing::SmallTmpfs disk(MountDir("h5"), 256 << 10);
  MOUNT_OR_SKIP(disk);
  disk.Fill(8 << 10);
  const fs::path path = disk.dir() / "big.h5";
  EXPECT_EXIT(
      {
        const std::vector<double> values(20000, 1.5);
        int code = 2;  // no error at all
        try {
          h5::WriteAtomically(path, [&](h5::File& f) { f.WriteDoubles("values", values, {values.size()}); });
        } catch (const RuntimeFailure& e) {
          const bool named = std::string(e.what()) == "cannot write " + path.string() + ": No space left on device";
          code = named && disk.Left().empty() ? 1 : 3;
        }
        std::exit(code);
      },
      ::testing::ExitedWithCode(1), "");
}

}  // namespace
}  // namespace drumlab
