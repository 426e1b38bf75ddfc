// Contact sub-models: the registry (names, unknown-name errors from the engine and the config),
// the models' own parameters (config keys, checks, read by the engine), the time-step limit
// supplied by the normal model, and the one tangential and one rolling code
// path of particle-particle and particle-wall contacts (a sphere at a rigid plane against its
// symmetric image, the exact pair equivalent of the wall).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "drumlab/core/errors.h"
#include "drumlab/solver/config.h"
#include "contact_law.h"
#include "drumlab/solver/contact_models.h"
#include "drumlab/solver/dem.h"
#include "engine.h"

namespace drumlab::solver {
namespace {

bool Contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(ContactRegistry, ListsTheModelsOfEachKind) {
  EXPECT_EQ(ContactModelNames(ContactModelKind::kNormal), (std::vector<std::string>{"hertz"}));
  EXPECT_EQ(ContactModelNames(ContactModelKind::kDamping), (std::vector<std::string>{"thornton", "tsuji"}));
  EXPECT_EQ(ContactModelNames(ContactModelKind::kFriction), (std::vector<std::string>{"stick_slip", "velocity_decay"}));
  EXPECT_EQ(ContactModelNames(ContactModelKind::kRolling), (std::vector<std::string>{"constant_torque", "none"}));
  EXPECT_EQ(ContactModelNames(ContactModelKind::kRollingLeverArm),
            (std::vector<std::string>{"min_radius", "effective_radius"}));
  EXPECT_EQ(CheckContactModelName(ContactModelKind::kDamping, "tsuji"), "");
}

TEST(ContactRegistry, UnknownNameNamesTheKeyAndTheKnownModels) {
  const std::string why = CheckContactModelName(ContactModelKind::kFriction, "coulomb");
  EXPECT_TRUE(Contains(why, "contact.friction")) << why;
  EXPECT_TRUE(Contains(why, "\"coulomb\"")) << why;
  EXPECT_TRUE(Contains(why, "\"stick_slip\", \"velocity_decay\"")) << why;
}

TEST(ContactRegistry, EngineRefusesAnUnknownModel) {
  EngineOptions o;
  o.materials = {Material{}};
  o.rolling = "epsd";
  try {
    DemEngine engine(o);
    FAIL() << "an unknown rolling model was accepted";
  } catch (const UsageError& e) {
    const std::string what = e.what();
    EXPECT_TRUE(Contains(what, "contact.rolling")) << what;
    EXPECT_TRUE(Contains(what, "\"epsd\"")) << what;
    EXPECT_TRUE(Contains(what, "\"constant_torque\", \"none\"")) << what;
  }
}

TEST(ContactRegistry, ConfigRefusesAnUnknownModel) {
  try {
    (void)LoadSimulationConfig(config::Document::FromString("[contact]\ndamping = \"hertzian\"\n", "drum.toml"));
    FAIL() << "an unknown damping model was accepted";
  } catch (const config::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_TRUE(Contains(what, "damping")) << what;
    EXPECT_TRUE(Contains(what, "\"thornton\", \"tsuji\"")) << what;
  }
  try {
    (void)LoadSimulationConfig(config::Document::FromString("[contact]\nnormal = \"jkr\"\n", "drum.toml"));
    FAIL() << "an unknown normal model was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_TRUE(Contains(e.what(), "\"hertz\"")) << e.what();
  }
}

// ---- the models' own parameters ----------------------------------------------------------------
// velocity_decay friction owns friction_decay_s_m (friction_velocity_decay.h): the registry makes it
// a key of [contact], with its doc, default and range, and the engine reads it from the config.

TEST(ContactModelParameters, TheRegistryListsEachModelsParameters) {
  const std::vector<ContactModelParameter>& list = ContactModelParameterList();
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0].kind, ContactModelKind::kFriction);
  EXPECT_EQ(list[0].model, "velocity_decay");
  EXPECT_EQ(list[0].key, "friction_decay_s_m");
  EXPECT_EQ(list[0].default_value, 500.0);
  EXPECT_EQ(list[0].check(-1.0), "must be >= 0, got -1");
  EXPECT_EQ(list[0].check(0.0), "");
  EXPECT_EQ(DefaultContactModelParameters(), (ContactModelParameters{{"friction_decay_s_m", 500.0}}));
}

// The key path, value and place of the parameter in the serialised config are those of the stored
// DEM windows' hashes: [contact] friction_decay_s_m = 500.0, listed right after `friction`.
TEST(ContactModelParameters, AreKeysOfTheContactSection) {
  SimulationConfig c;
  const std::string toml = ToToml(c);
  const std::string header = "[contact]\n";
  std::size_t table = toml.find(header);
  while (table != std::string::npos && table > 0 && toml[table - 1] != '\n') table = toml.find(header, table + 1);
  ASSERT_NE(table, std::string::npos) << toml;
  // The table's own keys: up to the blank line before its subtables.
  const std::string contact = toml.substr(table, toml.find("\n\n", table) - table + 1);
  EXPECT_TRUE(Contains(contact, "\nfriction_decay_s_m = 500.0\n")) << contact;
  const std::vector<config::ReferenceRow> rows = config::Reference(c);
  std::vector<std::string> keys;
  for (const config::ReferenceRow& r : rows) keys.push_back(r.key);
  const auto at = std::find(keys.begin(), keys.end(), "contact.friction_decay_s_m");
  ASSERT_NE(at, keys.end());
  EXPECT_EQ(*(at - 1), "contact.friction");
  EXPECT_EQ(rows[at - keys.begin()].default_value, "500");
  EXPECT_EQ(rows[at - keys.begin()].doc, "decay of static to dynamic friction with slip speed [s/m]");
  // No model parameter shadows another key.
  std::sort(keys.begin(), keys.end());
  EXPECT_EQ(std::adjacent_find(keys.begin(), keys.end()), keys.end());
}

TEST(ContactModelParameters, TheConfigReadsWritesAndChecksThem) {
  const std::string text = "[contact]\nfriction = \"velocity_decay\"\nfriction_decay_s_m = 20.5\n";
  SimulationConfig c = LoadSimulationConfig(config::Document::FromString(text, "drum.toml"));
  EXPECT_EQ(c.contact.model_parameters.at("friction_decay_s_m"), 20.5);
  EXPECT_TRUE(Contains(ToToml(c), "\nfriction_decay_s_m = 20.5\n"));
  try {
    (void)LoadSimulationConfig(config::Document::FromString("[contact]\nfriction_decay_s_m = -1.0\n", "drum.toml"));
    FAIL() << "a negative decay was accepted";
  } catch (const config::ConfigError& e) {
    ASSERT_EQ(e.problems().size(), 1u) << e.what();
    EXPECT_EQ(e.problems()[0].key, "contact.friction_decay_s_m");
    EXPECT_EQ(e.problems()[0].where.line, 2);
    EXPECT_EQ(e.problems()[0].message, "must be >= 0, got -1");
  }
}

TEST(ContactModelParameters, TheEngineRefusesAnUnknownKeyOrAValueOutOfRange) {
  EngineOptions o;
  o.materials = {Material{}};
  o.model_parameters["friction_decay_s_m"] = -1.0;
  try {
    DemEngine engine(o);
    FAIL() << "a negative decay was accepted";
  } catch (const UsageError& e) {
    EXPECT_TRUE(Contains(e.what(), "contact.friction_decay_s_m: must be >= 0, got -1")) << e.what();
  }
  o.model_parameters = {{"friction_decay", 5.0}};
  try {
    DemEngine engine(o);
    FAIL() << "an unknown parameter was accepted";
  } catch (const UsageError& e) {
    EXPECT_TRUE(Contains(e.what(), "contact.friction_decay: no contact model has this parameter")) << e.what();
    EXPECT_TRUE(Contains(e.what(), "friction_decay_s_m (velocity_decay)")) << e.what();
  }
}

// A sphere sliding on a plane under gravity decelerates at mu g: with velocity_decay, mu = mu_s at
// decay 0 and mu_k at a decay so fast that exp(-decay |v_t|) vanishes.
TEST(ContactModelParameters, VelocityDecayFrictionUsesItsDecay) {
  constexpr double kG = 9.81, kMuS = 0.8, kMuK = 0.4, kV0 = 0.5, kTime = 0.01, kRadius = 0.003175;
  Material soft;
  soft.youngs_modulus_Pa = 4e7;
  EngineOptions o;
  o.time_step_s = 1e-6;
  o.gravity_m_s2 = {0, -kG, 0};
  o.materials = {soft};
  o.friction = "velocity_decay";
  o.rolling = "none";
  o.particle_wall.static_friction = kMuS;
  o.particle_wall.dynamic_friction = kMuK;
  auto slowdown = [&](double decay_s_m) {
    o.model_parameters["friction_decay_s_m"] = decay_s_m;
    DemEngine e(o);
    // Resting at the static Hertz overlap: m g = 4/3 E* sqrt(R) delta^1.5, E* of two equal materials.
    const double mass = soft.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * kRadius * kRadius * kRadius;
    const double e_star = EffectiveYoung(soft.youngs_modulus_Pa, soft.poisson_ratio, soft.youngs_modulus_Pa,
                                         soft.poisson_ratio);
    const double delta = std::pow(mass * kG / (4.0 / 3.0 * e_star * std::sqrt(kRadius)), 2.0 / 3.0);
    e.AddParticle({0, kRadius - delta, 0}, kRadius, 0, {kV0, 0, 0});
    WallSpec plane;
    plane.kind = WallSpec::Kind::kPlane;
    plane.point = {0, 0, 0};
    plane.normal = {0, 1, 0};
    e.AddWall(plane);
    e.Step(static_cast<int>(std::lround(kTime / o.time_step_s)));
    return kV0 - e.state().v[0].x;
  };
  // Still sliding at the end: the slip speed falls at 3.5 mu g (the friction torque spins the sphere up).
  EXPECT_NEAR(slowdown(0.0), kMuS * kG * kTime, 0.05 * kMuS * kG * kTime);
  EXPECT_NEAR(slowdown(1e4), kMuK * kG * kTime, 0.05 * kMuK * kG * kTime);
}

// The normal model gives the critical steps: Rayleigh of the smallest particle and the Hertz
// impact step of the softest contact (here the 0.66 MPa acrylic and mesh walls).
TEST(ContactTimeStep, TheNormalModelSuppliesTheLimits) {
  SimulationConfig c;
  const TimeStepLimits lim = ComputeTimeStepLimits(c);
  const Material& p = c.materials.at("steel");
  const double r = 0.5 * c.particles.diameter_m;
  EXPECT_DOUBLE_EQ(lim.rayleigh_s, RayleighTimeStep(r, p.density_kg_m3, p.youngs_modulus_Pa, p.poisson_ratio));
  const double m = p.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  const double v = lim.reference_speed_m_s;
  double hertz = HertzImpactOf(EffectiveYoung(p.youngs_modulus_Pa, p.poisson_ratio, p.youngs_modulus_Pa,
                                              p.poisson_ratio), 0.5 * r, 0.5 * m, v).stable_step_s;
  for (const char* wall : {"wood_sandpaper", "acrylic", "mesh"}) {
    const Material& w = c.materials.at(wall);
    hertz = std::min(hertz, HertzImpactOf(EffectiveYoung(p.youngs_modulus_Pa, p.poisson_ratio, w.youngs_modulus_Pa,
                                                         w.poisson_ratio), r, m, v).stable_step_s);
  }
  EXPECT_DOUBLE_EQ(lim.hertz_s, hertz);
  EXPECT_DOUBLE_EQ(lim.critical_s(), std::min(lim.rayleigh_s, hertz));
  c.contact.normal = "jkr";
  EXPECT_THROW((void)ComputeTimeStepLimits(c), UsageError);
}

// ---- one code path for pairs and walls -------------------------------------------------------
// A sphere hitting a rigid plane (E -> infinity) is a pair of identical spheres hitting each other
// symmetrically about the plane: E*_wall = 2 E*_pair, G*_wall = 2 G*_pair, R* and m* halve for
// the pair while the overlap and the relative velocities double, and the pair's contact point
// sits at the plane. With opposite normal velocities and the same spin (omega_j = omega_i) the
// pair's slip is twice the sphere's at the wall and the relative rotation vanishes; with mirrored
// spins the relative rotation doubles and the slip vanishes. The sphere must leave both impacts
// in the same state. Exactly so for rolling; for slip only until the tangential impulse moves the
// two spheres apart sideways and tilts their line of centres (relative tilt ~ v_t t_c / R, about
// 1e-4 with the real steel modulus used here), which a plane does not have.

constexpr double kR = 0.003175;

Material Steel() {
  Material m;
  m.density_kg_m3 = 7750;
  m.youngs_modulus_Pa = 200e9;  // stiff: a short impact (24 us), little sideways motion
  m.poisson_ratio = 0.24;
  return m;
}

Material Rigid() {
  Material m = Steel();
  m.youngs_modulus_Pa = 1e40;  // E* and G* of the wall contact to round-off
  return m;
}

EngineOptions Options(const std::string& damping, double mu, double mu_r) {
  EngineOptions o;
  o.time_step_s = 1e-8;
  o.gravity_m_s2 = {0, 0, 0};
  o.threads = 1;
  o.materials = {Steel(), Rigid()};
  o.damping = damping;
  o.rolling = mu_r > 0 ? "constant_torque" : "none";
  o.skin_m = 1e-4;
  for (PairCoefficients* pc : {&o.particle_particle, &o.particle_wall}) {
    pc->restitution = 0.6;
    pc->static_friction = mu;
    pc->dynamic_friction = 0.8 * mu;
    pc->rolling_friction = mu_r;
  }
  return o;
}

struct Outcome {
  Vec3 v, w;
};

// The sphere (particle 0) after `steps` steps, starting a gap of 1e-6 m above y = 0.
Outcome AtWall(const EngineOptions& o, Vec3 v, Vec3 w, int steps) {
  DemEngine e(o);
  e.AddParticle({0, kR + 1e-6, 0}, kR, 0, v, w);
  WallSpec plane;
  plane.kind = WallSpec::Kind::kPlane;
  plane.material = 1;
  plane.point = {0, 0, 0};
  plane.normal = {0, 1, 0};
  e.AddWall(plane);
  e.Step(steps);
  return {e.state().v[0], e.state().w[0]};
}

Outcome AtImage(const EngineOptions& o, Vec3 v, Vec3 w, Vec3 v_image, Vec3 w_image, int steps) {
  DemEngine e(o);
  e.AddParticle({0, kR + 1e-6, 0}, kR, 0, v, w);
  e.AddParticle({0, -kR - 1e-6, 0}, kR, 0, v_image, w_image);
  e.Step(steps);
  return {e.state().v[0], e.state().w[0]};
}

void ExpectSame(const Outcome& pair, const Outcome& wall, double scale_v, double scale_w, double tol) {
  EXPECT_NEAR(pair.v.x, wall.v.x, tol * scale_v);
  EXPECT_NEAR(pair.v.y, wall.v.y, tol * scale_v);
  EXPECT_NEAR(pair.v.z, wall.v.z, tol * scale_v);
  EXPECT_NEAR(pair.w.x, wall.w.x, tol * scale_w);
  EXPECT_NEAR(pair.w.y, wall.w.y, tol * scale_w);
  EXPECT_NEAR(pair.w.z, wall.w.z, tol * scale_w);
}

constexpr int kImpactSteps = 5000;  // 50 us: the impacts last about 24 us

TEST(ContactPaths, TangentialResponseOfPairAndWallIsTheSame) {
  for (const char* damping : {"thornton", "tsuji"}) {
    const EngineOptions o = Options(damping, 0.5, 0.0);
    // Normal impact of a spinning sphere: the contact slides, then sticks.
    const Vec3 v{0.0, -0.2, 0.0}, w{10.0, 0.0, 40.0};
    const Outcome wall = AtWall(o, v, w, kImpactSteps);
    const Outcome pair = AtImage(o, v, w, -1.0 * v, w, kImpactSteps);
    SCOPED_TRACE(damping);
    // The impact changed the tangential velocity and the spin.
    EXPECT_GT(std::abs(wall.v.x - v.x), 0.01);
    EXPECT_GT(std::abs(wall.w.z - w.z), 1.0);
    ExpectSame(pair, wall, 0.2, 40.0, 1e-3);
  }
}

TEST(ContactPaths, RollingResponseOfPairAndWallIsTheSame) {
  const EngineOptions o = Options("thornton", 0.0, 0.2);
  // No spin about the normal: the mirror image cannot twist against the sphere.
  const Vec3 v{0.0, -0.2, 0.0}, w{30.0, 0.0, -60.0};
  const Outcome wall = AtWall(o, v, w, kImpactSteps);
  const Outcome pair = AtImage(o, v, w, {v.x, -v.y, v.z}, {-w.x, w.y, -w.z}, kImpactSteps);
  // The rolling torque slowed the spin.
  EXPECT_LT(std::abs(wall.w.z), 0.999 * 60.0);
  EXPECT_LT(std::abs(wall.w.x), 0.999 * 30.0);
  ExpectSame(pair, wall, 0.2, 60.0, 1e-9);
}

}  // namespace
}  // namespace drumlab::solver
