// `drumlab simulate --resume`: a run killed (SIGKILL) past a restart file and resumed ends
// with the files of an uninterrupted run, bit for bit; a resume with other inputs or a damaged
// restart is refused naming the file and changes nothing.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <hdf5.h>
#include <nlohmann/json.hpp>

#include "drumlab/h5/h5.h"
#include "run_drumlab.h"

namespace {

namespace fs = std::filesystem;

struct Result {
  int exit_code = -1;
  std::string output;
};

const std::string kDrumlab = std::string(DRUMLAB_BINARY_DIR) + "/drumlab";

Result RunDrumlab(const std::string& args) {
  Result r;
  r.exit_code = drumlab::testing::RunDrumlab(args, &r.output);
  return r;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// 24 grains, 0.3 s of rotation on one thread: each run takes a fraction of a second. The restart
// interval is no multiple of the frame, row or snapshot intervals, so a restart falls inside a
// frame, a replay block and a time-series interval.
fs::path WriteConfig(const fs::path& dir, const std::string& mode) {
  fs::create_directories(dir);
  const fs::path p = dir / (mode + ".toml");
  std::ofstream(p) << "[particles]\ncount = 24\n[drum]\nrpm = 55.0\n"
                      "[run]\nthreads = 1\ntime_step_s = 2e-5\nsettle_max_s = 0.1\nduration_s = "
                   << (mode == "direct" ? "0.3" : "20.0")
                   << "\nlog_every_steps = 5000\nrestart_every_s = 0.033\n"
                      "[thermal]\nmode = \""
                   << mode
                   << "\"\nlambda = 0.19\nsample_interval_s = 0.002\nreplay_step_s = 0.02\noutput_interval_s = 0.01\n"
                      "window_start_s = 0.05\nwindow_length_s = 0.24\n"
                      "[output]\nsnapshot_interval_s = 0.05\ntimeseries_interval_s = 0.01\n";
  return p;
}

fs::path Fresh(const std::string& name) {
  const fs::path dir = fs::path(DRUMLAB_BINARY_DIR) / "tests" / ("resume_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// True when OUT holds time-series rows and snapshots after its restart.h5, which itself counts a
// snapshot: a resume then has rows and snapshots to cut back, and a snapshot file to continue. Reads the counters the restart keeps (docs/data-layout.md).
bool OutputsPastTheRestart(const fs::path& out) {
  try {
    const drumlab::h5::File f = drumlab::h5::File::OpenReadOnly(out / "restart.h5");
    const drumlab::h5::Group run = f.OpenGroup("restart/simulation/run");
    const std::string xdmf = Slurp(out / "snapshots.xdmf");
    std::size_t snapshots = 0;
    for (std::size_t at = xdmf.find("<Grid Name=\"step"); at != std::string::npos; at = xdmf.find("<Grid Name=\"step", at + 1))
      ++snapshots;
    return static_cast<std::int64_t>(fs::file_size(out / "timeseries.csv")) > run.IntAttribute("timeseries_bytes") &&
           run.IntAttribute("snapshots") > 0 && static_cast<std::int64_t>(snapshots) > run.IntAttribute("snapshots");
  } catch (const std::exception&) {
    return false;  // not written yet
  }
}

// Starts `drumlab simulate CONFIG --out OUT` and SIGKILLs it once it has written rows and a
// snapshot after its latest restart; true when the kill landed before the run ended.
bool KillPastARestart(const fs::path& config, const fs::path& out) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    ::execl(kDrumlab.c_str(), kDrumlab.c_str(), "-q", "simulate", config.c_str(), "--out", out.c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  int status = 0;
  while (!OutputsPastTheRestart(out) && std::chrono::steady_clock::now() < deadline) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return false;  // ended first
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
}

// summary.json without what a clock or the host decides, and without the config (the straight
// run has no restart interval).
nlohmann::json Numbers(const fs::path& summary) {
  nlohmann::json j = nlohmann::json::parse(Slurp(summary));
  for (const char* k : {"total_wall_s", "wall_time_s", "particle_steps_per_s", "timing_s", "run_info", "config"}) j.erase(k);
  j["thermal"].erase("mechanics_wall_s");
  j["thermal"].erase("thermal_wall_s");
  return j;
}

void ExpectSameRun(const fs::path& straight, const fs::path& resumed) {
  for (const char* f : {"curve.csv", "timeseries.csv", "snapshots.xdmf", "snapshots_xdmf2.xmf"}) {
    ASSERT_TRUE(fs::exists(resumed / f)) << f;
    EXPECT_EQ(Slurp(straight / f), Slurp(resumed / f)) << f;
  }
  const nlohmann::json a_sum = Numbers(straight / "summary.json"), b_sum = Numbers(resumed / "summary.json");
  EXPECT_EQ(a_sum, b_sum) << "summary.json differs: " << nlohmann::json::diff(a_sum, b_sum).dump(1);
  const drumlab::h5::File a = drumlab::h5::File::OpenReadOnly(straight / "snapshots.h5");
  const drumlab::h5::File b = drumlab::h5::File::OpenReadOnly(resumed / "snapshots.h5");
  const drumlab::h5::Group all_a = a.OpenGroup("particles/all"), all_b = b.OpenGroup("particles/all");
  ASSERT_EQ(all_a.Children(), all_b.Children());
  for (const std::string& field : all_a.Children()) {
    if (field == "radius" || field == "material") continue;
    for (const char* d : {"value", "time"}) {
      EXPECT_EQ(all_a.ReadDoubles(field + "/" + d), all_b.ReadDoubles(field + "/" + d)) << field << "/" << d;
    }
    EXPECT_EQ(all_a.ReadInts(field + "/step"), all_b.ReadInts(field + "/step")) << field;
  }
  const drumlab::h5::File ra = drumlab::h5::File::OpenReadOnly(straight / "results.h5");
  const drumlab::h5::File rb = drumlab::h5::File::OpenReadOnly(resumed / "results.h5");
  for (const char* d : {"thermal/curve/mean_rise_K", "thermal/curve/std_K", "thermal/final/temperature_K",
                        "thermal/final/position_m", "thermal/heat/generated_J"}) {
    EXPECT_EQ(ra.ReadDoubles(d), rb.ReadDoubles(d)) << d;
  }
  // A stored window keeps the bed frames the recorder took before and after the restart.
  if (ra.Exists("thermal/window")) {
    ASSERT_TRUE(ra.Exists("thermal/window/bed_frames"));
    EXPECT_GT(ra.OpenGroup("thermal/window/bed_frames").IntAttribute("frames"), 1);
    EXPECT_EQ(ra.ReadDoubles("thermal/window/bed_frames/time_s"), rb.ReadDoubles("thermal/window/bed_frames/time_s"));
    for (const char* d : {"thermal/window/bed_frames/position_m", "thermal/window/bed_frames/axial_m"})
      EXPECT_EQ(ra.ReadFloats(d), rb.ReadFloats(d)) << d;
  }
}

// Straight through (no restart files) against killed past a restart and resumed, with a
// half-written temporary of a restart (a kill inside the write) left in the folder.
void KillAndResume(const std::string& mode) {
  const fs::path dir = Fresh(mode);
  const fs::path config = WriteConfig(dir, mode);
  const fs::path straight = dir / "straight", resumed = dir / "resumed";
  Result r = RunDrumlab("simulate " + config.string() + " --out " + straight.string() + " --set run.restart_every_s=0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_FALSE(fs::exists(straight / "restart.h5"));
  ASSERT_TRUE(KillPastARestart(config, resumed)) << "the run ended before the kill";
  ASSERT_FALSE(fs::exists(resumed / "summary.json"));
  ASSERT_TRUE(OutputsPastTheRestart(resumed));
  const std::string restart = Slurp(resumed / "restart.h5");
  std::ofstream(resumed / "restart.h5.4242.tmp", std::ios::binary) << restart.substr(0, restart.size() / 2);
  r = RunDrumlab("simulate " + config.string() + " --out " + resumed.string() + " --resume");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(fs::exists(resumed / "restart.h5.4242.tmp"));
  // The log goes on: the killed run's lines (it settled the bed), then the resumed run's.
  const std::string log = Slurp(resumed / "drumlab.log");
  const std::size_t settled = log.find("packing: "), resumed_at = log.find("resumed from " + (resumed / "restart.h5").string() + " at drum time");
  EXPECT_NE(settled, std::string::npos);
  EXPECT_NE(resumed_at, std::string::npos);
  EXPECT_LT(settled, resumed_at);
  ExpectSameRun(straight, resumed);
}

TEST(Resume, KilledDirectRunResumesBitForBit) { KillAndResume("direct"); }
TEST(Resume, KilledReplayRunResumesBitForBit) { KillAndResume("replay"); }

// Without --resume a run starts its outputs anew: timeseries.csv held the earlier run's rows,
// then this run's with the clock from 0 again.
TEST(Resume, ARunWithoutResumeIntoAnOldFolderStartsItsOutputsAnew) {
  const fs::path dir = Fresh("rerun");
  const fs::path config = WriteConfig(dir, "direct");
  const fs::path once = dir / "once", twice = dir / "twice";
  const std::string args = " --set run.restart_every_s=0 --set run.duration_s=0.1";
  Result r = RunDrumlab("simulate " + config.string() + " --out " + once.string() + args);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (int k = 0; k < 2; ++k) {
    r = RunDrumlab("simulate " + config.string() + " --out " + twice.string() + args);
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  EXPECT_EQ(Slurp(twice / "timeseries.csv"), Slurp(once / "timeseries.csv"));
  ExpectSameRun(once, twice);
}

// Every file of a folder with its content.
std::map<std::string, std::string> Contents(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) m[fs::relative(e.path(), dir).string()] = Slurp(e.path());
  return m;
}

// A finished run with its last restart file, for the refusals below.
fs::path RunWithRestart(const std::string& name, fs::path* config) {
  const fs::path dir = Fresh(name);
  *config = WriteConfig(dir, "direct");
  const fs::path out = dir / "out";
  const Result r = RunDrumlab("simulate " + config->string() + " --out " + out.string() + " --set run.duration_s=0.05");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out / "restart.h5"));
  return out;
}

TEST(Resume, OtherInputsAreRefusedNamingTheLineAndChangeNothing) {
  fs::path config;
  const fs::path out = RunWithRestart("other_inputs", &config);
  const auto before = Contents(out);
  const std::string resume = "simulate " + config.string() + " --out " + out.string() + " --set run.duration_s=0.05 ";
  Result r = RunDrumlab(resume + "--resume --set drum.rpm=30");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find((out / "restart.h5").string()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the restart has `rpm = 55.0`, the current config has `rpm = 30.0`"), std::string::npos)
      << r.output;
  r = RunDrumlab(resume + "--resume --threads 2");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("written with 1 threads, this run has 2"), std::string::npos) << r.output;
  EXPECT_EQ(Contents(out), before);
  // The restart interval decides no result: another one resumes.
  r = RunDrumlab(resume + "--resume --set run.restart_every_s=0.01");
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

TEST(Resume, MissingOrDamagedRestartIsRefusedNamingTheFile) {
  fs::path config;
  const fs::path out = RunWithRestart("damaged", &config);
  const fs::path restart = out / "restart.h5";
  const std::string resume = "simulate " + config.string() + " --out " + out.string() + " --set run.duration_s=0.05 --resume";
  const std::string image = Slurp(restart);
  std::ofstream(restart, std::ios::binary | std::ios::trunc) << image.substr(0, image.size() / 3);
  Result r = RunDrumlab(resume);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find(restart.string()), std::string::npos) << r.output;
  fs::remove(restart);
  r = RunDrumlab(resume);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("no restart file " + restart.string()), std::string::npos) << r.output;
}

// Overwrites value `index` of the double dataset `name` in place (H5Dwrite on the existing
// dataset): the file stays a valid HDF5 file, only its numbers are wrong, as after a bit flip
// on disk, which HDF5 does not notice (it keeps no checksum of contiguous data).
void DamageDouble(const fs::path& file, const std::string& name, std::size_t index, double value) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0) << file;
  const hid_t d = H5Dopen2(f, name.c_str(), H5P_DEFAULT);
  ASSERT_GE(d, 0) << name;
  const hid_t space = H5Dget_space(d);
  std::vector<double> data(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  ASSERT_LT(index, data.size()) << name;
  ASSERT_GE(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), 0) << name;
  data[index] = value;
  ASSERT_GE(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), 0) << name;
  H5Sclose(space);
  H5Dclose(d);
  ASSERT_GE(H5Fclose(f), 0) << file;
}

struct Damage {
  std::string dataset;  // under restart/simulation/dem/state
  std::size_t index;  // of the value, row-major
  double value;
  std::string what;  // the refusal's words after "damaged: "
};

void PrintTo(const Damage& d, std::ostream* os) { *os << d.dataset << "[" << d.index << "] = " << d.value; }

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class DamagedRestart : public ::testing::TestWithParam<Damage> {};

// A restart file whose particle data are damaged (HDF5 reads them as numbers) is refused before
// the run continues, naming the file and the particle, instead of surfacing as a DEM blow-up
// some steps later (issue 27).
TEST_P(DamagedRestart, IsRefusedNamingTheFileAndTheParticle) {
  const Damage& damage = GetParam();
  fs::path config;
  const fs::path out = RunWithRestart("damaged_" + damage.dataset + std::to_string(damage.index), &config);
  const fs::path restart = out / "restart.h5";
  DamageDouble(restart, "restart/simulation/dem/state/" + damage.dataset, damage.index, damage.value);
  const Result r = RunDrumlab("simulate " + config.string() + " --out " + out.string() +
                              " --set run.duration_s=0.05 --resume");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find(restart.string() + ": the restart file is damaged: " + damage.what),
            std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("blow-up"), std::string::npos) << r.output;
}

INSTANTIATE_TEST_SUITE_P(
    Resume, DamagedRestart,
    ::testing::Values(Damage{"position", 7, kNaN, "particle 2 is not finite"},
                      Damage{"position", 9, 3.0, "particle 3 is outside the drum"},
                      Damage{"velocity", 4, std::numeric_limits<double>::infinity(), "particle 1 is not finite"},
                      Damage{"force", 4, kNaN, "particle 1 is not finite"},
                      Damage{"dissipated", 6, kNaN, "particle 6 is not finite"},
                      Damage{"radius", 5, 0.0, "particle 5 is without size or mass"},
                      Damage{"inertia", 5, 0.0, "particle 5 is without size or mass"},
                      Damage{"pair_overlap", 0, kNaN, "contact 0 (particles "},
                      // An integer dataset, written through HDF5's conversion: a wall index past the drum's.
                      Damage{"wall_key", 0, 99.0 * (1 << 24), "engine state: wall contact 0 names wall 99 triangle 0"},
                      // The step's particle order: an entry past the particles.
                      Damage{"order", 3, 1e6, "engine state: the step order (24 entries) is not a permutation of the 24"}),
    [](const ::testing::TestParamInfo<Damage>& info) {
      return info.param.dataset + "_" + std::to_string(info.param.index);
    });

}  // namespace
