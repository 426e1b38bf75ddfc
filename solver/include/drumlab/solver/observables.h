// Flow observables of a rotating drum and the regime label.
//
// Regime rule (documented thresholds, applied to time averages over a window or to one sample):
//   Froude >= 1                                   -> centrifuging (Mellmann 2001: Fr >= 1)
//   fraction in flight >= cataract_flight         -> cataracting (particles thrown free)
//   bed not lifted (COM angle < slip_com_deg)     -> slipping (bed slides on the ring)
//   angle-of-repose fluctuation >= slump_std_deg  -> slumping (intermittent avalanches)
//   surface curvature >= cascade_curvature_deg    -> cascading (kidney-shaped surface)
//   otherwise                                     -> rolling (flat surface, continuous)
#ifndef DRUMLAB_SOLVER_OBSERVABLES_H_
#define DRUMLAB_SOLVER_OBSERVABLES_H_

#include <span>
#include <string>
#include <vector>

#include "drumlab/solver/dem.h"

namespace drumlab::solver {

struct RegimeThresholds {
  double cataract_flight = 0.2;  // 800-particle paper drum: 0.11 at 15 rpm, 0.35 at 55 rpm (measured)
  double slip_com_deg = 3.0;
  double slump_std_deg = 5.0;
  double cascade_curvature_deg = 12.0;
};

struct RegimeInputs {
  double froude_number = 0.0;
  double fraction_in_flight = 0.0;
  double centre_of_mass_angle_deg = 0.0;  // magnitude matters
  double angle_of_repose_std_deg = 0.0;   // 0 for a single sample
  double surface_curvature_deg = 0.0;
};

std::string ClassifyRegime(const RegimeInputs& in, const RegimeThresholds& t = {});

// Observables of one configuration. `in_flight[i]` marks particles with no particle contact and
// no ring contact; `omega` is the drum angular velocity (its sign orients the angles so that a
// bed dragged up by the drum has positive angles); `drum_radius` for the Froude number.
FlowObservables ComputeFlowObservables(std::span<const Vec3> position, std::span<const double> radius,
                                       std::span<const double> mass, const std::vector<bool>& in_flight,
                                       double omega_rad_s, double drum_radius_m, double gravity_m_s2,
                                       double time_s);

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_OBSERVABLES_H_
