// Damping sub-model "thornton": Thornton, Cummins & Cleary 2013 (Powder Technol. 233). The
// dashpot is c_n = 2 gamma(e) sqrt(m* K_n) with the tangent Hertz stiffness K_n, the same gamma
// tangentially (Kratos, Yade), and the normal force is not allowed to attract (the fit assumes
// F_n >= 0).
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_DAMPING_THORNTON_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_DAMPING_THORNTON_H_

#include <cmath>
#include <string_view>

#include "contact/contact_const.h"
#include "contact/normal_hertz.h"

namespace drumlab::solver::contact {

struct ThorntonDamping {
  static constexpr std::string_view kName = "thornton";
  static constexpr bool kNoAttraction = true;
  static double Coefficient(double restitution);  // gamma(e), ThorntonGamma
  static double Normal(const ContactConst& c, double /*sqrt_r_eff*/, double m_eff, const HertzNormal::Spring& s) {
    return 2.0 * c.damp * std::sqrt(m_eff * s.kn);
  }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_DAMPING_THORNTON_H_
