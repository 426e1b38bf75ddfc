// Conduction, the particle network and the extra effects against analytic solutions (issue 4).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "contact_law.h"  // EffectiveYoung (solver/src)
#include "drumlab/core/errors.h"
#include "drumlab/solver/thermal.h"
#include "thermal_test_util.h"

namespace drumlab::solver {
namespace {

using testing::Contact;
using testing::EmptyFrame;
using testing::PaperGeometry;
using testing::RepeatedWindow;
using testing::WallContact;

constexpr double kR = 0.00635 / 2.0;

TEST(ThermalConduction, GeometricRadiusOfEqualSpheresIsTheLens) {
  const double delta = 2e-5;
  // Equal spheres: Rc^2 = r delta - delta^2 / 4 (dem-notes section 6).
  EXPECT_NEAR(GeometricContactRadius(kR, kR, delta), std::sqrt(kR * delta - delta * delta / 4.0), 1e-12);
  EXPECT_NEAR(GeometricWallContactRadius(kR, delta), std::sqrt(2.0 * kR * delta - delta * delta), 1e-12);
  EXPECT_NEAR(HertzContactRadius(kR / 2.0, delta), std::sqrt(kR * delta / 2.0), 1e-12);
  // About sqrt(2) x Hertz for small overlaps.
  EXPECT_NEAR(GeometricContactRadius(kR, kR, 1e-7) / HertzContactRadius(kR / 2.0, 1e-7), std::sqrt(2.0), 1e-4);
  EXPECT_EQ(GeometricContactRadius(kR, kR, 0.0), 0.0);
  EXPECT_EQ(GeometricContactRadius(kR, kR, -1e-6), 0.0);
  // Unequal spheres: the circle is where both sphere surfaces meet.
  const double r1 = 0.003, r2 = 0.005, d2 = 1e-4;
  const double rc = GeometricContactRadius(r1, r2, d2);
  const double dist = r1 + r2 - d2;
  const double x = std::sqrt(r1 * r1 - rc * rc);
  EXPECT_NEAR(x + std::sqrt(r2 * r2 - rc * rc), dist, 1e-12);
}

TEST(ThermalConduction, ZhouAndSameForceFactorsForThePaperSteel) {
  const double sim = EffectiveYoung(40e6, 0.24, 40e6, 0.24);
  const double real = EffectiveYoung(200e9, 0.24, 200e9, 0.24);
  EXPECT_NEAR(sim, 40e6 / (2.0 * (1.0 - 0.24 * 0.24)), 1e-6);
  // dem-notes section 13: 0.182 and 0.058.
  EXPECT_NEAR(RadiusCorrectionFactor(RadiusCorrection::kZhou, sim, real), 0.1821, 5e-4);
  EXPECT_NEAR(RadiusCorrectionFactor(RadiusCorrection::kSameForce, sim, real), 0.0585, 5e-4);
  EXPECT_EQ(RadiusCorrectionFactor(RadiusCorrection::kNone, sim, real), 1.0);
  EXPECT_NEAR(BatchelorOBrienConductance(24.9, 24.9, 1e-4), 2.0 * 24.9 * 1e-4, 1e-15);
  EXPECT_EQ(BatchelorOBrienConductance(0.0, 0.0, 1e-4), 0.0);
  EXPECT_THROW(ParseRadiusCorrection("zhuo"), UsageError);
  EXPECT_THROW(ParseContactRadiusModel("hertzian"), UsageError);
}

TEST(ThermalConduction, TableUsesEachWallsConductivityAndModuli) {
  const ThermalGeometry g = PaperGeometry(2);
  ConductanceTable t(g, ContactRadiusModel::kGeometric, RadiusCorrection::kZhou);
  const double delta = static_cast<float>(1e-5);  // samples carry float overlaps
  const double rc_pp = GeometricContactRadius(kR, kR, delta);
  const double f_pp = std::pow(EffectiveYoung(40e6, 0.24, 40e6, 0.24) / EffectiveYoung(200e9, 0.24, 200e9, 0.24), 0.2);
  EXPECT_NEAR(t.Conductance(Contact(0, 1, delta)), 2.0 * 24.9 * rc_pp * f_pp, 1e-12);
  // Mesh front wall (wall 2): k = 10, E 0.66 MPa sim / 3300 MPa real, nu 0.37.
  const double f_mesh = std::pow(EffectiveYoung(40e6, 0.24, 0.66e6, 0.37) / EffectiveYoung(200e9, 0.24, 3300e6, 0.37), 0.2);
  const double h_mesh = 4.0 * 24.9 * 10.0 / 34.9 * GeometricWallContactRadius(kR, delta) * f_mesh;
  EXPECT_NEAR(t.Conductance(WallContact(0, 2, delta)), h_mesh, 1e-12);
  // The acrylic back wall has the mesh's moduli: only k_eff differs (k 0.19 vs 10, ~38x).
  EXPECT_NEAR(t.Conductance(WallContact(0, 1, delta)) / h_mesh, (0.19 / 25.09) / (10.0 / 34.9), 1e-12);
  ConductanceTable adiabatic(g, ContactRadiusModel::kGeometric, RadiusCorrection::kZhou, true);
  EXPECT_EQ(adiabatic.Conductance(WallContact(0, 2, delta)), 0.0);
  ConductanceTable hertz(g, ContactRadiusModel::kHertz, RadiusCorrection::kSameForce);
  EXPECT_NEAR(hertz.SimulatedRadius(Contact(0, 1, delta)), std::sqrt(kR / 2.0 * delta), 1e-12);
}

ThermalConfig QuietThermal() {
  ThermalConfig c;
  c.output_interval_s = 1.0;
  return c;
}

// Issue 4 test: two spheres in static contact relax as exp(-t/tau), tau = C/(2h).
TEST(ThermalNetwork, TwoSpheresInStaticContactRelaxWithTauCOver2h) {
  const ThermalGeometry g = PaperGeometry(2);
  const ThermalConfig thermal = QuietThermal();
  DirectThermal direct(g, thermal, EffectsConfig{});
  const std::vector<double> t0 = {303.15, 293.15};
  direct.SetInitialTemperatures(t0);
  ContactFrame f = EmptyFrame(g, 0.0, 0.05);
  f.contacts.push_back(Contact(0, 1, 1e-5));
  const double h = ConductanceTable(g, ContactRadiusModel::kGeometric, RadiusCorrection::kZhou).Conductance(f.contacts[0]);
  const double c = g.mass_kg[0] * 460.0;
  const double tau = c / (2.0 * h);
  ASSERT_GT(tau, 50.0);  // the paper's scale: minutes
  const int steps = static_cast<int>(std::round(tau / f.interval_s));
  for (int k = 0; k < steps; ++k) direct.Consume(f);
  const double t = steps * f.interval_s;
  const ThermalNetwork& net = direct.network();
  const double diff = net.Temperature_K(0, 1.0) - net.Temperature_K(1, 1.0);
  const double tau_fit = -t / std::log(diff / 10.0);
  EXPECT_NEAR(tau_fit / tau, 1.0, 0.005);
  // The pair's mean temperature is conserved exactly.
  EXPECT_NEAR(0.5 * (net.Temperature_K(0, 1.0) + net.Temperature_K(1, 1.0)), 298.15, 1e-10);
}

// Issue 4 test: a sphere on an isothermal wall relaxes with tau = C/h.
TEST(ThermalNetwork, SphereOnIsothermalWallRelaxesWithTauCOverH) {
  const ThermalGeometry g = PaperGeometry(1);
  ThermalConfig thermal = QuietThermal();
  thermal.wall_temperature_K = 293.15;
  ContactFrame f = EmptyFrame(g, 0.0, 0.05);
  f.contacts.push_back(WallContact(0, 2, 4e-6));  // the mesh conducts best
  const double h = ConductanceTable(g, ContactRadiusModel::kGeometric, RadiusCorrection::kZhou).Conductance(f.contacts[0]);
  const double c = g.mass_kg[0] * 460.0;
  const double tau = c / h;
  DirectThermal direct(g, thermal, EffectsConfig{});
  const std::vector<double> t0 = {313.15};
  direct.SetInitialTemperatures(t0);
  const int steps = static_cast<int>(std::round(tau / f.interval_s));
  for (int k = 0; k < steps; ++k) direct.Consume(f);
  const double t = steps * f.interval_s;
  const double tau_fit = -t / std::log((direct.network().Temperature_K(0, 0.0) - 293.15) / 20.0);
  EXPECT_NEAR(tau_fit / tau, 1.0, 0.005);
  const ThermalCurve curve = direct.Finish();
  // The heat that left is exactly what the wall took.
  EXPECT_NEAR(curve.ambient.particles_to_walls_J, -curve.ambient.particle_energy_change_J, 1e-12);
  EXPECT_NEAR(curve.ambient.particles_to_walls_J, c * 20.0 * (1.0 - std::exp(-t / tau)), 0.005 * c * 20.0);
}

// Issue 4 test: total heat conserved with adiabatic walls, whatever the network.
TEST(ThermalNetwork, HeatIsConservedWithAdiabaticWalls) {
  const int n = 30;
  const ThermalGeometry g = PaperGeometry(n);
  ThermalConfig thermal = QuietThermal();
  thermal.adiabatic_walls = true;
  thermal.radius_correction = "none";  // stiff network: sub-stepping is exercised
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  DirectThermal direct(g, thermal, EffectsConfig{});
  HeatTally tally;
  double injected = 0.0;
  for (int step = 0; step < 400; ++step) {
    ContactFrame f = EmptyFrame(g, 5.0 * (step + 1), 5.0);
    for (int k = 0; k < 60; ++k) {
      const int i = static_cast<int>(u(rng) * n), j = static_cast<int>(u(rng) * n);
      if (i == j) continue;
      // Large overlaps: the network is stiff, so sub-stepping is exercised.
      f.contacts.push_back(Contact(i, j, 2e-4 * u(rng)));
    }
    for (int k = 0; k < 10; ++k) f.contacts.push_back(WallContact(static_cast<int>(u(rng) * n), k % 3, 1e-4));
    for (int i = 0; i < n; ++i) {
      const float q = static_cast<float>(1e-4 * u(rng));
      f.absorbed_J[HeatIndex(Mechanism::kSliding, Partner::kParticleParticle)][i] = q;
      injected += q;
    }
    direct.Consume(f);
    tally.Add(f);
  }
  const ThermalCurve curve = direct.Finish();
  const double c = g.mass_kg[0] * 460.0;
  EXPECT_NEAR(curve.source.particle_energy_change_J, injected, 1e-10 * injected);
  EXPECT_NEAR(curve.MeanRise(curve.time_s.size() - 1, 1.0) * n * c, injected, 1e-10 * injected);
  EXPECT_NEAR(curve.source.Residual_J(), 0.0, 1e-12 * injected);
  EXPECT_EQ(curve.source.particles_to_walls_J, 0.0);
  EXPECT_GT(curve.thermal_steps, 400);  // sub-stepped where the step was unstable
  EXPECT_NEAR(tally.Total_J(), injected, 1e-9 * injected);
  // Temperatures stay within the bounds the heat allows (no overshoot of the explicit scheme).
  for (double x : curve.final_rise_source_K) {
    EXPECT_GE(x, 0.0);
    EXPECT_LT(x, injected / c);
  }
}

TEST(ThermalNetwork, EnergyBalanceClosesWithWallsAndEveryEffect) {
  const int n = 12;
  const ThermalGeometry g = PaperGeometry(n);
  ThermalConfig thermal = QuietThermal();
  thermal.wall_temperature_K = 295.0;
  EffectsConfig effects;
  effects.convection.enabled = true;
  effects.convection.model = "ranz_marshall";
  effects.radiation.enabled = true;
  effects.wall_heating.enabled = true;
  effects.ambient_drift.enabled = true;
  effects.ambient_drift.K_per_h = 3.0;
  DirectThermal direct(g, thermal, effects);
  for (int step = 0; step < 300; ++step) {
    ContactFrame f = EmptyFrame(g, 0.1 * (step + 1), 0.1);
    for (int i = 0; i + 1 < n; ++i) f.contacts.push_back(Contact(i, i + 1, 3e-5));
    for (int i = 0; i < n; i += 2) f.contacts.push_back(WallContact(i, i % 3, 2e-5));
    for (int i = 0; i < n; ++i) {
      f.absorbed_J[HeatIndex(Mechanism::kViscous, Partner::kParticleWall)][i] = 2e-3f;
      f.speed_m_s[i] = 0.3f;
    }
    f.wall_share_J[0] = 1e-3;
    direct.Consume(f);
  }
  const ThermalCurve curve = direct.Finish();
  for (const HeatBalance* b : {&curve.ambient, &curve.source}) {
    EXPECT_TRUE(b->wall_node);
    EXPECT_NEAR(b->Residual_J(), 0.0, 1e-11);
  }
  EXPECT_GT(curve.source.Loss_J("particles_to_air_J"), 0.0);
  EXPECT_GT(curve.source.Loss_J("particles_radiated_J"), 0.0);
  EXPECT_NEAR(curve.source.generated_wall_J, 300 * 1e-3, 1e-9);
  EXPECT_NEAR(curve.Balance(0.4).Residual_J(), 0.0, 1e-11);
}

// ---------------------------------------------------------------------------------------------
// Extra effects against their analytic lumped solutions, in the network (replay of a hand-made
// window) and in the lumped model. N identical particles, each with power p.

struct EffectCase {
  ThermalGeometry g = PaperGeometry(8);
  ThermalConfig thermal = QuietThermal();
  EffectsConfig effects;
  double p = 2e-4;  // W per particle at lambda = 1
  double wall_g = 0.0;  // W/K per particle to the mesh wall
  double speed = 0.0;
  double duration = 1800.0;

  double c() const { return g.mass_kg[0] * 460.0; }
  double area() const { return 4.0 * std::numbers::pi * kR * kR; }
  ThermalWindow Window() const {
    ContactFrame f = EmptyFrame(g, 0.0, 0.1);
    for (std::size_t i = 0; i < g.radius_m.size(); ++i) {
      f.absorbed_J[HeatIndex(Mechanism::kSliding, Partner::kParticleParticle)][i] = static_cast<float>(p * 0.1);
      f.speed_m_s[i] = static_cast<float>(speed);
      if (wall_g > 0.0) f.contacts.push_back(WallContact(static_cast<int>(i), 2, WallOverlap()));
    }
    return RepeatedWindow(g, f, 10);
  }
  // Overlap at the mesh wall giving conductance wall_g.
  double WallOverlap() const {
    ConductanceTable t(g, ContactRadiusModel::kGeometric, RadiusCorrection::kZhou);
    const double rc = wall_g / t.Factor(0, -3);
    return kR - std::sqrt(kR * kR - rc * rc);
  }
};

void ExpectCurve(const EffectCase& ec, double lambda, const std::function<double(double)>& analytic,
                 double rel_tol_network) {
  const ThermalWindow w = ec.Window();
  const ThermalCurve replay = IntegrateReplay(w, ec.thermal, ec.effects, ec.duration);
  const LumpedModel model = LumpedModelFromWindow(w, ec.thermal);
  const std::vector<double> times = OutputTimes(ec.duration, 60.0);
  const ThermalCurve lumped = LumpedCurve(model, ec.thermal, ec.effects, times);
  const std::vector<double> fast = LumpedMeasuredRise(model, ec.thermal, ec.effects, lambda, times);
  const double gain = MeasurementGain(ec.effects);
  double scale = 0.0;
  for (double t : times) scale = std::max(scale, std::abs(analytic(t)));
  ASSERT_GT(scale, 0.01);
  for (std::size_t k = 0; k < replay.time_s.size(); ++k) {
    EXPECT_NEAR(replay.MeanRise(k, lambda), analytic(replay.time_s[k]), rel_tol_network * scale) << "t = " << replay.time_s[k];
  }
  for (std::size_t k = 0; k < times.size(); ++k) {
    // The window stores radii as float: 1e-6 is the representation, not the solver.
    EXPECT_NEAR(lumped.MeanRise(k, lambda), analytic(times[k]), 1e-6 * scale) << "t = " << times[k];
    EXPECT_NEAR(fast[k], gain * lumped.MeanRise(k, lambda), 1e-10 * scale) << "t = " << times[k];
  }
  EXPECT_NEAR(replay.Balance(lambda).Residual_J(), 0.0, 1e-10 * scale * ec.c());
  EXPECT_NEAR(lumped.Balance(lambda).Residual_J(), 0.0, 1e-8 * scale * ec.c());
}

TEST(ThermalEffects, FixedConvectionMatchesExponentialApproach) {
  EffectCase ec;
  ec.p = 2e-3;
  ec.effects.convection.enabled = true;
  ec.effects.convection.h_W_m2K = 100.0;
  ec.effects.convection.exposed_fraction = 0.5;
  const double g = 100.0 * ec.area() * 0.5;
  const double tau = ec.c() / g;
  const double lambda = 0.3;
  ExpectCurve(ec, lambda, [&](double t) { return lambda * ec.p / g * (1.0 - std::exp(-t / tau)); }, 2e-3);
}

TEST(ThermalEffects, RanzMarshallCoefficientMatchesCalibrationNotes) {
  // calibration-notes 7.1: v = 0.720 m/s, d = 6.35 mm -> Re = 303, Nu = 11.32, h = 45.8 W/m2K.
  EffectCase ec;
  ec.speed = 0.72;
  ec.effects.convection.enabled = true;
  ec.effects.convection.model = "ranz_marshall";
  ec.effects.convection.exposed_fraction = 1.0;
  // The effect's own formula (drumlab/solver/effects/convection.h): coefficients x weights.
  const auto c = Convection::Coefficients(ec.effects.convection);
  const auto w = Convection::Weighting(ec.g)({kR, std::sqrt(0.72), {}});
  const double h = (c[0] * w[0] + c[1] * w[1] + c[2] * w[2]) / ec.area();
  EXPECT_NEAR(h, 45.8, 0.1);
  const double g = h * ec.area();
  const double tau = ec.c() / g;
  ExpectCurve(ec, 1.0, [&](double t) { return ec.p / g * (1.0 - std::exp(-t / tau)); }, 2e-3);
}

TEST(ThermalEffects, LinearisedRadiationMatchesExponentialApproach) {
  EffectCase ec;
  ec.effects.radiation.enabled = true;
  ec.effects.radiation.emissivity = 0.38;
  ec.effects.radiation.exposed_fraction = 1.0;
  const double h_rad = 4.0 * 0.38 * kStefanBoltzmann_W_m2K4 * std::pow(293.15, 3);
  EXPECT_NEAR(h_rad, 2.17, 0.01);  // calibration-notes 7.2
  const double g = h_rad * ec.area();
  const double tau = ec.c() / g;
  ec.duration = 3600.0;
  ExpectCurve(ec, 1.0, [&](double t) { return ec.p / g * (1.0 - std::exp(-t / tau)); }, 2e-3);
}

// Heat through the mesh front (effects/mesh_front.h): every particle of the window touches the
// front mesh (wall 2), so each loses h phi pi r² (T - T_room) besides its conduction to the mesh.
TEST(ThermalEffects, MeshFrontLossMatchesExponentialApproach) {
  EffectCase ec;
  ec.wall_g = 1e-3;
  ec.effects.mesh_front.enabled = true;
  ec.effects.mesh_front.h_W_m2K = 20.0;
  ec.effects.mesh_front.open_fraction = 0.6;
  const double g_mesh = 20.0 * 0.6 * std::numbers::pi * kR * kR;
  const double g = ec.wall_g + g_mesh;
  const double tau = ec.c() / g;
  ExpectCurve(ec, 1.0, [&](double t) { return ec.p / g * (1.0 - std::exp(-t / tau)); }, 2e-3);
  // The lumped model's conductance is the same formula on the window-mean exposure.
  const LumpedModel model = LumpedModelFromWindow(ec.Window(), ec.thermal);
  EXPECT_NEAR(model.LossWeight("mesh_front.front_area_m2"), 8 * std::numbers::pi * kR * kR, 1e-12);
  const auto lumped_g = model.LossConductances_W_K(ec.effects);
  EXPECT_NEAR(lumped_g[2], 8 * g_mesh, 1e-12);
  // Its heat leaves through its own balance entry, and the balance closes.
  const ThermalCurve replay = IntegrateReplay(ec.Window(), ec.thermal, ec.effects, ec.duration);
  const HeatBalance b = replay.Balance(1.0);
  EXPECT_GT(b.Loss_J("particles_through_mesh_J"), 0.0);
  EXPECT_EQ(b.Loss_J("particles_to_air_J"), 0.0);
  EXPECT_NEAR(b.Loss_J("particles_through_mesh_J") / b.particles_to_walls_J, g_mesh / ec.wall_g, 1e-6);
}

// Only the particles touching the mesh lose heat through it: with no wall contact the effect is
// nothing, in both models; off by default.
TEST(ThermalEffects, MeshFrontNeedsContactWithTheMesh) {
  EffectCase ec;  // no wall contacts
  ec.effects.mesh_front.enabled = true;
  const ThermalCurve replay = IntegrateReplay(ec.Window(), ec.thermal, ec.effects, 600.0);
  EXPECT_EQ(replay.Balance(1.0).Loss_J("particles_through_mesh_J"), 0.0);
  const LumpedModel model = LumpedModelFromWindow(ec.Window(), ec.thermal);
  EXPECT_EQ(model.LossConductances_W_K(ec.effects)[2], 0.0);
  EXPECT_FALSE(EffectsConfig{}.mesh_front.enabled);
  EXPECT_EQ(EffectLossKeys(), (std::vector<std::string>{"particles_to_air_J", "particles_radiated_J",
                                                         "particles_through_mesh_J"}));
}

TEST(ThermalEffects, WallHeatingMatchesTwoNodeSolution) {
  EffectCase ec;
  ec.wall_g = 2e-3;
  ec.effects.wall_heating.enabled = true;
  ec.effects.wall_heating.heat_capacity_J_K = 2.0;  // comparable to the 8 particles' 3.7 J/K
  ec.effects.wall_heating.loss_W_K = 0.0;
  const int n = 8;
  const double c = n * ec.c(), cw = 2.0, g = n * ec.wall_g, p = n * ec.p;
  // Energy: C T + Cw Tw = P t; difference D = T - Tw relaxes to D_inf with 1/tau = G (1/C + 1/Cw).
  const double rate = g * (1.0 / c + 1.0 / cw);
  const double d_inf = (p / c) / rate;
  auto analytic = [&](double t) {
    const double d = d_inf * (1.0 - std::exp(-rate * t));
    return (p * t + cw * d) / (c + cw);
  };
  ExpectCurve(ec, 1.0, analytic, 2e-3);
}

TEST(ThermalEffects, AmbientDriftIsFollowedWithALag) {
  EffectCase ec;
  ec.p = 0.0;
  ec.wall_g = 1e-3;
  ec.effects.ambient_drift.enabled = true;
  ec.effects.ambient_drift.K_per_h = 2.0;
  const double r = 2.0 / 3600.0, tau = ec.c() / ec.wall_g;
  // T' = (r t - T) / tau  ->  T = r (t - tau (1 - exp(-t/tau))); independent of lambda.
  auto analytic = [&](double t) { return r * (t - tau * (1.0 - std::exp(-t / tau))); };
  ExpectCurve(ec, 0.7, analytic, 2e-3);
}

TEST(ThermalEffects, CameraGainScalesOnlyTheMeasuredRise) {
  EffectCase ec;
  ec.wall_g = 1e-3;
  ec.effects.camera_gain.enabled = true;
  ec.effects.camera_gain.factor = 1.3;
  const double tau = ec.c() / ec.wall_g;
  ExpectCurve(ec, 1.0, [&](double t) { return ec.p / ec.wall_g * (1.0 - std::exp(-t / tau)); }, 2e-3);
  const ThermalCurve replay = IntegrateReplay(ec.Window(), ec.thermal, ec.effects, 600.0);
  const std::vector<double> measured = replay.MeasuredRise(0.5);
  EXPECT_NEAR(measured.back(), 1.3 * replay.MeanRise(replay.time_s.size() - 1, 0.5), 1e-15);
  EffectsConfig off = ec.effects;
  off.camera_gain.enabled = false;
  const ThermalCurve plain = IntegrateReplay(ec.Window(), ec.thermal, off, 600.0);
  EXPECT_EQ(plain.MeanRise(0.5), replay.MeanRise(0.5));  // the heat balance is untouched
}

// lambda enters linearly: the stored parts reproduce a rise at any lambda, including with
// ambient terms, and the spread is reproduced from variances and the covariance.
TEST(ThermalNetwork, AnyLambdaIsALinearCombinationOfTheStoredParts) {
  const int n = 6;
  const ThermalGeometry g = PaperGeometry(n);
  ThermalConfig thermal = QuietThermal();
  thermal.wall_temperature_K = 296.15;
  EffectsConfig effects;
  effects.ambient_drift.enabled = true;
  ContactFrame f = EmptyFrame(g, 0.0, 0.2);
  for (int i = 0; i < n; ++i) {
    f.absorbed_J[HeatIndex(Mechanism::kRolling, Partner::kParticleParticle)][i] = static_cast<float>(1e-4 * (i + 1));
    if (i % 2 == 0) f.contacts.push_back(WallContact(i, 0, 5e-5));
    if (i + 1 < n) f.contacts.push_back(Contact(i, i + 1, 1e-5));
  }
  const ThermalWindow w = RepeatedWindow(g, f, 5);
  const ThermalCurve c = IntegrateReplay(w, thermal, effects, 300.0);
  // Scaling the source by 0.37 in the frames must give the same as lambda = 0.37.
  ContactFrame f2 = f;
  for (auto& a : f2.absorbed_J) {
    for (auto& x : a) x *= 0.37f;
  }
  const ThermalCurve c2 = IntegrateReplay(RepeatedWindow(g, f2, 5), thermal, effects, 300.0);
  const std::size_t last = c.time_s.size() - 1;
  EXPECT_NEAR(c.MeanRise(last, 0.37), c2.MeanRise(last, 1.0), 1e-6 * c2.MeanRise(last, 1.0));
  EXPECT_NEAR(c.StdK(last, 0.37), c2.StdK(last, 1.0), 1e-5 * c2.StdK(last, 1.0));
  const auto t1 = c.FinalTemperatures_K(0.37), t2 = c2.FinalTemperatures_K(1.0);
  for (int i = 0; i < n; ++i) EXPECT_NEAR(t1[i], t2[i], 1e-6);
  EXPECT_GT(c.mean_rise_ambient_K[last], 0.01);  // walls 3 K warmer and drifting
  EXPECT_LT(c.mean_rise_ambient_K[last], 3.0);
}

}  // namespace
}  // namespace drumlab::solver
