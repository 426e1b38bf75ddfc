// Commands under mpirun: reproduce farms its calibration out to the worker ranks and rank 0 alone
// writes the output folder; a command that uses no ranks is refused instead of running once per
// rank into one folder.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "run_drumlab.h"
#include "tiny_dataset.h"

namespace {

namespace fs = std::filesystem;

struct Result {
  int exit_code = -1;
  std::string output;
};

// Root in containers needs OpenMPI's explicit consent; OpenMPI's plugins keep allocations until
// exit, which LeakSanitizer would report from libmpi in the sanitizer build (address and UB checks
// stay on), as for CalibrationMpiFarm.
Result RunUnderMpi(const std::string& args) {
  Result r;
  r.exit_code = drumlab::testing::RunShell("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1 "
                                           "ASAN_OPTIONS=detect_leaks=0 " +
                                               std::string(DRUMLAB_MPIEXEC) + " -np 2 --oversubscribe " +
                                               DRUMLAB_BINARY_DIR + "/drumlab " + args,
                                           &r.output);
  return r;
}

fs::path TinyDataset(const fs::path& dir) {
  return drumlab::testing::TinyDataset(dir, std::string(drumlab::testing::kTinyExperiment) + "[lambda]\nmode = \"shared\"\n");
}

TEST(CliMpi, ReproduceRunsWithWorkerRanksAndRankZeroAloneWritesTheFolder) {
  const fs::path data = TinyDataset(fs::temp_directory_path() / "drumlab_mpi_reproduce_data");
  const fs::path out = fs::temp_directory_path() / "drumlab_mpi_reproduce_out";
  fs::remove_all(out);
  const Result r = RunUnderMpi("reproduce --data " + data.string() + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("MPI: rank 0 drives the job, 1 worker ranks run the evaluations"), std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("is in use by another drumlab process"), std::string::npos) << r.output;
  for (const char* file : {"summary.json", "calibration/summary.json", "diagnosis/diagnosis.json",
                           "report/index.html", "simulations/rpm15_n30/summary.json"}) {
    EXPECT_TRUE(fs::exists(out / file)) << file << "\n" << r.output;
  }
  fs::remove_all(out);
  fs::remove_all(data);
}

// `mpirun -np N drumlab calibrate` spreads an emulator's design over the worker ranks (issue 25
// item 7): the design's windows are run by rank 1 and stored, the fit and its confirmation
// follow on rank 0, and a second run under mpirun reads the whole design from the store.
TEST(CliMpi, AnEmulatorDesignIsFarmedOverTheWorkerRanks) {
  const fs::path data = TinyDataset(fs::temp_directory_path() / "drumlab_mpi_emulator_data");
  std::ofstream(data / "job.toml", std::ios::app) << "[parameters.dynamic_friction]\nlower = 0.3\nupper = 0.6\n"
                                                     "[emulator]\nenabled = true\ndesign_points = 6\n"
                                                     "max_refinements = 0\nsteps = 200\nburn_in = 50\n"
                                                     "[algorithm]\nname = \"SBPLX\"\n";
  const fs::path out = fs::temp_directory_path() / "drumlab_mpi_emulator_out";
  fs::remove_all(out);
  const std::string command = "calibrate " + (data / "job.toml").string() + " --out " + out.string();
  const Result r = RunUnderMpi(command);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("MPI: rank 0 drives the job, 1 worker ranks run the evaluations"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("emulator design: 0 of 6 windows stored; 6 to run"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("MPI worker slot(s)"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(out / "emulator.json")) << r.output;
  int points = 0;
  for (const auto& e : fs::directory_iterator(data / "mechanics" / "design")) points += e.path().extension() == ".json";
  // The reference point's other beds run on rank 0 (EvaluateBeds), stored beside the design.
  EXPECT_EQ(points, 10) << "six design points, the confirmation and the reference point on 3 more beds";
  fs::remove_all(out);
  const Result again = RunUnderMpi(command);
  ASSERT_EQ(again.exit_code, 0) << again.output;
  // Nothing runs again: the six design windows and the beds come from the store, and so does the
  // confirmation window, since the fit lands on the same point (of the flat objective's equal
  // values the smallest x, not the one whose thread finished first).
  EXPECT_EQ(again.output.find("to run"), std::string::npos) << "a stored window was run again\n" << again.output;
  fs::remove_all(out);
  fs::remove_all(data);
}

TEST(CliMpi, ACommandWithoutWorkerRanksIsRefusedUnderMpi) {
  const fs::path data = TinyDataset(fs::temp_directory_path() / "drumlab_mpi_diagnose_data");
  const fs::path out = fs::temp_directory_path() / "drumlab_mpi_diagnose_out";
  fs::remove_all(out);
  const Result r = RunUnderMpi("diagnose " + (data / "job.toml").string() + " --out " + out.string());
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("drumlab diagnose does not use MPI ranks (calibrate and reproduce do); run it without "
                          "mpirun"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(out));
  fs::remove_all(data);
}

}  // namespace
