// A gain of the camera on the temperature rise (synthetic recordings only): the measured rise is
// the true rise times the factor.
#ifndef DRUMLAB_SOLVER_EFFECTS_CAMERA_GAIN_H_
#define DRUMLAB_SOLVER_EFFECTS_CAMERA_GAIN_H_

#include <string>
#include <vector>

#include "drumlab/solver/effects/effect.h"

namespace drumlab::solver {

struct CameraGainEffect {
  bool enabled = false;
  double factor = 1.0;
  template <class V>
  void Visit(V& v) {
    v.Field("enabled", enabled, "measured rise is the true rise times factor (synthetic data only)");
    v.Field("factor", factor, "camera gain on the temperature rise", config::Positive());
  }
};

struct CameraGain : EffectDefaults {
  static constexpr const char* kName = "camera_gain";
  using Config = CameraGainEffect;
  struct Slot {
    CameraGainEffect camera_gain;
  };
  static Config& Of(Slot& s) { return s.camera_gain; }
  static const Config& Of(const Slot& s) { return s.camera_gain; }

  // A camera gain beyond ±20 % is an operator error.
  static std::vector<EffectParameter> Parameters() { return {{"factor", "", 0.5, 2.0, 1.0, false, 0.8, 1.25}}; }

  static constexpr bool kScalesLikeLambda = true;
  static double MeasurementGain(const Config& g) { return g.enabled ? g.factor : 1.0; }
  static constexpr bool kCameraReading = true;
  static std::vector<std::string> RegressionTerms() { return {"scale"}; }
  static std::string DiagnosisNote() {
    return "camera_gain: a gain on the measured rise multiplies the curve exactly as lambda does, so temperature "
           "data cannot detect it (the fitted lambda absorbs it: lambda_fit = gain x lambda); check the emissivity "
           "setting or compare with a thermocouple";
  }
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_EFFECTS_CAMERA_GAIN_H_
