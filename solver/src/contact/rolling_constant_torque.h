// Rolling resistance sub-model "constant_torque": Ai, Chen, Rotter & Ooi 2011 model A (EPSD
// without the spring part), M_r = mu_r R_r F_n against the relative rolling velocity, capped so
// that it may stop but not reverse the relative rotation within a step. The one rolling code
// path of particle-particle and particle-wall contacts.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_ROLLING_CONSTANT_TORQUE_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_ROLLING_CONSTANT_TORQUE_H_

#include <cmath>
#include <string_view>

#include "drumlab/solver/vec3.h"

namespace drumlab::solver::contact {

struct RollingResult {
  Vec3 torque;          // on i (the partner takes -torque); against wrel
  double d_roll = 0.0;  // dissipation this step
};

struct ConstantTorqueRolling {
  static constexpr std::string_view kName = "constant_torque";
  // `wrel` is omega_i - omega_partner, `lever` the lever arm R_r, `stop(speed)` the torque that
  // stops a relative rotation of that speed in one step (|wrel| times the reduced moment of
  // inertia over dt). Returns false when no torque acts.
  template <class StopTorque>
  static bool Apply(double mu_r, double lever, double fn, Vec3 wrel, double dt, StopTorque stop, RollingResult* out) {
    if (!(mu_r > 0.0 && fn > 0.0)) return false;
    const double s2 = Norm2(wrel);
    if (!(s2 > 0.0)) return false;
    const double sp = std::sqrt(s2);
    double mr = mu_r * lever * fn;
    const double cap = stop(sp);
    if (mr > cap) mr = cap;
    out->torque = (mr / sp) * wrel;
    out->d_roll = mr * sp * dt;
    return true;
  }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_ROLLING_CONSTANT_TORQUE_H_
