// Rolling resistance sub-model "none": no rolling torque (compiled out of the kernels).
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_ROLLING_NONE_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_ROLLING_NONE_H_

#include <string_view>

#include "contact/rolling_constant_torque.h"
#include "drumlab/solver/vec3.h"

namespace drumlab::solver::contact {

struct NoRolling {
  static constexpr std::string_view kName = "none";
  static bool Apply(double, double, double, Vec3, double, double, RollingResult*) {
    return false;
  }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_ROLLING_NONE_H_
