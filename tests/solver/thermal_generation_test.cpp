// Heat generation through the mechanics' frames into the thermal model (issue 4 tests): a sphere
// sliding on a plane, a head-on collision with restitution e, and total heat = lambda x
// dissipated energy for a small tumbling bed.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "engine.h"
#include "drumlab/solver/thermal.h"

namespace drumlab::solver {
namespace {

Material Steel() {
  Material m;  // the paper's particle (section 2.1), simulation modulus 40 MPa
  m.density_kg_m3 = 7750.0;
  m.youngs_modulus_Pa = 40e6;
  m.youngs_modulus_real_Pa = 200e9;
  m.poisson_ratio = 0.24;
  m.conductivity_W_mK = 24.9;
  m.heat_capacity_J_kgK = 460.0;
  return m;
}

EngineOptions Options(double mu, double restitution) {
  EngineOptions o;
  o.time_step_s = 1e-5;
  o.gravity_m_s2 = {0, -9.81, 0};
  o.threads = 1;
  o.materials = {Steel(), Steel()};
  o.material_names = {"steel", "steel_wall"};
  o.rolling = "none";
  for (PairCoefficients* pc : {&o.particle_particle, &o.particle_wall}) {
    pc->static_friction = mu;
    pc->dynamic_friction = mu;
    pc->rolling_friction = 0.0;
    pc->restitution = restitution;
  }
  return o;
}

ThermalGeometry GeometryOf(const DemEngine& e) {
  ThermalGeometry g;
  const EngineState& s = e.state();
  g.radius_m = s.radius;
  g.mass_kg = s.mass;
  g.material = s.material;
  const auto& mats = e.options().materials;
  for (std::size_t k = 0; k < mats.size(); ++k) {
    g.materials.push_back({e.options().material_names[k], mats[k].youngs_modulus_Pa, mats[k].youngs_modulus_real_Pa,
                           mats[k].poisson_ratio, mats[k].conductivity_W_mK, mats[k].heat_capacity_J_kgK});
  }
  for (const WallSpec& w : e.walls()) g.walls.push_back({w.name, w.material});
  return g;
}

WallSpec Plane() {
  WallSpec w;
  w.kind = WallSpec::Kind::kPlane;
  w.name = "plane";
  w.material = 1;
  w.point = {0, 0, 0};
  w.normal = {0, 1, 0};
  return w;
}

// Steps `frames` frames of `steps_per_frame` steps, feeding the thermal model and the tally.
void Drive(DemEngine& e, DirectThermal& thermal, HeatTally& tally, int frames, int steps_per_frame) {
  ContactFrame f;
  for (int k = 0; k < frames; ++k) {
    e.Step(steps_per_frame);
    e.TakeFrame(&f);
    thermal.Consume(f);
    tally.Add(f);
  }
}

ThermalConfig Adiabatic(double lambda) {
  ThermalConfig t;
  t.lambda = lambda;
  t.adiabatic_walls = true;
  t.output_interval_s = 0.01;
  return t;
}

// A sphere launched sliding on a plane slides for t_s = 2 v0 / (7 mu g) over a slip distance
// v0^2 / (7 mu g) (the contact point decelerates at 3.5 mu g); sliding friction turns
// lambda mu_k m g x distance into heat, half of it into the particle (equal partition).
TEST(ThermalGeneration, SlidingSphereTurnsMuMgDistanceIntoHeat) {
  const double mu = 0.5, v0 = 0.5, lambda = 0.3;
  DemEngine e(Options(mu, 0.6));
  e.AddWall(Plane());
  const double r = 0.00635 / 2.0;
  e.AddParticle({0, r - 4.3e-6, 0}, r, 0);
  e.Step(20000);  // settle on the plane
  e.mutable_state().v[0] = {v0, 0, 0};
  e.ResetLedger();
  const ThermalGeometry g = GeometryOf(e);
  DirectThermal thermal(g, Adiabatic(lambda), EffectsConfig{});
  HeatTally tally;
  Drive(e, thermal, tally, 100, 100);  // 0.1 s, frames every 1 ms
  const double m = g.mass_kg[0];
  const double distance = v0 * v0 / (7.0 * mu * 9.81);
  const double expected = mu * m * 9.81 * distance;
  const double sliding = tally.generated_J[HeatIndex(Mechanism::kSliding, Partner::kParticleWall)];
  EXPECT_NEAR(sliding / expected, 1.0, 0.01) << sliding << " vs " << expected;
  // The tally is the mechanics' own dissipation, to round-off (frames carry doubles).
  EXPECT_NEAR(sliding, e.state().dissipated_total_J[HeatIndex(Mechanism::kSliding, Partner::kParticleWall)],
              1e-12 * sliding);
  // Half goes into the particle, half into the wall; lambda scales the temperature.
  const double c = m * 460.0;
  EXPECT_NEAR(tally.wall_share_J[static_cast<int>(Mechanism::kSliding)], 0.5 * sliding, 1e-12 * sliding);
  const ThermalCurve curve = thermal.Finish();
  EXPECT_NEAR(curve.MeanRise(curve.time_s.size() - 1, lambda) * c, lambda * 0.5 * tally.Total_J(), 1e-9 * tally.Total_J());
  EXPECT_NEAR(curve.Balance(lambda).generated_absorbed_J, lambda * 0.5 * tally.Total_J(), 1e-9 * tally.Total_J());
}

// Two spheres collide head-on at relative speed v: the viscous heat is 1/2 m* v^2 (1 - e^2),
// split equally between them.
TEST(ThermalGeneration, CollisionGeneratesHalfReducedMassV2TimesOneMinusE2) {
  const double e_nominal = 0.6, v = 0.5, lambda = 0.19;
  EngineOptions o = Options(0.5, e_nominal);
  o.gravity_m_s2 = {0, 0, 0};
  DemEngine e(o);
  const double r = 0.00635 / 2.0;
  e.AddParticle({-r - 1e-5, 0, 0}, r, 0, {0.5 * v, 0, 0});
  e.AddParticle({r + 1e-5, 0, 0}, r, 0, {-0.5 * v, 0, 0});
  e.ResetLedger();
  const ThermalGeometry g = GeometryOf(e);
  DirectThermal thermal(g, Adiabatic(lambda), EffectsConfig{});
  HeatTally tally;
  Drive(e, thermal, tally, 50, 40);  // 20 ms; the contact lasts under 1 ms
  const double m_star = 0.5 * g.mass_kg[0];
  const double v_out = e.state().v[1].x - e.state().v[0].x;
  const double e_actual = v_out / v;
  EXPECT_NEAR(e_actual, e_nominal, 0.02 * e_nominal);  // Thornton 2013 gamma(e) fit
  const double viscous = tally.generated_J[HeatIndex(Mechanism::kViscous, Partner::kParticleParticle)];
  EXPECT_NEAR(viscous, 0.5 * m_star * v * v * (1.0 - e_actual * e_actual), 1e-3 * viscous);
  EXPECT_NEAR(viscous / (0.5 * m_star * v * v * (1.0 - e_nominal * e_nominal)), 1.0, 0.03);
  EXPECT_LT(tally.generated_J[HeatIndex(Mechanism::kSliding, Partner::kParticleParticle)], 1e-9 * viscous);
  const ThermalCurve curve = thermal.Finish();
  const double c = g.mass_kg[0] * 460.0;
  // Equal partition: both spheres warm by lambda x viscous / 2 / C (the contact has opened, so
  // conduction has only acted for the contact time).
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(curve.FinalTemperatures_K(lambda)[i] - 293.15, lambda * 0.5 * viscous / c, 1e-3 * lambda * viscous / c);
  }
}

// A small bed tumbling in a rotating cylinder with the paper's walls: the generated heat of the
// frames is lambda x the mechanics' dissipated energy, per mechanism and partner.
TEST(ThermalGeneration, TotalHeatIsLambdaTimesDissipatedEnergy) {
  EngineOptions o = Options(0.5, 0.6);
  o.rolling = "constant_torque";
  o.particle_particle.static_friction = 0.8;
  o.particle_wall.static_friction = 0.8;
  o.particle_particle.rolling_friction = 0.03;
  o.particle_wall.rolling_friction = 0.03;
  o.contain_radius_m = 0.03;
  o.contain_z_min_m = 0.0;
  o.contain_z_max_m = 0.0135;
  DemEngine e(o);
  WallSpec ring;
  ring.kind = WallSpec::Kind::kCylinder;
  ring.name = "ring";
  ring.material = 1;
  ring.radius_m = 0.03;
  e.AddWall(ring);
  WallSpec back = Plane();
  back.name = "back_wall";
  back.normal = {0, 0, 1};
  e.AddWall(back);
  WallSpec front = Plane();
  front.name = "front_wall";
  front.point = {0, 0, 0.0135};
  front.normal = {0, 0, -1};
  e.AddWall(front);
  const double r = 0.00635 / 2.0;
  int n = 0;
  for (int row = 0; row < 4; ++row) {
    for (int col = -2; col <= 2; ++col) {
      for (int layer = 0; layer < 2; ++layer) {
        e.AddParticle({col * 2.1 * r + 0.2 * r * layer, -0.02 + row * 2.1 * r, r + 1e-4 + layer * 2.05 * r}, r, 0);
        ++n;
      }
    }
  }
  e.Step(20000);  // pour
  e.SetWallAngularVelocity(55.0 * 2.0 * std::numbers::pi / 60.0);
  e.ResetLedger();
  const ThermalGeometry g = GeometryOf(e);
  ThermalConfig t;
  t.lambda = 0.19;
  DirectThermal thermal(g, t, EffectsConfig{});
  HeatTally tally;
  Drive(e, thermal, tally, 100, 200);  // 0.2 s at 2 ms frames
  const auto& d = e.state().dissipated_total_J;
  double total = 0.0;
  for (int k = 0; k < kMechanisms * kPartners; ++k) {
    EXPECT_NEAR(tally.generated_J[k], d[k], 1e-6 * std::abs(d[k]) + 1e-15) << "index " << k;
    total += d[k];
  }
  ASSERT_GT(total, 1e-5);
  EXPECT_NEAR(tally.Total_J(), total, 1e-6 * total);
  const ThermalCurve curve = thermal.Finish();
  double absorbed = 0.0;
  for (double x : tally.absorbed_J) absorbed += x;
  EXPECT_NEAR(curve.Balance(t.lambda).generated_absorbed_J, t.lambda * absorbed, 1e-9 * absorbed);
  EXPECT_NEAR(curve.Balance(t.lambda).Residual_J(), 0.0, 1e-9 * absorbed);
  // Every mechanism is active in a tumbling bed.
  for (int m = 0; m < kMechanisms; ++m) EXPECT_GT(tally.MechanismShares()[m], 0.0) << kMechanismNames[m];
}

}  // namespace
}  // namespace drumlab::solver
