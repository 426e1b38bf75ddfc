// Stand-in for the stored mechanics of the paper's drum (tests and benchmarks only): the
// solver's LumpedModel of one condition built from analytic paper-scale magnitudes (calibration
// notes §3.3) instead of a DEM window, so that the solver's own lumped thermal model
// (solver/thermal.h LumpedCurve) can be driven without hours of DEM.
#ifndef DRUMLAB_TESTS_CALIBRATION_PAPER_MECHANICS_H_
#define DRUMLAB_TESTS_CALIBRATION_PAPER_MECHANICS_H_

#include <cmath>
#include <numbers>

#include "drumlab/calibration/solver_model.h"
#include "standin.h"

namespace drumlab::calibration::testing {

inline StoredMechanics PaperMechanics(const solver::SimulationConfig&, const MechanicalParameters& theta,
                                      const Condition& c) {
  const StandInMechanics s = Mechanics(theta, c);
  const double d = 0.00635;
  const double omega = c.rpm * 2.0 * std::numbers::pi / 60.0;
  const double surface_speed = 0.3 * omega * 0.125;  // mean particle speed, a third of the wall's
  StoredMechanics m;
  m.lumped.heat_capacity_J_K = s.heat_capacity_J_K;
  m.lumped.absorbed_power_W = s.power_W;
  m.drive_power_W = 1.25 * s.power_W;  // the walls take part of the drive's work (energy bound)
  m.lumped.wall_share_power_W = 0.05 * s.power_W;
  m.lumped.wall_conductance_W_K = s.wall_conductance_W_K;
  m.lumped.LossWeight("convection.surface_area_m2") = s.area_m2;
  m.lumped.LossWeight("convection.ranz_marshall_s1_m") = c.particles * std::numbers::pi * d;
  m.lumped.LossWeight("convection.ranz_marshall_s2") =
      c.particles * std::numbers::pi * std::pow(d, 1.5) * std::sqrt(surface_speed);
  m.lumped.LossWeight("radiation.surface_area_m2") = s.area_m2;
  // The bed is two grains deep: half the particles touch the front mesh, each showing it pi r².
  m.lumped.LossWeight("mesh_front.front_area_m2") = 0.5 * c.particles * std::numbers::pi * d * d / 4.0;
  m.observables["dynamic_angle_deg"] = s.angle_deg;
  m.observables["fraction_in_flight"] = s.flight_fraction;
  return m;
}

}  // namespace drumlab::calibration::testing

#endif  // DRUMLAB_TESTS_CALIBRATION_PAPER_MECHANICS_H_
