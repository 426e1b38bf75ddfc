// Damping sub-model "tsuji": Tsuji-type dashpot (DEMLab ContactForceN_ViscoElasticNonlinear,
// LIGGGHTS hertz), c_n = eta(e) sqrt(m* K_hz) delta^(1/4) with K_hz = 4/3 E* sqrt(R*). The normal
// force may become attractive at the end of an impact, as in LIGGGHTS.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_DAMPING_TSUJI_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_DAMPING_TSUJI_H_

#include <cmath>
#include <string_view>

#include "contact/contact_const.h"
#include "contact/normal_hertz.h"

namespace drumlab::solver::contact {

struct TsujiDamping {
  static constexpr std::string_view kName = "tsuji";
  static constexpr bool kNoAttraction = false;
  static double Coefficient(double restitution);  // eta(e), TsujiEta
  static double Normal(const ContactConst& c, double sqrt_r_eff, double m_eff, const HertzNormal::Spring& s) {
    return c.damp * std::sqrt(m_eff * (4.0 / 3.0) * c.e_star * sqrt_r_eff * s.sqrt_d);
  }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_DAMPING_TSUJI_H_
