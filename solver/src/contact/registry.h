// The contact-model registry: one list per sub-model kind, one line per model. A configuration
// names a model of each kind; ResolveContactModel turns the names into list indices once, before
// the step loop, and WithContactModel instantiates the caller's code for the chosen combination.
//
// Adding a model: write its file (see the models below for the interface of each kind) and add
// its type to the kind's list here. Names come from each model's kName.
#ifndef DRUMLAB_SOLVER_SRC_CONTACT_REGISTRY_H_
#define DRUMLAB_SOLVER_SRC_CONTACT_REGISTRY_H_

#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "contact/contact_model.h"
#include "contact/damping_thornton.h"
#include "contact/damping_tsuji.h"
#include "contact/friction_stick_slip.h"
#include "contact/friction_velocity_decay.h"
#include "contact/lever_arm.h"
#include "contact/normal_hertz.h"
#include "contact/rolling_constant_torque.h"
#include "contact/rolling_none.h"
#include "drumlab/solver/contact_models.h"

namespace drumlab::solver::contact {

template <class... Models>
struct ModelList {
  static constexpr std::size_t kSize = sizeof...(Models);
  static std::vector<std::string> Names() { return {std::string(Models::kName)...}; }
  // Index of `name`, or kSize.
  static std::size_t IndexOf(std::string_view name) {
    constexpr std::string_view kNames[] = {Models::kName...};
    for (std::size_t k = 0; k < kSize; ++k)
      if (kNames[k] == name) return k;
    return kSize;
  }
  // Calls f.template operator()<Model>() for the model at `index` (< kSize).
  template <class F>
  static void With(std::size_t index, F&& f) {
    std::size_t k = 0;
    auto one = [&]<class Model>() {
      if (k++ == index) f.template operator()<Model>();
    };
    (one.template operator()<Models>(), ...);
  }
};

// ---- the registry ----------------------------------------------------------------------------
using NormalModels = ModelList<HertzNormal>;
using DampingModels = ModelList<ThorntonDamping, TsujiDamping>;
using FrictionModels = ModelList<StickSlipFriction, VelocityDecayFriction>;
using RollingModels = ModelList<ConstantTorqueRolling, NoRolling>;
using LeverArms = ModelList<MinRadiusLever, EffectiveRadiusLever>;
// -----------------------------------------------------------------------------------------------

// The chosen model of each kind, as indices into the lists above.
struct ResolvedContactModel {
  std::size_t normal = 0, damping = 0, friction = 0, rolling = 0, lever = 0;
};

struct ContactModelChoice {
  std::string normal = "hertz";
  std::string damping = "thornton";
  std::string friction = "stick_slip";
  std::string rolling = "constant_torque";
  std::string rolling_lever_arm = "min_radius";
};

// Resolves the names; on an unknown name returns false and the reason (the key, the name and the
// known names) in *reason.
bool ResolveContactModel(const ContactModelChoice& names, ResolvedContactModel* out, std::string* reason);

// Calls f.template operator()<ContactModel<...>>() for the resolved combination.
template <class F>
void WithContactModel(const ResolvedContactModel& r, F&& f) {
  NormalModels::With(r.normal, [&]<class N>() {
    DampingModels::With(r.damping, [&]<class D>() {
      FrictionModels::With(r.friction, [&]<class Fr>() {
        RollingModels::With(r.rolling, [&]<class R>() {
          LeverArms::With(r.lever, [&]<class L>() { f.template operator()<ContactModel<N, D, Fr, R, L>>(); });
        });
      });
    });
  });
}

// The damping model's coefficient of the restitution (Thornton gamma, Tsuji eta).
double DampingCoefficient(const ResolvedContactModel& r, double restitution);
// The normal model's critical time steps.
TimeStepLimits NormalTimeStepLimits(const ResolvedContactModel& r, const TimeStepInput& in);

}  // namespace drumlab::solver::contact

#endif  // DRUMLAB_SOLVER_SRC_CONTACT_REGISTRY_H_
