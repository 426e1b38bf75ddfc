// The registered loss effects (EffectDefaults::kLoss) resolved for one geometry, for the particle
// network and the lumped model: the weights of a particle's exposure, every loss effect's
// coefficients and reservoir, all as flat arrays in registry order, so that neither model tests an
// effect's name or flag in its loops.
#ifndef DRUMLAB_SOLVER_SRC_EFFECTS_LOSSES_H_
#define DRUMLAB_SOLVER_SRC_EFFECTS_LOSSES_H_

#include <array>
#include <cstddef>
#include <tuple>
#include <type_traits>

#include "drumlab/solver/config.h"

namespace drumlab::solver::effects {

struct NoWeighting {
  explicit NoWeighting(const ThermalGeometry&) {}
};
template <class E, class = void>
struct WeightingOf {
  using type = NoWeighting;
};
template <class E>
struct WeightingOf<E, std::void_t<typename E::Weighting>> {
  using type = typename E::Weighting;
};

template <class List>
class LossTermsOf;

template <class... Es>
class LossTermsOf<EffectList<Es...>> {
 public:
  static constexpr std::size_t kLosses = EffectList<Es...>::kLosses;
  static constexpr std::size_t kWeights = EffectList<Es...>::kLossWeights;
  // First weight of each loss effect (and kWeights at the end).
  static constexpr std::array<std::size_t, kLosses + 1> kBegin = [] {
    std::array<std::size_t, kLosses + 1> b{};
    std::size_t loss = 0, w = 0;
    auto one = [&]<class E>() {
      if constexpr (E::kLoss) {
        b[loss++] = w;
        w += LossWeightCount<E>();
      }
    };
    (one.template operator()<Es>(), ...);
    b[kLosses] = w;
    return b;
  }();

  explicit LossTermsOf(const ThermalGeometry& geometry) : weightings_(typename WeightingOf<Es>::type(geometry)...) {}

  // The weights of every loss effect for one exposure (kWeights values).
  void Weights(const ParticleExposure& x, double* out) const {
    std::size_t k = 0;
    std::apply([&](const auto&... w) { (Put(w, x, out, k), ...); }, weightings_);
  }
  // The coefficients of every loss effect under `effects` [W/K per unit weight] (kWeights values;
  // 0 for an effect that is off).
  static void Coefficients(const EffectsConfig& effects, double* out) {
    std::size_t k = 0;
    auto one = [&]<class E>() {
      if constexpr (E::kLoss)
        for (double c : E::Coefficients(E::Of(effects))) out[k++] = c;
    };
    (one.template operator()<Es>(), ...);
  }
  // The reservoir temperature of every loss effect minus t0 [K] (kLosses values).
  static void ReservoirRises_K(const EffectsConfig& effects, double t0, double* out) {
    std::size_t k = 0;
    auto one = [&]<class E>() {
      if constexpr (E::kLoss) out[k++] = E::Reservoir_K(E::Of(effects)) - t0;
    };
    (one.template operator()<Es>(), ...);
  }
  // Whether a loss that is on needs the particles' speeds.
  static bool NeedsSpeed(const EffectsConfig& effects) { return (Es::NeedsSpeed(Es::Of(effects)) || ...); }
  // The conductance of loss `loss`: sum over its weights of coefficient x weight [W/K].
  static double Conductance(const double* coefficients, const double* weights, std::size_t loss) {
    double g = 0.0;
    for (std::size_t f = kBegin[loss]; f < kBegin[loss + 1]; ++f) g += coefficients[f] * weights[f];
    return g;
  }

 private:
  template <class W>
  static void Put(const W& w, const ParticleExposure& x, double* out, std::size_t& k) {
    if constexpr (!std::is_same_v<W, NoWeighting>)
      for (double v : w(x)) out[k++] = v;
  }
  std::tuple<typename WeightingOf<Es>::type...> weightings_;
};

using LossTerms = LossTermsOf<Effects>;

}  // namespace drumlab::solver::effects

#endif  // DRUMLAB_SOLVER_SRC_EFFECTS_LOSSES_H_
