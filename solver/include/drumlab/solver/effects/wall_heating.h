// The walls as one lumped heat capacity that warms and loses heat to the room, instead of a fixed
// temperature.
#ifndef DRUMLAB_SOLVER_EFFECTS_WALL_HEATING_H_
#define DRUMLAB_SOLVER_EFFECTS_WALL_HEATING_H_

#include <string>
#include <vector>

#include "drumlab/solver/effects/effect.h"

namespace drumlab::solver {

struct WallHeatingEffect {
  bool enabled = false;
  double heat_capacity_J_K = 2000.0;  // lumped heat capacity of all walls
  double loss_W_K = 0.5;              // conductance from the walls to ambient
  template <class V>
  void Visit(V& v) {
    v.Field("enabled", enabled, "walls as a lumped heat capacity instead of fixed temperature");
    v.Field("heat_capacity_J_K", heat_capacity_J_K, "wall heat capacity [J/K]", config::Positive());
    v.Field("loss_W_K", loss_W_K, "wall-to-ambient conductance [W/K]", config::NonNegative());
  }
};

struct WallHeating : EffectDefaults {
  static constexpr const char* kName = "wall_heating";
  using Config = WallHeatingEffect;
  struct Slot {
    WallHeatingEffect wall_heating;
  };
  static Config& Of(Slot& s) { return s.wall_heating; }
  static const Config& Of(const Slot& s) { return s.wall_heating; }

  // PMMA plates 250-1700 J/K each plus the ring, of which at least the part under the bed takes
  // part in 30 minutes (heat penetrates ~14 mm of PMMA in that time), so C_w is searched in
  // [100, 2·10⁴] J/K: below ~100 J/K the wall would follow the bed within a minute, a basin that
  // only mimics a smaller wall conductance. The loss to the room (natural convection from ~0.1 m²
  // of plate, 0.5-1 W/K) in [10⁻³, 10] W/K. Both in log space: their effect on the bed scales with
  // ratios (time constant C_w/(G + G_wa), coupling G_wa/(G + G_wa)), not with differences.
  static std::vector<EffectParameter> Parameters() {
    return {{"heat_capacity_J_K", "", 100.0, 2e4, 1000.0, true, 100.0, 2e4},
            {"loss_W_K", "", 1e-3, 10.0, 0.5, true, 0.0, 10.0}};
  }

  static constexpr bool kWallNode = true;
  static WallNodeParams WallNode(const Config& w) { return {w.enabled, w.heat_capacity_J_K, w.loss_W_K}; }
  static std::vector<std::string> RegressionTerms() { return {"wall"}; }
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_EFFECTS_WALL_HEATING_H_
