// Numbers and strings of a configuration are checked before a run starts: finite, in a physical
// range, bounded in run time and memory, and never echoed at full length.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "drumlab/calibration/job.h"
#include "drumlab/core/config.h"
#include "drumlab/core/errors.h"
#include "drumlab/solver/config.h"

namespace drumlab {
namespace {

// The single problem of loading `text` as a simulation config ("(loaded)" when there is none).
std::string ConfigProblem(const std::string& text) {
  try {
    (void)solver::LoadSimulationConfig(config::Document::FromString(text, "drum.toml"));
  } catch (const config::ConfigError& e) {
    if (e.problems().size() != 1) return e.what();
    return e.problems()[0].ToString();
  }
  return "(loaded)";
}

TEST(RobustnessConfig, TheShippedConfigsAreWithinEveryBound) {
  for (const char* path : {"/data/paper/drum.toml", "/data/embedded/drum.toml"}) {
    EXPECT_NO_THROW((void)solver::LoadSimulationConfig(config::Document::FromFile(std::string(DRUMLAB_SOURCE_DIR) + path)))
        << path;
  }
  EXPECT_EQ(ConfigProblem(""), "(loaded)");
}

// K_per_h had no check at all: nan ran and then failed writing, 1e308 gave a rise of 1e301 K.
TEST(RobustnessConfig, AmbientDriftIsFiniteAndPhysical) {
  EXPECT_EQ(ConfigProblem("[effects.ambient_drift]\nK_per_h = nan\n"),
            "drum.toml:2:11: key `effects.ambient_drift.K_per_h`: expected a finite number, got nan");
  EXPECT_EQ(ConfigProblem("[effects.ambient_drift]\nK_per_h = 1e308\n"),
            "drum.toml:2:11: key `effects.ambient_drift.K_per_h`: must be within [-100, 100] K/h, got 1e+308");
  EXPECT_EQ(ConfigProblem("[effects.ambient_drift]\nK_per_h = -inf\n"),
            "drum.toml:2:11: key `effects.ambient_drift.K_per_h`: expected a finite number, got -inf");
  EXPECT_EQ(ConfigProblem("[effects.ambient_drift]\nK_per_h = -2.5\n"), "(loaded)");
}

// The mesh-front loss goes through the wall named front_wall; an STL drum whose front file is named
// otherwise had no such wall, and the loss was zero without a word.
TEST(RobustnessConfig, TheMeshFrontLossNeedsAMeshWallInAnStlDrum) {
  const std::string stl = "[drum]\ngeometry = \"stl\"\nstl_materials = [\"acrylic\", \"mesh\"]\n";
  EXPECT_EQ(ConfigProblem(stl + "stl_files = [\"ring.stl\", \"front.stl\"]\n[effects.mesh_front]\nenabled = true\n"),
            "drum.toml:6:11: key `effects.mesh_front.enabled`: the loss goes through the mesh wall, which an STL drum "
            "gives as a file named front_wall.stl; drum.stl_files has none (ring.stl, front.stl)");
  EXPECT_EQ(ConfigProblem(stl + "stl_files = [\"ring.stl\", \"walls/front_wall.stl\"]\n[effects.mesh_front]\n"
                                "enabled = true\n"),
            "(loaded)");
  EXPECT_EQ(ConfigProblem(stl + "stl_files = [\"ring.stl\", \"front.stl\"]\n"), "(loaded)");
  EXPECT_EQ(ConfigProblem("[effects.mesh_front]\nenabled = true\n"), "(loaded)");
}

TEST(RobustnessConfig, RunLengthAndRecordedWindowAreBounded) {
  EXPECT_EQ(ConfigProblem("[run]\nduration_s = 1e12\n"),
            "drum.toml:2:14: key `run.duration_s`: 1000000000000 s is more than the 1e+06 s (11.6 days) a run may "
            "last (the bound is kMaxDurationS in solver/src/config.cpp)");
  EXPECT_EQ(ConfigProblem("[thermal]\nwindow_length_s = 1e6\n"),
            "drum.toml:2:19: key `thermal.window_length_s`: a 1000000 s window of DEM is more than the 600 s allowed; "
            "replay and lumped modes repeat a short window (the bound is kMaxDemSeconds in solver/src/config.cpp)");
  EXPECT_EQ(ConfigProblem("[thermal]\nwindow_start_s = 1e6\n"),
            "drum.toml:2:18: key `thermal.window_start_s`: 1000000 s of DEM before the window is more than the 600 s "
            "allowed (the bound is kMaxDemSeconds in solver/src/config.cpp)");
}

// `thermal.output_interval_s = 1e-308` wrote curve rows for ever (hostile campaign): every step and
// row count is bounded before the run starts, and the message names the key and the bound.
TEST(RobustnessConfig, StepsAndRowsAreCountedBeforeTheRunStarts) {
  const std::pair<const char*, const char*> cases[] = {
      {"[run]\ntime_step_s = 1e-300\n", "run.time_step_s"},
      {"[thermal]\nreplay_step_s = 1e-300\n", "thermal.replay_step_s"},
      {"[thermal]\noutput_interval_s = 1e-308\n", "thermal.output_interval_s"},
      {"[output]\ntimeseries_interval_s = 1e-300\n", "output.timeseries_interval_s"},
      {"[output]\nsnapshot_interval_s = 1e-300\n", "output.snapshot_interval_s"},
      {"[run]\nrestart_every_s = 1e-300\n", "run.restart_every_s"}};
  for (const auto& [toml, key] : cases) {
    const std::string problem = ConfigProblem(toml);
    EXPECT_NE(problem.find(fmt::format("key `{}`", key)), std::string::npos) << problem;
    EXPECT_NE(problem.find("solver/src/config.cpp"), std::string::npos) << problem;
  }
  EXPECT_NE(ConfigProblem("[run]\ntime_step_s = 1e-300\n")
                .find("800 particles over 11 s of DEM (settling, then the recorded window) at a step of 1e-300 s are "
                      "8.8e+303 particle-steps, more than the 1e+12"),
            std::string::npos)
      << ConfigProblem("[run]\ntime_step_s = 1e-300\n");
}

// Found by the hostile campaign: values a solid cannot have blew the DEM up during settling or gave
// non-finite heat only when the curve was written; an interval of 1e308 s overflowed its count of
// time steps to a snapshot at every step (ran for ever). Each is refused by its key, up front.
TEST(RobustnessConfig, MaterialContactAndIntervalValuesAreWithinPhysicalRanges) {
  const std::pair<const char*, const char*> cases[] = {
      {"[materials.steel]\npoisson_ratio = -1.0\n", "materials.steel.poisson_ratio"},
      {"[materials.steel]\ndensity_kg_m3 = 1e308\n", "materials.steel.density_kg_m3"},
      {"[materials.steel]\nyoungs_modulus_Pa = 1e-308\n", "materials.steel.youngs_modulus_Pa"},
      {"[materials.steel]\nconductivity_W_mK = 1e308\n", "materials.steel.conductivity_W_mK"},
      {"[materials.steel]\nheat_capacity_J_kgK = 1e-308\n", "materials.steel.heat_capacity_J_kgK"},
      {"[contact.particle_particle]\nrolling_friction = 1e308\n", "contact.particle_particle.rolling_friction"},
      {"[output]\nsnapshot_interval_s = 1e308\n", "output.snapshot_interval_s"},
      {"[run]\nrestart_every_s = 1e308\n", "run.restart_every_s"},
      {"[run]\nrestart_every_s = -1.0\n", "run.restart_every_s"},
      {"[run]\nsettle_max_s = 1e308\n", "run.settle_max_s"}};
  for (const auto& [toml, key] : cases) {
    const std::string problem = ConfigProblem(toml);
    EXPECT_NE(problem.find(fmt::format("key `{}`", key)), std::string::npos) << toml << problem;
  }
}

// The contact laws are tabulated per pair of materials (count squared): 257 materials are refused
// before any table is sized, naming the key and the bound; 256 load.
TEST(RobustnessConfig, TheMaterialCountIsBoundedBeforeThePairTablesAreSized) {
  auto materials = [](int n) {
    std::string toml;
    for (int i = 0; i < n; ++i) toml += fmt::format("[materials.m{}]\ndensity_kg_m3 = 7750.0\n", i);
    return toml;
  };
  // The defaults' four materials are part of the count.
  const std::string refused = ConfigProblem(materials(253));
  EXPECT_NE(refused.find("key `materials`: 257 materials, more than the 256 a config may define"), std::string::npos)
      << refused;
  EXPECT_EQ(ConfigProblem(materials(252)), "(loaded)");
}

// `--set drum.inner_diameter_m=1000` allocated 3.2 GB before std::bad_alloc.
TEST(RobustnessConfig, TheDrumSizeIsBoundedRelativeToTheParticles) {
  config::Document doc = config::Document::FromString("", "drum.toml");
  doc.Override("drum.inner_diameter_m=1000");
  try {
    (void)solver::LoadSimulationConfig(doc);
    FAIL() << "loaded";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("key `drum.inner_diameter_m`: a drum of 1000 m is 157480 particle diameters "
                                         "across, more than the 1000 allowed"),
              std::string::npos)
        << e.what();
  }
}

// A 10 MB run.restart_from gave a 10 MB error message.
TEST(RobustnessConfig, ARunawayStringIsRefusedAndEchoedOnlyInPart) {
  const std::string huge(10 << 20, 'a');
  const std::string problem = ConfigProblem("[run]\nrestart_from = \"" + huge + "\"\n");
  EXPECT_EQ(problem, "drum.toml:2:16: key `run.restart_from`: is 10485760 bytes long, more than the 4096 a string may "
                     "have (\"" + std::string(60, 'a') + "...\")");
}

TEST(RobustnessConfig, AnEmptyJobFileIsNamedInItsErrors) {
  const std::filesystem::path path =
      std::filesystem::path(DRUMLAB_BINARY_DIR) / "tests" / fmt::format("robustness_empty_job_{}.toml", ::getpid());
  { std::ofstream(path) << ""; }
  try {
    (void)calibration::LoadJob(path, {});
    FAIL() << "loaded";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string() + ": key `experiments`: a job needs at least one"),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace drumlab
