// The effect registry: one line per heat-transfer effect (the effect's header is its only other
// file; effect.h says what it holds). EffectsConfig has one section per entry, in this order, and
// the config reference, the particle network, the lumped model, the heat balance and the
// diagnosis' candidates all come from this list.
#ifndef DRUMLAB_SOLVER_EFFECTS_REGISTRY_H_
#define DRUMLAB_SOLVER_EFFECTS_REGISTRY_H_

#include <cstddef>

#include "drumlab/solver/effects/ambient_drift.h"
#include "drumlab/solver/effects/camera_gain.h"
#include "drumlab/solver/effects/convection.h"
#include "drumlab/solver/effects/mesh_front.h"
#include "drumlab/solver/effects/radiation.h"
#include "drumlab/solver/effects/wall_heating.h"

namespace drumlab::solver {

// The number of lumped-model weights of an effect (its kWeightNames; 0 without a loss).
template <class E>
constexpr std::size_t LossWeightCount() {
  if constexpr (E::kLoss) {
    return E::kWeightNames.size();
  } else {
    return 0;
  }
}

template <class... Es>
struct EffectList {
  static constexpr std::size_t kSize = sizeof...(Es);
  // Effects with a particle loss, and the total number of their weights.
  static constexpr std::size_t kLosses = (std::size_t{Es::kLoss} + ... + 0);
  static constexpr std::size_t kLossWeights = (LossWeightCount<Es>() + ... + 0);
  // Calls f.template operator()<E>() for every effect, in order.
  template <class F>
  static void ForEach(F&& f) {
    (f.template operator()<Es>(), ...);
  }
  // One member per effect, named by the effect (EffectsConfig derives from it).
  struct Slots : Es::Slot... {};
};

// ---- the registry ----------------------------------------------------------------------------
using Effects = EffectList<Convection, WallHeating, Radiation, AmbientDrift, CameraGain, MeshFront>;
// -----------------------------------------------------------------------------------------------

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_EFFECTS_REGISTRY_H_
