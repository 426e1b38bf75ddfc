// Coulomb friction sub-model "stick_slip": mu_s breaks a sticking contact, mu_k holds while it
// slides (per-contact stick/slip state in the history).
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_FRICTION_STICK_SLIP_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_FRICTION_STICK_SLIP_H_

#include <string_view>

#include "contact/contact_const.h"
#include "engine.h"
#include "drumlab/solver/vec3.h"

namespace drumlab::solver::contact {

struct StickSlipFriction {
  static constexpr std::string_view kName = "stick_slip";
  // mu: the bound on |F_t| / F_n now; slide: the coefficient of a sliding contact.
  struct Coefficients {
    double mu = 0.0;
    double slide = 0.0;
  };
  static Coefficients Of(const ContactConst& c, const ContactHistory& h, Vec3 /*vt*/) {
    return {h.sliding ? c.mu_d : c.mu_s, c.mu_d};
  }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_FRICTION_STICK_SLIP_H_
