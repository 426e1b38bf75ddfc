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
  // `wrel` is omega_i - omega_partner, `lever` the lever arm R_r, `compliance` the change of the
  // relative rotation rate a unit torque makes in one step (dt over the reduced moment of
  // inertia), so |wrel| / compliance is the torque that stops the relative rotation in one step.
  // Returns false when no torque acts.
  static bool Apply(double mu_r, double lever, double fn, Vec3 wrel, double dt, double compliance, RollingResult* out) {
    if (!(mu_r > 0.0 && fn > 0.0)) return false;
    const double s2 = Norm2(wrel);
    if (!(s2 > 0.0)) return false;
    const double sp = std::sqrt(s2);
    double mr = mu_r * lever * fn;
    if (mr * compliance > sp) mr = sp / compliance;  // divides only when the cap holds
    out->torque = (mr / sp) * wrel;
    out->d_roll = mr * sp * dt;
    return true;
  }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_ROLLING_CONSTANT_TORQUE_H_
