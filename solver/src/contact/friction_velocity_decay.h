// Coulomb friction sub-model "velocity_decay" (Kratos' FRICTION_DECAY law): mu = mu_k +
// (mu_s - mu_k) exp(-decay |v_t|), no stick/slip memory; a sliding contact takes the same mu.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_FRICTION_VELOCITY_DECAY_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_FRICTION_VELOCITY_DECAY_H_

#include <cmath>
#include <string_view>

#include "contact/contact_const.h"
#include "engine.h"
#include "drumlab/solver/vec3.h"

namespace drumlab::solver::contact {

struct VelocityDecayFriction {
  static constexpr std::string_view kName = "velocity_decay";
  struct Coefficients {
    double mu = 0.0;
    double slide = 0.0;
  };
  static Coefficients Of(const ContactConst& c, const ContactHistory& /*h*/, Vec3 vt) {
    const double mu = c.mu_d + (c.mu_s - c.mu_d) * std::exp(-c.friction_decay_s_m * std::sqrt(Norm2(vt)));
    return {mu, mu};
  }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_FRICTION_VELOCITY_DECAY_H_
