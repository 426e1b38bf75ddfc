// The room (walls, air and surroundings) warming linearly during the run.
#ifndef DRUMLAB_SOLVER_EFFECTS_AMBIENT_DRIFT_H_
#define DRUMLAB_SOLVER_EFFECTS_AMBIENT_DRIFT_H_

#include <string>
#include <vector>

#include "drumlab/solver/effects/effect.h"

namespace drumlab::solver {

struct AmbientDriftEffect {
  bool enabled = false;
  double K_per_h = 0.5;
  template <class V>
  void Visit(V& v) {
    v.Field("enabled", enabled, "room (walls and air) warms linearly");
    v.Field("K_per_h", K_per_h, "ambient warming rate [K/h]");
  }
};

struct AmbientDrift : EffectDefaults {
  static constexpr const char* kName = "ambient_drift";
  using Config = AmbientDriftEffect;
  struct Slot {
    AmbientDriftEffect ambient_drift;
  };
  static Config& Of(Slot& s) { return s.ambient_drift; }
  static const Config& Of(const Slot& s) { return s.ambient_drift; }

  // A controlled room drifts well under 3 K/h.
  static std::vector<EffectParameter> Parameters() { return {{"K_per_h", "", -6.0, 6.0, 0.0, false, -3.0, 3.0}}; }

  static double DriftRate_K_s(const Config& a) { return a.enabled ? a.K_per_h / 3600.0 : 0.0; }
  static std::vector<std::string> RegressionTerms() { return {"drift"}; }
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_EFFECTS_AMBIENT_DRIFT_H_
