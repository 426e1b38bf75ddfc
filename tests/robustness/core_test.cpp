// Core helpers that every reader and writer relies on for hostile input.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/folder_lock.h"
#include "drumlab/core/text.h"
#include "fifo.h"

namespace drumlab {
namespace {

TEST(RobustnessText, ValidUtf8KeepsValidTextAndReplacesEveryIllFormedByte) {
  const std::string valid = "rpm15 \xC2\xB1 1 SD, \xE2\x88\x86T, \xF0\x9F\x94\xA5";  // ±, ∆, 🔥
  EXPECT_EQ(ValidUtf8(valid), valid);
  const std::string fffd = "\xEF\xBF\xBD";
  EXPECT_EQ(ValidUtf8("a\xFF" "b"), "a" + fffd + "b");                      // never a lead byte
  EXPECT_EQ(ValidUtf8("\x80"), fffd);                                       // stray continuation
  EXPECT_EQ(ValidUtf8("\xC0\xAF"), fffd + fffd);                            // overlong '/'
  EXPECT_EQ(ValidUtf8("\xED\xA0\x80"), fffd + fffd + fffd);                 // surrogate U+D800
  EXPECT_EQ(ValidUtf8("\xF4\x90\x80\x80"), fffd + fffd + fffd + fffd);      // above U+10FFFF
  EXPECT_EQ(ValidUtf8("ok\xE2\x88"), "ok" + fffd + fffd);                   // truncated at the end
  EXPECT_EQ(ValidUtf8(std::string("a\0b", 3)), std::string("a\0b", 3));    // NUL is valid UTF-8
}

namespace fs = std::filesystem;

fs::path TestDir(const std::string& name) {
  const fs::path dir =
      fs::path(DRUMLAB_BINARY_DIR) / "tests" / "robustness_tmp" / ("core-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string CurvesError(const fs::path& path) {
  try {
    (void)ReadCurvesCsv(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(read without an error)";
}

TEST(RobustnessFiles, AFifoAsCurvesFileIsRefusedWithoutBlocking) {
  const fs::path dir = TestDir("fifo");
  testing::MakeFifo(dir / "curves.csv");
  const testing::FifoRead r = testing::ReadFifo(dir / "curves.csv", [&] { (void)ReadCurvesCsv(dir / "curves.csv"); });
  EXPECT_FALSE(r.blocked) << "reading a FIFO waited for a writer";
  EXPECT_EQ(r.error, (dir / "curves.csv").string() + ": not a regular file (a FIFO)");
  fs::remove_all(dir);
}

TEST(RobustnessFiles, ADirectoryAsCurvesFileIsNamedAsSuch) {
  const fs::path dir = TestDir("directory");
  EXPECT_EQ(CurvesError(dir), dir.string() + ": not a regular file (a directory)");
  fs::remove_all(dir);
}

TEST(RobustnessFiles, DevZeroAsCurvesFileIsRefusedBeforeReading) {
  EXPECT_EQ(CurvesError("/dev/zero"), "/dev/zero: not a regular file (a character device)");
}

TEST(RobustnessFiles, ACurvesFileOverTheBoundIsRefusedBeforeReading) {
  const fs::path dir = TestDir("large");
  // Sparse: 300 MiB of size, no disk used.
  { std::ofstream(dir / "curves.csv") << "condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n"; }
  fs::resize_file(dir / "curves.csv", std::uint64_t{300} << 20);
  EXPECT_EQ(CurvesError(dir / "curves.csv"),
            (dir / "curves.csv").string() +
                ": 314572800 bytes, more than the 268435456 bytes (256 MiB) a curves file may have");
  fs::remove_all(dir);
}

TEST(RobustnessFiles, ReadFileReadsRegularFilesOnlyAndWithinItsBound) {
  const fs::path dir = TestDir("readfile");
  WriteFileAtomically(dir / "a.txt", "0123456789");
  EXPECT_EQ(ReadFile(dir / "a.txt"), "0123456789");
  EXPECT_THROW((void)ReadFile(dir / "a.txt", 9), InputError);
  EXPECT_THROW((void)ReadFile("/dev/zero"), InputError);
  testing::MakeFifo(dir / "fifo");
  const testing::FifoRead r = testing::ReadFifo(dir / "fifo", [&] { (void)ReadFile(dir / "fifo"); });
  EXPECT_FALSE(r.blocked);
  EXPECT_EQ(r.error, (dir / "fifo").string() + ": not a regular file (a FIFO)");
  fs::remove_all(dir);
}

// `# std ddof=banana` was read as ddof 0 by atoi.
TEST(RobustnessFiles, ACurvesFileWithADdofOtherThanZeroOrOneIsRefused) {
  const fs::path dir = TestDir("ddof");
  { std::ofstream(dir / "curves.csv") << "# std ddof=banana\ncondition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n"; }
  EXPECT_EQ(CurvesError(dir / "curves.csv"), (dir / "curves.csv").string() + ":1: ddof must be 0 or 1, got `banana`");
  fs::remove_all(dir);
}

// Found by the hostile campaign: a time of 1e308 s ran the thermal integration for ever, a rise of
// 1e308 K failed every evaluation without naming the file.
TEST(RobustnessFiles, CurvesValuesOutsideWhatADrumCanMeasureAreRefusedNamingLineAndColumn) {
  const fs::path dir = TestDir("curves-range");
  const std::string header = "condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n";
  {
    std::ofstream(dir / "time.csv") << header << "a,15,600,0,0,0.1,3\na,15,600,1e308,2,0.1,3\n";
    std::ofstream(dir / "rise.csv") << header << "a,15,600,0,0,0.1,3\na,15,600,1800,1e308,0.1,3\n";
  }
  EXPECT_EQ(CurvesError(dir / "time.csv"),
            (dir / "time.csv").string() + ":3: column `time_s`: 1e308 is outside [0, 1e+06]");
  EXPECT_EQ(CurvesError(dir / "rise.csv"),
            (dir / "rise.csv").string() + ":3: column `temperature_rise_K`: 1e308 is outside [-1000, 1000]");
  fs::remove_all(dir);
}

// A curves file saved by a spreadsheet starts with a UTF-8 byte-order mark; it was refused with a
// header that looked identical to the expected one (hostile campaign).
TEST(RobustnessFiles, ACurvesFileWithAByteOrderMarkIsRead) {
  const fs::path dir = TestDir("bom");
  {
    std::ofstream(dir / "curves.csv") << "\xEF\xBB\xBF" << "condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats\n"
                                         "rpm15_n600,15,600,0,0,0.1,3\nrpm15_n600,15,600,1800,2,0.1,3\n";
  }
  const std::vector<ExperimentCurve> curves = ReadCurvesCsv(dir / "curves.csv");
  ASSERT_EQ(curves.size(), 1u);
  EXPECT_EQ(curves[0].condition, "rpm15_n600");
  EXPECT_EQ(curves[0].temperature_rise_K.back(), 2.0);
  fs::remove_all(dir);
}

std::string LockError(const fs::path& dir) {
  try {
    const FolderLock lock(dir);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "(locked without an error)";
}

// Two writers on one --out (issue 15 item 3): the second is refused naming the holder, and a holder
// killed with SIGKILL (no destructor, no cleanup) does not block the next run.
TEST(RobustnessFolderLock, ASecondWriterIsRefusedNamingTheHolderPidAndAKilledHolderDoesNotBlock) {
  const fs::path dir = TestDir("lock");
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    try {
      const FolderLock lock(dir);
      (void)!::write(ready[1], "x", 1);
      ::pause();
    } catch (...) {
    }
    ::_exit(3);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  EXPECT_EQ(LockError(dir), fmt::format("{} is in use by another drumlab process (PID {}, lock {}); wait for it to "
                                        "end or choose another --out",
                                        dir.string(), child, (dir / ".drumlab.lock").string()));
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  ::close(ready[0]);
  ::close(ready[1]);
  EXPECT_EQ(LockError(dir), "(locked without an error)");
  {
    const FolderLock lock(dir);
    EXPECT_EQ(ReadFile(dir / ".drumlab.lock"), fmt::format("{}\n", ::getpid()));
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace drumlab
