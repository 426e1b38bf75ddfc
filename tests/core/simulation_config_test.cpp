#include "drumlab/solver/config.h"

#include <gtest/gtest.h>

namespace drumlab::solver {
namespace {

const std::string kPaper = std::string(DRUMLAB_SOURCE_DIR) + "/data/paper/drum.toml";

TEST(SimulationConfig, PaperCaseHasThePapersValues) {
  const SimulationConfig c = LoadSimulationConfig(config::Document::FromFile(kPaper));
  EXPECT_DOUBLE_EQ(c.drum.inner_diameter_m, 0.25);
  EXPECT_DOUBLE_EQ(c.drum.depth_m, 0.0127);
  EXPECT_DOUBLE_EQ(c.drum.rpm, 55.0);
  EXPECT_EQ(c.particles.count, 800);
  EXPECT_DOUBLE_EQ(c.particles.diameter_m, 0.00635);
  const Material& steel = c.ParticleMaterial();
  EXPECT_DOUBLE_EQ(steel.density_kg_m3, 7750.0);
  EXPECT_DOUBLE_EQ(steel.heat_capacity_J_kgK, 460.0);
  EXPECT_DOUBLE_EQ(steel.conductivity_W_mK, 24.9);
  EXPECT_DOUBLE_EQ(steel.youngs_modulus_Pa, 40e6);
  EXPECT_DOUBLE_EQ(steel.youngs_modulus_real_Pa, 200e9);
  EXPECT_DOUBLE_EQ(steel.poisson_ratio, 0.24);
  EXPECT_DOUBLE_EQ(c.materials.at("wood_sandpaper").youngs_modulus_Pa, 2.0e6);
  EXPECT_DOUBLE_EQ(c.materials.at("mesh").conductivity_W_mK, 10.0);
  EXPECT_DOUBLE_EQ(c.materials.at("acrylic").conductivity_W_mK, 0.19);
  EXPECT_DOUBLE_EQ(c.contact.particle_particle.static_friction, 0.8);
  EXPECT_DOUBLE_EQ(c.contact.particle_wall.dynamic_friction, 0.5);
  EXPECT_DOUBLE_EQ(c.contact.particle_particle.rolling_friction, 0.03);
  EXPECT_DOUBLE_EQ(c.contact.particle_wall.restitution, 0.6);
  EXPECT_DOUBLE_EQ(c.run.time_step_s, 1e-5);
  EXPECT_DOUBLE_EQ(c.run.duration_s, 1800.0);
  EXPECT_DOUBLE_EQ(c.thermal.initial_temperature_K, 293.15);
  EXPECT_DOUBLE_EQ(c.thermal.wall_temperature_K, 293.15);
}

TEST(SimulationConfig, TypoInOverrideIsRejectedWithSuggestion) {
  config::Document doc = config::Document::FromFile(kPaper);
  doc.Override("drum.rpmm=3");
  try {
    LoadSimulationConfig(doc);
    FAIL();
  } catch (const config::ConfigError& e) {
    const std::string text = e.what();
    EXPECT_NE(text.find("drum.toml"), std::string::npos) << text;
    EXPECT_NE(text.find("`drum.rpmm`: unknown key; did you mean `drum.rpm`?"), std::string::npos) << text;
  }
}

TEST(SimulationConfig, CrossFieldChecks) {
  config::Document doc = config::Document::FromFile(kPaper);
  doc.Override(std::vector<std::string>{"contact.particle_wall.dynamic_friction=0.9", "particles.material=\"stell\"",
                                        "particles.count=40000", "thermal.mode=\"fast\""});
  try {
    LoadSimulationConfig(doc);
    FAIL();
  } catch (const config::ConfigError& e) {
    const std::string text = e.what();
    EXPECT_NE(text.find("contact.particle_wall.dynamic_friction`: must not exceed static_friction"), std::string::npos)
        << text;
    EXPECT_NE(text.find("unknown material \"stell\""), std::string::npos) << text;
    EXPECT_NE(text.find("`particles.count`"), std::string::npos) << text;
    EXPECT_NE(text.find("`thermal.mode`: must be one of"), std::string::npos) << text;
  }
}

// The bed frames a window keeps: at most one per contact sample, and bounded in memory.
TEST(SimulationConfig, CameraFrameRateIsCheckedAgainstTheSamplesAndTheMemoryBound) {
  auto problems = [](const std::vector<std::string>& overrides) {
    config::Document doc = config::Document::FromFile(kPaper);
    doc.Override(overrides);
    try {
      LoadSimulationConfig(doc);
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(problems({"thermal.camera_frame_rate_hz=30"}), "");
  EXPECT_EQ(problems({"thermal.camera_frame_rate_hz=0", "thermal.sample_interval_s=0.05"}), "");
  std::string text = problems({"thermal.sample_interval_s=0.05"});
  EXPECT_NE(text.find("`thermal.camera_frame_rate_hz`: a bed frame every 0.03333 s is more often than the contact "
                      "samples every 0.05 s"),
            std::string::npos)
      << text;
  text = problems({"thermal.camera_frame_rate_hz=500", "thermal.window_length_s=600", "particles.count=800"});
  EXPECT_NE(text.find("600 s of window at 500 Hz for 800 particles are 2.4e+08 particle positions"), std::string::npos)
      << text;
  EXPECT_NE(problems({"thermal.camera_frame_rate_hz=-1"}).find("`thermal.camera_frame_rate_hz`"), std::string::npos);
}

TEST(SimulationConfig, EffectiveConfigReloadsToTheSameValues) {
  config::Document doc = config::Document::FromFile(kPaper);
  doc.Override("drum.rpm=15");
  const SimulationConfig c = LoadSimulationConfig(doc);
  const std::string text = ToToml(c);
  const SimulationConfig again = LoadSimulationConfig(config::Document::FromString(text, "effective.toml"));
  EXPECT_DOUBLE_EQ(again.drum.rpm, 15.0);
  EXPECT_EQ(ToToml(again), text);
}

}  // namespace
}  // namespace drumlab::solver
