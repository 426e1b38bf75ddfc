// A contact model composed of its sub-models (normal elastic, damping, tangential friction,
// rolling resistance, rolling lever arm), as LIGGGHTS composes its granular models at compile
// time. The engine's kernels are instantiated once per combination (registry.h) and choose one
// before the step loop, so no contact ever tests a model name or flag. The model holds one object
// of each sub-model: a sub-model with parameters of its own reads them from its object
// (MakeContactModel in registry.h fills them from the config), one without them is empty and
// costs nothing.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_CONTACT_MODEL_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_CONTACT_MODEL_H_

#include "contact/contact_const.h"
#include "contact/rolling_constant_torque.h"
#include "contact/tangential_mindlin.h"
#include "engine.h"
#include "drumlab/solver/vec3.h"

namespace drumlab::solver::contact {

// Normal and tangential force of one contact.
struct ContactForce {
  Vec3 force;     // on i
  Vec3 ft;        // tangential part (for torques)
  double fn = 0;  // total normal force (>= 0 unless the damping model allows attraction)
  double d_vis = 0;    // viscous dissipation (normal and tangential dashpots)
  double d_slide = 0;  // friction dissipation
};

template <class NormalModel, class DampingModel, class FrictionModel, class RollingModel, class LeverModel>
struct ContactModel {
  using Normal = NormalModel;
  using Damping = DampingModel;
  using Friction = FrictionModel;
  using Tangential = MindlinTangential<FrictionModel>;
  using Rolling = RollingModel;
  using Lever = LeverModel;

  [[no_unique_address]] Normal normal;
  [[no_unique_address]] Damping damping;
  [[no_unique_address]] Friction friction;
  [[no_unique_address]] Rolling rolling;
  [[no_unique_address]] Lever lever;

  // Paper eqs. 4-5 at overlap `delta`: `n` points from i towards the partner, `vrel` is the
  // velocity of i relative to the partner at the contact point. Updates the history.
  ContactForce Force(const ContactConst& c, double sqrt_r_eff, double m_eff, double delta, Vec3 n, Vec3 vrel,
                     double dt, ContactHistory& h) const {
    ContactForce o;
    const typename Normal::Spring s = normal.At(c, sqrt_r_eff, delta);
    const double cn = damping.Normal(c, sqrt_r_eff, m_eff, s);
    const double ct = cn * c.ct_ratio;  // sqrt(K_t / K_n) = sqrt(4 G* / E*)
    const double ddot = Dot(vrel, n);   // approach rate
    double fvis = cn * ddot;
    double fn = s.fel + fvis;
    if (Damping::kNoAttraction && fn < 0.0) {
      fvis = -s.fel;
      fn = 0.0;
    }
    o.d_vis = fvis * ddot * dt;
    const Vec3 vt = vrel - ddot * n;
    const TangentialResult t = Tangential::Apply(friction, c, s, ct, fn, delta, n, vt, dt, h);
    o.ft = t.ft;
    o.d_vis += t.d_vis;
    o.d_slide = t.d_slide;
    o.fn = fn;
    o.force = o.ft - fn * n;
    return o;
  }

  // Rolling torque of a contact whose force is `f`; see ConstantTorqueRolling::Apply.
  bool Roll(const ContactConst& c, double lever_arm, const ContactForce& f, Vec3 wrel, double dt, double compliance,
            RollingResult* out) const {
    return rolling.Apply(c.mu_r, lever_arm, f.fn, wrel, dt, compliance, out);
  }
};

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_CONTACT_MODEL_H_
