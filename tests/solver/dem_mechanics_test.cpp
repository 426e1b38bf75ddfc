// Contact-law verification: Chung & Ooi (2011) benchmark tests 1-4 against the values in
// shared/reference/dem-notes.md section 10.2, tests 6 and 7 (spinning spheres) against the
// rigid-body impulse balance, plus sliding and rolling-resistance energy checks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "contact_law.h"
#include "engine.h"

namespace drumlab::solver {
namespace {

Material Mat(double e, double nu, double rho, double k = 10.0) {
  Material m;
  m.youngs_modulus_Pa = e;
  m.poisson_ratio = nu;
  m.density_kg_m3 = rho;
  m.conductivity_W_mK = k;
  return m;
}

EngineOptions Options(std::vector<Material> materials, double dt, double restitution, double mu) {
  EngineOptions o;
  o.time_step_s = dt;
  o.gravity_m_s2 = {0, 0, 0};
  o.threads = 1;
  o.materials = std::move(materials);
  o.skin_m = 1e-4;
  o.max_overlap_ratio = 0.5;  // benchmark impacts are deep
  for (PairCoefficients* pc : {&o.particle_particle, &o.particle_wall}) {
    pc->restitution = restitution;
    pc->static_friction = mu;
    pc->dynamic_friction = mu;
    pc->rolling_friction = 0.0;
  }
  o.rolling = "none";
  return o;
}

struct ImpactResult {
  double max_force_N = 0;
  double max_overlap_m = 0;
  double duration_s = 0;
  Vec3 v_out, w_out;
};

// Steps until the contact has opened and closed; records the peak elastic force and overlap.
ImpactResult RunImpact(DemEngine& engine, int max_steps) {
  ImpactResult r;
  bool touched = false;
  int steps_in_contact = 0;
  for (int k = 0; k < max_steps; ++k) {
    engine.Step(1);
    const auto contacts = engine.Contacts();
    if (!contacts.empty()) {
      touched = true;
      ++steps_in_contact;
      for (const auto& c : contacts) {
        r.max_force_N = std::max(r.max_force_N, static_cast<double>(c.normal_force_N));
        r.max_overlap_m = std::max(r.max_overlap_m, static_cast<double>(c.overlap_m));
      }
    } else if (touched) {
      break;
    }
  }
  r.duration_s = steps_in_contact * engine.options().time_step_s;
  r.v_out = engine.state().v[0];
  r.w_out = engine.state().w[0];
  return r;
}

WallSpec Plane(int material) {
  WallSpec w;
  w.kind = WallSpec::Kind::kPlane;
  w.name = "plane";
  w.material = material;
  w.point = {0, 0, 0};
  w.normal = {0, 1, 0};
  return w;
}

// Test 1: elastic normal impact of two identical spheres, R = 10 mm, +-10 m/s.
void ChungOoiTest1(const Material& m, double f_max, double d_max, double t_c) {
  DemEngine e(Options({m}, 1e-8, 1.0, 0.35));
  const double r = 0.010;
  e.AddParticle({-r - 1e-5, 0, 0}, r, 0, {10, 0, 0});
  e.AddParticle({r + 1e-5, 0, 0}, r, 0, {-10, 0, 0});
  const ImpactResult res = RunImpact(e, 20000);
  std::printf("test 1: F_max %+.2f %%, delta_max %+.2f %%, t_c %+.2f %%\n", 100 * (res.max_force_N / f_max - 1),
              100 * (res.max_overlap_m / d_max - 1), 100 * (res.duration_s / t_c - 1));
  EXPECT_NEAR(res.max_force_N / f_max, 1.0, 0.02) << res.max_force_N;
  EXPECT_NEAR(res.max_overlap_m / d_max, 1.0, 0.02) << res.max_overlap_m;
  EXPECT_NEAR(res.duration_s / t_c, 1.0, 0.02) << res.duration_s;
  EXPECT_NEAR(-res.v_out.x / 10.0, 1.0, 0.005);  // elastic: speed recovered
}

TEST(ChungOoi, Test1GlassSpheres) { ChungOoiTest1(Mat(48e9, 0.20, 2800), 10.70e3, 274.1e-6, 40.3e-6); }
TEST(ChungOoi, Test1LimestoneSpheres) { ChungOoiTest1(Mat(20e9, 0.25, 2500), 7.108e3, 368.3e-6, 54.2e-6); }

// Test 2: elastic sphere on a (quasi-rigid, 1000x stiffer) plane, R = 0.1 m, 0.2 m/s.
void ChungOoiTest2(const Material& m, double f_max, double d_max, double t_c) {
  Material wall = m;
  wall.youngs_modulus_Pa *= 1000.0;
  DemEngine e(Options({m, wall}, 3e-7, 1.0, 0.0));
  e.AddWall(Plane(1));
  e.AddParticle({0, 0.1 + 1e-6, 0}, 0.1, 0, {0, -0.2, 0});
  const ImpactResult res = RunImpact(e, 20000);
  std::printf("test 2: F_max %+.2f %%, delta_max %+.2f %%, t_c %+.2f %%\n", 100 * (res.max_force_N / f_max - 1),
              100 * (res.max_overlap_m / d_max - 1), 100 * (res.duration_s / t_c - 1));
  EXPECT_NEAR(res.max_force_N / f_max, 1.0, 0.02) << res.max_force_N;
  EXPECT_NEAR(res.max_overlap_m / d_max, 1.0, 0.02) << res.max_overlap_m;
  EXPECT_NEAR(res.duration_s / t_c, 1.0, 0.02) << res.duration_s;
}

TEST(ChungOoi, Test2AluminiumOnPlane) { ChungOoiTest2(Mat(70e9, 0.33, 2699), 11.47e3, 49.3e-6, 0.725e-3); }
TEST(ChungOoi, Test2MagnesiumOnPlane) { ChungOoiTest2(Mat(40e9, 0.35, 1800), 7.23e3, 52.1e-6, 0.767e-3); }

// Test 3: sphere on plane with restitution e: rebound ratio = e (Thornton gamma(e)); e = 1 gives
// the Hertz peak force and duration.
double Rebound(const Material& m, double e_in, const std::string& damping, ImpactResult* out = nullptr) {
  Material wall = m;
  wall.youngs_modulus_Pa *= 1000.0;
  EngineOptions o = Options({m, wall}, 5e-9, e_in, 0.0);
  o.damping = damping;
  DemEngine e(o);
  e.AddWall(Plane(1));
  e.AddParticle({0, 0.0025 + 1e-7, 0}, 0.0025, 0, {0, -3.9, 0});
  const ImpactResult res = RunImpact(e, 200000);
  if (out) *out = res;
  return res.v_out.y / 3.9;
}

TEST(ChungOoi, Test3RestitutionRecovered) {
  const Material alumina = Mat(380e9, 0.23, 4000);
  const Material cast_iron = Mat(100e9, 0.25, 7000);
  for (double e_in : {0.1, 0.3, 0.5, 0.6, 0.8, 0.9}) {
    std::printf("test 3: e_in %.1f: alumina %+.2f %%, cast iron %+.2f %%\n", e_in,
                100 * (Rebound(alumina, e_in, "thornton") / e_in - 1), 100 * (Rebound(cast_iron, e_in, "thornton") / e_in - 1));
    EXPECT_NEAR(Rebound(alumina, e_in, "thornton") / e_in, 1.0, 0.02) << "alumina e=" << e_in;
    EXPECT_NEAR(Rebound(cast_iron, e_in, "thornton") / e_in, 1.0, 0.02) << "cast iron e=" << e_in;
  }
}

TEST(ChungOoi, Test3ElasticPeakAndDuration) {
  ImpactResult res;
  EXPECT_NEAR(Rebound(Mat(380e9, 0.23, 4000), 1.0, "thornton", &res), 1.0, 0.005);
  std::printf("test 3 e=1 alumina: F_max %+.2f %%, t_c %+.2f %%\n", 100 * (res.max_force_N / 615 - 1),
              100 * (res.duration_s / 6.1e-6 - 1));
  EXPECT_NEAR(res.max_force_N / 615.0, 1.0, 0.02) << res.max_force_N;
  EXPECT_NEAR(res.duration_s / 6.1e-6, 1.0, 0.02) << res.duration_s;
  EXPECT_NEAR(Rebound(Mat(100e9, 0.25, 7000), 1.0, "thornton", &res), 1.0, 0.005);
  std::printf("test 3 e=1 cast iron: F_max %+.2f %%, t_c %+.2f %%\n", 100 * (res.max_force_N / 507 - 1),
              100 * (res.duration_s / 13.0e-6 - 1));
  EXPECT_NEAR(res.max_force_N / 507.0, 1.0, 0.02) << res.max_force_N;
  EXPECT_NEAR(res.duration_s / 13.0e-6, 1.0, 0.02) << res.duration_s;
}

TEST(ContactLaw, TsujiOptionGivesRestitution) {
  const Material steel = Mat(200e9, 0.3, 7800);
  for (double e_in : {0.3, 0.6, 0.8, 0.9}) {
    EXPECT_NEAR(Rebound(steel, e_in, "tsuji") / e_in, 1.0, 0.05) << "tsuji e=" << e_in;
  }
}

// Test 4: oblique impact on a plane, |v| = 3.9 m/s, e_n = 0.98, mu = 0.092. In gross sliding
// (tan theta > 3.5 mu (1 + e)) e_t = 1 - mu (1 + e) / tan theta, omega' = -2.5 mu (1 + e) v_n / R.
struct Oblique {
  double tangential_restitution;
  double spin_rad_s;
};
Oblique ObliqueImpact(double angle_deg) {
  const Material alumina = Mat(380e9, 0.23, 4000);
  Material wall = alumina;
  wall.youngs_modulus_Pa *= 1000.0;
  DemEngine e(Options({alumina, wall}, 5e-9, 0.98, 0.092));
  e.AddWall(Plane(1));
  const double th = angle_deg * std::numbers::pi / 180.0;
  const double vt = 3.9 * std::sin(th), vn = 3.9 * std::cos(th);
  e.AddParticle({0, 0.0025 + 1e-7, 0}, 0.0025, 0, {vt, -vn, 0});
  const ImpactResult res = RunImpact(e, 200000);
  return {res.v_out.x / vt, res.w_out.z};
}

TEST(ChungOoi, Test4ObliqueGrossSliding) {
  // dem-notes.md: 45 deg -> e_t 0.818, omega' -502 rad/s; 60 deg -> 0.895, -355 rad/s. Spin
  // about -z for motion along +x on a plane with normal +y (right-handed: rolling forward is -z).
  const Oblique a45 = ObliqueImpact(45.0);
  const Oblique a60p = ObliqueImpact(60.0);
  std::printf("test 4: 45 deg e_t %+.2f %%, omega %+.2f %%; 60 deg e_t %+.2f %%, omega %+.2f %%\n",
              100 * (a45.tangential_restitution / 0.818 - 1), 100 * (a45.spin_rad_s / -502.0 - 1),
              100 * (a60p.tangential_restitution / 0.895 - 1), 100 * (a60p.spin_rad_s / -355.0 - 1));
  EXPECT_NEAR(a45.tangential_restitution / 0.818, 1.0, 0.02) << a45.tangential_restitution;
  EXPECT_NEAR(a45.spin_rad_s / -502.0, 1.0, 0.02) << a45.spin_rad_s;
  const Oblique a60 = ObliqueImpact(60.0);
  EXPECT_NEAR(a60.tangential_restitution / 0.895, 1.0, 0.02) << a60.tangential_restitution;
  EXPECT_NEAR(a60.spin_rad_s / -355.0, 1.0, 0.02) << a60.spin_rad_s;
  // Below the gross-sliding threshold (32.5 deg) the contact sticks: e_t above the sliding line.
  const Oblique a20 = ObliqueImpact(20.0);
  const double sliding_line = 1.0 - 0.092 * 1.98 / std::tan(20.0 * std::numbers::pi / 180.0);
  EXPECT_GT(a20.tangential_restitution, sliding_line + 0.05);
}

// Tests 6 and 7 (v_n = 0.2 m/s, R = 0.1 m, mu = 0.4, e = 0.5, aluminium alloy): spinning spheres.
// Rigid-body impulse balance with Coulomb friction over the whole contact (gross sliding, when
// the initial slip exceeds the change friction can make, 3.5 mu (1 + e) v_n per sphere): the
// tangential impulse is mu J_n, so each centre gains mu (1 + e) v_n* sideways and the spin drops
// by 2.5 mu (1 + e) v_n* / R (v_n* = the normal speed relative to the contact's centre of mass).
// Below that the contact sticks: only angular momentum conservation and |J_t| <= mu J_n hold.
constexpr double kSpinR = 0.1, kSpinVn = 0.2, kSpinMu = 0.4, kSpinE = 0.5;

Material AluminiumAlloy() { return Mat(70e9, 0.33, 2700); }

// Test 6: a sphere spinning at omega about z (plane normal +y, no linear tangential velocity),
// about to touch the plane: its contact point slips at omega R along +x.
DemEngine SpinningAbovePlane(double omega) {
  Material wall = AluminiumAlloy();
  wall.youngs_modulus_Pa *= 1000.0;
  DemEngine e(Options({AluminiumAlloy(), wall}, 3e-7, kSpinE, kSpinMu));
  e.AddWall(Plane(1));
  e.AddParticle({0, kSpinR + 1e-6, 0}, kSpinR, 0, {0, -kSpinVn, 0}, {0, 0, omega});
  return e;
}

ImpactResult SpinningOnPlane(double omega) {
  DemEngine e = SpinningAbovePlane(omega);
  return RunImpact(e, 20000);
}

// Coulomb bounds the whole tangential force, dashpot included (Kratos rescales both parts): at
// the first touch of a sphere spinning at 20 rad/s (slip 2 m/s) the Mindlin spring is still below
// mu F_n, but a tangential dashpot on 2 m/s alone would push 9 times harder. Step by step the
// tangential impulse may not exceed mu times the normal one.
TEST(ContactLaw, CoulombBoundsTheDampedTangentialForce) {
  DemEngine e = SpinningAbovePlane(20.0);
  double worst = 0.0;
  int steps_in_contact = 0;
  for (int k = 0; k < 20000; ++k) {
    const Vec3 before = e.state().v[0];
    e.Step(1);
    const Vec3 dv = e.state().v[0] - before;
    if (e.Contacts().empty()) {
      if (steps_in_contact > 0) break;  // rebounded
      continue;
    }
    ++steps_in_contact;
    worst = std::max(worst, std::abs(dv.x) / (kSpinMu * std::abs(dv.y)));
  }
  EXPECT_GT(steps_in_contact, 1000);
  EXPECT_LE(worst, 1.0 + 1e-9);
}

TEST(ChungOoi, Test6SpinningSphereOnPlane) {
  const double jt = kSpinMu * (1.0 + kSpinE) * kSpinVn;  // tangential impulse per unit mass in gross sliding
  for (double omega : {10.0, 20.0}) {  // slip 1 and 2 m/s against the 0.42 m/s friction can take out
    const ImpactResult r = SpinningOnPlane(omega);
    std::printf("test 6: omega %.0f: v_t' %+.2f %%, omega' %+.2f %%\n", omega, 100 * (r.v_out.x / -jt - 1),
                100 * (r.w_out.z / (omega - 2.5 * jt / kSpinR) - 1));
    EXPECT_NEAR(r.v_out.x / -jt, 1.0, 0.02) << "omega " << omega;
    EXPECT_NEAR(r.w_out.z / (omega - 2.5 * jt / kSpinR), 1.0, 0.01) << "omega " << omega;
  }
  // Sticking (slip 0.2 m/s): angular momentum about the contact point, I omega - m R v_t, is
  // conserved whatever the tangential law does, and friction takes out less than in sliding.
  const double omega = 2.0;
  DemEngine e = SpinningAbovePlane(omega);
  const double m = e.state().mass[0], inertia = e.state().inertia[0];
  const ImpactResult r = RunImpact(e, 20000);
  const double l_out = inertia * r.w_out.z - m * kSpinR * r.v_out.x;
  EXPECT_NEAR(l_out / (inertia * omega), 1.0, 2e-3);
  EXPECT_LT(-r.v_out.x, 0.9 * jt);
  EXPECT_GT(-r.v_out.x, 0.0);
}

// Test 7: two identical spheres meeting head on along x at +-v_n, both spinning at omega about z,
// so their surfaces slide past each other at 2 omega R. By symmetry the sideways velocities are
// opposite and the spins equal; total angular momentum is conserved.
struct SpinPair {
  Vec3 v1, v2, w1, w2;
  double angular_momentum_in, angular_momentum_out;
};
SpinPair SpinningPair(double omega) {
  DemEngine e(Options({AluminiumAlloy()}, 3e-7, kSpinE, kSpinMu));
  e.AddParticle({-kSpinR - 1e-6, 0, 0}, kSpinR, 0, {kSpinVn, 0, 0}, {0, 0, omega});
  e.AddParticle({kSpinR + 1e-6, 0, 0}, kSpinR, 0, {-kSpinVn, 0, 0}, {0, 0, omega});
  const double m = e.state().mass[0], inertia = e.state().inertia[0];
  auto angular_momentum = [&] {
    const auto& s = e.state();
    double l = 0.0;
    for (int i = 0; i < 2; ++i) l += inertia * s.w[i].z + m * (s.x[i].x * s.v[i].y - s.x[i].y * s.v[i].x);
    return l;
  };
  SpinPair p;
  p.angular_momentum_in = angular_momentum();
  RunImpact(e, 20000);
  p.angular_momentum_out = angular_momentum();
  p.v1 = e.state().v[0];
  p.v2 = e.state().v[1];
  p.w1 = e.state().w[0];
  p.w2 = e.state().w[1];
  return p;
}

TEST(ChungOoi, Test7TwoSpinningSpheres) {
  // Gross sliding needs 2 omega R > 7 mu (1 + e) v_n = 0.84 m/s; the centres' normal speed relative
  // to the pair's centre of mass is v_n itself.
  const double jt = kSpinMu * (1.0 + kSpinE) * kSpinVn;
  for (double omega : {10.0, 20.0}) {
    const SpinPair p = SpinningPair(omega);
    std::printf("test 7: omega %.0f: v_t' %+.2f %%, omega' %+.2f %%\n", omega, 100 * (p.v1.y / -jt - 1),
                100 * (p.w1.z / (omega - 2.5 * jt / kSpinR) - 1));
    EXPECT_NEAR(p.v1.y / -jt, 1.0, 0.02) << "omega " << omega;
    EXPECT_NEAR(p.w1.z / (omega - 2.5 * jt / kSpinR), 1.0, 0.01) << "omega " << omega;
    EXPECT_NEAR(p.v1.y + p.v2.y, 0.0, 1e-9);
    EXPECT_NEAR(p.w1.z - p.w2.z, 0.0, 1e-9);
    EXPECT_NEAR(-p.v1.x / (kSpinE * kSpinVn), 1.0, 0.02);  // the normal rebound is untouched by the spin
  }
  const SpinPair p = SpinningPair(2.0);  // slip 0.4 m/s: the contact sticks
  EXPECT_NEAR(p.angular_momentum_out / p.angular_momentum_in, 1.0, 1e-6);
  EXPECT_LT(-p.v1.y, 0.9 * jt);
  EXPECT_GT(-p.v1.y, 0.0);
}

// A sphere launched sliding on a plane under gravity: it slides until v = R omega, ending at
// 5/7 of the launch speed; the sliding dissipation equals the kinetic energy lost.
TEST(ContactLaw, SlidingToRollingEnergy) {
  const Material steel = Mat(40e6, 0.24, 7750);
  EngineOptions o = Options({steel, steel}, 1e-5, 0.6, 0.5);
  o.gravity_m_s2 = {0, -9.81, 0};
  DemEngine e(o);
  e.AddWall(Plane(1));
  const double r = 0.003175;
  e.AddParticle({0, r - 4.3e-6, 0}, r, 0);
  e.Step(20000);  // settle on the plane
  e.mutable_state().v[0] = {0.5, 0, 0};
  e.ResetLedger();
  const double ke0 = e.KineticEnergy();
  e.Step(20000);  // 0.2 s; sliding lasts 2 v0 / (7 mu g) = 29 ms
  EXPECT_NEAR(e.state().v[0].x / (0.5 * 5.0 / 7.0), 1.0, 0.01);
  const double slide = e.state().dissipated_total_J[HeatIndex(Mechanism::kSliding, Partner::kParticleWall)];
  const double lost = ke0 - e.KineticEnergy();
  EXPECT_NEAR(lost / (2.0 / 7.0 * ke0), 1.0, 0.01);
  EXPECT_NEAR(slide / lost, 1.0, 0.01);
}

// A rolling sphere under Ai model A decelerates at (5/7) mu_r g; the rolling dissipation is the
// kinetic energy lost.
TEST(ContactLaw, RollingResistanceDeceleration) {
  const Material steel = Mat(40e6, 0.24, 7750);
  EngineOptions o = Options({steel, steel}, 1e-5, 0.6, 0.5);
  o.gravity_m_s2 = {0, -9.81, 0};
  o.rolling = "constant_torque";
  o.particle_wall.rolling_friction = 0.03;
  DemEngine e(o);
  e.AddWall(Plane(1));
  const double r = 0.003175;
  e.AddParticle({0, r - 4.3e-6, 0}, r, 0);
  e.Step(20000);
  const double v0 = 0.5;
  e.mutable_state().v[0] = {v0, 0, 0};
  e.mutable_state().w[0] = {0, 0, -v0 / (r - 4.3e-6)};
  e.ResetLedger();
  const double ke0 = e.KineticEnergy();
  e.Step(50000);  // 0.5 s: v drops by (5/7) 0.03 g 0.5 = 0.105 m/s
  const double expected_v = v0 - 5.0 / 7.0 * 0.03 * 9.81 * 0.5;
  EXPECT_NEAR(e.state().v[0].x / expected_v, 1.0, 0.02) << e.state().v[0].x;
  const double roll = e.state().dissipated_total_J[HeatIndex(Mechanism::kRolling, Partner::kParticleWall)];
  const double lost = ke0 - e.KineticEnergy();
  EXPECT_NEAR(roll / lost, 1.0, 0.02);
}

// A sphere held by friction against a vertical wall (gravity pushes it into the wall and pulls
// it along; friction 0.5 holds a pull of 0.31 times the push, rolling resistance 0.5 keeps it
// from rolling down): at rest the wall's elastic force on it, normal plus tangential spring,
// balances its weight exactly.
TEST(ContactLaw, ElasticWallForceBalancesAStickingSphere) {
  const Material steel = Mat(40e6, 0.24, 7750);
  EngineOptions o = Options({steel, steel}, 1e-5, 0.6, 0.5);
  o.gravity_m_s2 = {-9.81, -3.0, 0};
  o.rolling = "constant_torque";
  o.particle_wall.rolling_friction = 0.5;
  DemEngine e(o);
  WallSpec wall = Plane(1);
  wall.normal = {1, 0, 0};
  e.AddWall(wall);
  const double r = 0.003175;
  e.AddParticle({r, 0, 0}, r, 0);
  e.Step(30000);
  ASSERT_LT(Norm(e.state().v[0]), 1e-3);
  const Vec3 f = e.ElasticWallForces().at(0);
  const double m = e.state().mass[0];
  EXPECT_NEAR(f.x / (9.81 * m), 1.0, 1e-4);
  EXPECT_NEAR(f.y / (3.0 * m), 1.0, 1e-3);  // carried by the tangential spring alone
  EXPECT_NEAR(f.z, 0.0, 1e-12);
}

TEST(ContactLaw, ThorntonGammaTable) {
  // dem-notes.md section 3.1 (computed from the Thornton 2013 coefficients).
  EXPECT_NEAR(ThorntonGamma(0.2), 0.6668, 2e-4);
  EXPECT_NEAR(ThorntonGamma(0.6), 0.1651, 2e-4);
  EXPECT_NEAR(ThorntonGamma(0.9), 0.0313, 2e-4);
  EXPECT_EQ(ThorntonGamma(1.0), 0.0);
}

TEST(ContactLaw, RayleighStepOfPaperParticle) {
  // pi R sqrt(rho/G) / (0.1631 nu + 0.8766), R = 3.175 mm, 7750 kg/m3, 40 MPa, 0.24.
  EXPECT_NEAR(RayleighTimeStep(0.003175, 7750, 40e6, 0.24), 2.388e-4, 2e-6);
}

}  // namespace
}  // namespace drumlab::solver
