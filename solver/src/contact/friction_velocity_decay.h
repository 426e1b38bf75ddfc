// Coulomb friction sub-model "velocity_decay" (Kratos' FRICTION_DECAY law): mu = mu_k +
// (mu_s - mu_k) exp(-friction_decay_s_m |v_t|), no stick/slip memory; a sliding contact takes the
// same mu. Its one parameter is its own (Parameters below): the registry makes it the
// [contact] key `friction_decay_s_m`.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_FRICTION_VELOCITY_DECAY_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_FRICTION_VELOCITY_DECAY_H_

#include <cmath>
#include <string_view>

#include "contact/contact_const.h"
#include "drumlab/core/config.h"
#include "engine.h"
#include "drumlab/solver/vec3.h"

namespace drumlab::solver::contact {

struct VelocityDecayFriction {
  static constexpr std::string_view kName = "velocity_decay";
  struct Parameters {
    double friction_decay_s_m = 500.0;  // 0 gives a constant mu_s
    template <class V>
    void Visit(V& v) {
      v.Field("friction_decay_s_m", friction_decay_s_m, "decay of static to dynamic friction with slip speed [s/m]",
              config::NonNegative());
    }
  };
  Parameters parameters;

  struct Coefficients {
    double mu = 0.0;
    double slide = 0.0;
  };
  Coefficients Of(const ContactConst& c, const ContactHistory& /*h*/, Vec3 vt) const {
    const double mu = c.mu_d + (c.mu_s - c.mu_d) * std::exp(-parameters.friction_decay_s_m * std::sqrt(Norm2(vt)));
    return {mu, mu};
  }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_FRICTION_VELOCITY_DECAY_H_
