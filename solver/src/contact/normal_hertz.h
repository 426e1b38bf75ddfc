// Normal elastic sub-model: Hertz (paper eq. 4), F = 4/3 E* sqrt(R*) delta^(3/2), tangent
// stiffness K_n = 2 E* sqrt(R* delta). It also supplies the critical time steps of the run:
// the Rayleigh wave step of the smallest particle and the stability step of a Hertz impact.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_NORMAL_HERTZ_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_NORMAL_HERTZ_H_

#include <cmath>
#include <string_view>
#include <vector>

#include "contact/contact_const.h"
#include "drumlab/solver/config.h"

namespace drumlab::solver {
struct TimeStepLimits;  // drumlab/solver/dem.h
}  // namespace drumlab::solver

namespace drumlab::solver::contact {

// What a time-step limit needs to know of the run: the smallest particle, its material, the
// materials it may touch (itself and the walls) and the reference impact speed.
struct TimeStepInput {
  Material particle;
  double radius_m = 0.0;
  std::vector<Material> wall_materials;
  double reference_speed_m_s = 0.0;
};

struct HertzNormal {
  static constexpr std::string_view kName = "hertz";

  // The normal spring at overlap delta.
  struct Spring {
    double sqrt_d = 0.0;   // sqrt(delta)
    double sqrt_rd = 0.0;  // sqrt(R* delta), the contact radius
    double kn = 0.0;       // tangent stiffness
    double fel = 0.0;      // elastic force
  };
  static Spring At(const ContactConst& c, double sqrt_r_eff, double delta) {
    Spring s;
    s.sqrt_d = std::sqrt(delta);
    s.sqrt_rd = sqrt_r_eff * s.sqrt_d;
    s.kn = 2.0 * c.e_star * s.sqrt_rd;
    s.fel = (2.0 / 3.0) * s.kn * delta;  // (4/3) E* sqrt(R*) delta^1.5
    return s;
  }
  // Elastic force and stored energy (2/5) F delta of a contact outside the step loop.
  static double ElasticForce(double e_star, double r_eff, double delta) {
    return 4.0 / 3.0 * e_star * std::sqrt(r_eff) * delta * std::sqrt(delta);
  }
  static double ElasticEnergy(double e_star, double r_eff, double delta) {
    const double sqrt_rd = std::sqrt(r_eff * delta);
    return (8.0 / 15.0) * e_star * sqrt_rd * delta * delta;
  }
  // Rayleigh step of the smallest particle; Hertz impact step (2 sqrt(m*/K_n) at the deepest
  // overlap of an impact at the reference speed) of the softest of particle-particle and
  // particle-wall contacts.
  static TimeStepLimits Limits(const TimeStepInput& in);
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_NORMAL_HERTZ_H_
