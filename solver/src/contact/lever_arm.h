// Lever arm of the rolling torque (contact.rolling_lever_arm): "min_radius" min(R_i, R_j)
// (Kratos) or "effective_radius" R* = R_i R_j / (R_i + R_j) (LIGGGHTS). At a wall (R_wall
// infinite) both are the particle radius.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_LEVER_ARM_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_LEVER_ARM_H_

#include <algorithm>
#include <string_view>

namespace drumlab::solver::contact {

struct MinRadiusLever {
  static constexpr std::string_view kName = "min_radius";
  static double Pair(double ri, double rj, double /*r_eff*/) { return std::min(ri, rj); }
  static double Wall(double ri) { return ri; }
};

struct EffectiveRadiusLever {
  static constexpr std::string_view kName = "effective_radius";
  static double Pair(double /*ri*/, double /*rj*/, double r_eff) { return r_eff; }
  static double Wall(double ri) { return ri; }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_LEVER_ARM_H_
