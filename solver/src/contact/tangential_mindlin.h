// Tangential sub-model: Mindlin spring with history (K_t = 8 G* sqrt(R* delta)) and a dashpot,
// bounded by Coulomb friction (the friction law is a template parameter: stick/slip or velocity
// decay). The one tangential code path of particle-particle and particle-wall contacts.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_TANGENTIAL_MINDLIN_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_TANGENTIAL_MINDLIN_H_

#include <algorithm>
#include <cmath>

#include "contact/contact_const.h"
#include "contact/normal_hertz.h"
#include "engine.h"
#include "drumlab/solver/vec3.h"

namespace drumlab::solver::contact {

struct TangentialResult {
  Vec3 ft;             // tangential force on i (spring plus dashpot, or the Coulomb force)
  double d_vis = 0.0;  // tangential dashpot dissipation while sticking
  double d_slide = 0.0;  // friction dissipation
};

template <class Friction>
struct MindlinTangential {
  // `friction` is the chosen friction model (with its parameters), `fn` the total normal force,
  // `vt` the tangential relative velocity of i at the contact, `ct` the tangential dashpot; updates
  // the history (spring, overlap, stick/slip, stored energy).
  static TangentialResult Apply(const Friction& friction, const ContactConst& c, const HertzNormal::Spring& s,
                                double ct, double fn, double delta, Vec3 n, Vec3 vt, double dt, ContactHistory& h) {
    TangentialResult o;
    const double kt = 8.0 * c.g_star * s.sqrt_rd;  // Mindlin tangential stiffness
    Vec3 ft{};
    if (h.overlap_m > 0.0) {
      ft = h.tangential_force_N;
      // Rotate into the current tangent plane keeping the magnitude, and on unloading scale with
      // the stiffness, K_t ~ sqrt(delta) (Kratos minoring factor): one square root, sqrt(num / den),
      // for both.
      double num = 1.0, den = 1.0;
      if (delta < h.overlap_m) {
        num = delta;
        den = h.overlap_m;
      }
      const double along = Dot(ft, n);
      if (along != 0.0) {
        const double before = Norm2(ft);
        ft -= along * n;
        const double after = Norm2(ft);
        if (after > 0.0) {
          num *= before;
          den *= after;
        }
      }
      if (num != den) ft *= std::sqrt(num / den);
    }
    const Vec3 trial = ft - (kt * dt) * vt;
    // Spring plus dashpot: Coulomb bounds the whole tangential force (Kratos rescales both
    // parts). Checking the spring alone let the dashpot exceed mu F_n many times over at the
    // first touch of a fast-slipping contact, where the spring is still small.
    const Vec3 damped = trial - ct * vt;
    const double damped2 = Norm2(damped);
    const typename Friction::Coefficients mu = friction.Of(c, h, vt);
    const double limit = mu.mu * fn;
    if (damped2 > limit * limit) {
      // Sliding: the whole tangential force is the Coulomb force (mu_k F_n for stick/slip) along
      // the spring-plus-dashpot trial, and the spring is held there.
      const double flim = mu.slide * fn;
      const double mag = std::sqrt(damped2);
      ft = (mag > 0.0 ? flim / mag : 0.0) * damped;
      o.ft = ft;
      h.sliding = 1;
    } else {
      ft = trial;
      o.ft = damped;  // the tangential dashpot acts while sticking
      o.d_vis = ct * Norm2(vt) * dt;
      h.sliding = 0;
    }
    // Friction dissipation = work of the elastic tangential force on the relative motion minus the
    // change of the energy stored in the spring. While sliding this is mu_k F_n v_t dt (eq. 8)
    // plus the spring energy released when a sticking contact breaks (mu_s -> mu_k); while
    // sticking it is the Mindlin micro-slip loss of the incremental spring (stiffness change and
    // unloading scaling), zero for a spring of constant stiffness.
    const double stored_old = h.overlap_m > 0.0 ? h.tangential_energy_J : 0.0;
    const double stored_new = Norm2(ft) / (2.0 * kt);
    o.d_slide = std::max(0.0, -Dot(ft, vt) * dt - (stored_new - stored_old));
    h.tangential_energy_J = stored_new;
    h.tangential_force_N = ft;
    h.overlap_m = delta;
    return o;
  }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_TANGENTIAL_MINDLIN_H_
