// The contact-model registry: one list per sub-model kind, one line per model. A configuration
// names a model of each kind; ResolveContactModel turns the names into list indices once, before
// the step loop, and WithContactModel instantiates the caller's code for the chosen combination.
//
// Adding a model: write its file (see the models below for the interface of each kind) and add
// its type to the kind's list here. Names come from each model's kName. A model with parameters
// of its own declares them in its header as a `Parameters` struct with `Visit` (doubles, with
// their docs and range checks) and holds a member `Parameters parameters` that its functions
// read (friction_velocity_decay.h): the config's keys, their checks, the configuration reference
// and the engine's copy of the values all come from that struct.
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

// A model's parameters: its `Parameters`, or none.
struct NoParameters {
  template <class V>
  void Visit(V&) {}
};
template <class M>
concept HasParameters = requires { typename M::Parameters; };
template <class M>
struct ParametersOfModel {
  using type = NoParameters;
};
template <HasParameters M>
struct ParametersOfModel<M> {
  using type = typename M::Parameters;
};
template <class M>
using ParametersOf = typename ParametersOfModel<M>::type;

// The parameters of model M in a ModelParameters.
template <class M>
struct ParameterSlot {
  [[no_unique_address]] ParametersOf<M> parameters;
};

template <class... Models>
struct ModelList {
  static constexpr std::size_t kSize = sizeof...(Models);
  // One slot per model for its parameters (ModelParameters derives from every list's).
  struct Slots : ParameterSlot<Models>... {};
  // Calls f.template operator()<Model>() for every model, in order.
  template <class F>
  static void ForEach(F&& f) {
    (f.template operator()<Models>(), ...);
  }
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

// Calls f.template operator()<Model>(kind) for every model of every kind, in registry order.
template <class F>
void ForEachModel(F&& f) {
  NormalModels::ForEach([&]<class M>() { f.template operator()<M>(ContactModelKind::kNormal); });
  DampingModels::ForEach([&]<class M>() { f.template operator()<M>(ContactModelKind::kDamping); });
  FrictionModels::ForEach([&]<class M>() { f.template operator()<M>(ContactModelKind::kFriction); });
  RollingModels::ForEach([&]<class M>() { f.template operator()<M>(ContactModelKind::kRolling); });
  LeverArms::ForEach([&]<class M>() { f.template operator()<M>(ContactModelKind::kRollingLeverArm); });
}

// The parameters of every registered model, typed (the engine's copy of the config's values).
struct ModelParameters : NormalModels::Slots,
                         DampingModels::Slots,
                         FrictionModels::Slots,
                         RollingModels::Slots,
                         LeverArms::Slots {
  template <class M>
  const ParametersOf<M>& Of() const {
    return static_cast<const ParameterSlot<M>&>(*this).parameters;
  }
  template <class M>
  ParametersOf<M>& Of() {
    return static_cast<ParameterSlot<M>&>(*this).parameters;
  }
};

// Model M with its parameters from `p`.
template <class M>
M MakeModel(const ModelParameters& p) {
  M m{};
  if constexpr (HasParameters<M>) m.parameters = p.Of<M>();
  return m;
}

// The chosen model of each kind, as indices into the lists above, and the models' parameters.
struct ResolvedContactModel {
  std::size_t normal = 0, damping = 0, friction = 0, rolling = 0, lever = 0;
  ModelParameters parameters;
};

struct ContactModelChoice {
  std::string normal = "hertz";
  std::string damping = "thornton";
  std::string friction = "stick_slip";
  std::string rolling = "constant_torque";
  std::string rolling_lever_arm = "min_radius";
  ContactModelParameters parameters = DefaultContactModelParameters();
};

// Resolves the names and the parameters; on an unknown name, an unknown parameter or a value out
// of its range returns false and the reason (the key, the value or name, what is allowed) in
// *reason.
bool ResolveContactModel(const ContactModelChoice& names, ResolvedContactModel* out, std::string* reason);

// The contact model of the combination `Model` (a ContactModel<...>) with its sub-models'
// parameters.
template <class Model>
Model MakeContactModel(const ModelParameters& p) {
  return Model{MakeModel<typename Model::Normal>(p), MakeModel<typename Model::Damping>(p),
               MakeModel<typename Model::Friction>(p), MakeModel<typename Model::Rolling>(p),
               MakeModel<typename Model::Lever>(p)};
}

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
