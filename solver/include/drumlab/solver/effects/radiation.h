// Linearised radiative exchange of the exposed particle surface with the surroundings:
// eps sigma (Ts^4 - T^4) ~ 4 eps sigma Ts^3 (Ts - T) for T near Ts.
#ifndef DRUMLAB_SOLVER_EFFECTS_RADIATION_H_
#define DRUMLAB_SOLVER_EFFECTS_RADIATION_H_

#include <array>
#include <numbers>
#include <vector>

#include "drumlab/solver/effects/effect.h"

namespace drumlab::solver {

inline constexpr double kStefanBoltzmann_W_m2K4 = 5.670374419e-8;

struct RadiationEffect {
  bool enabled = false;
  double emissivity = 0.38;
  double surroundings_K = 293.15;
  double exposed_fraction = 0.5;
  template <class V>
  void Visit(V& v) {
    v.Field("enabled", enabled, "linearised radiative exchange with the surroundings");
    v.Field("emissivity", emissivity, "particle emissivity", config::InRange(0.0, 1.0));
    v.Field("surroundings_K", surroundings_K, "surroundings temperature [K]", config::Positive());
    v.Field("exposed_fraction", exposed_fraction, "exposed share of the particle surface",
            config::InRange(0.0, 1.0));
  }
};

struct Radiation : EffectDefaults {
  static constexpr const char* kName = "radiation";
  using Config = RadiationEffect;
  struct Slot {
    RadiationEffect radiation;
  };
  static Config& Of(Slot& s) { return s.radiation; }
  static const Config& Of(const Slot& s) { return s.radiation; }

  // Emissivity is at most 1, so linearised radiation is at most 4σT³ = 5.7 W/m²K; the search runs
  // past 1 so that a fit needing more than a black body says so (with its interval) instead of
  // sticking to the bound. It has the shape of fixed-h convection; the ranges tell them apart.
  static std::vector<EffectParameter> Parameters() { return {{"emissivity", "", 0.0, 3.0, 0.4, false, 0.02, 1.0}}; }

  static constexpr bool kLoss = true;
  static constexpr const char* kBalanceKey = "particles_radiated_J";
  static constexpr std::array<const char*, 1> kWeightNames = {"surface_area_m2"};
  struct Weighting {
    explicit Weighting(const ThermalGeometry&) {}
    std::array<double, 1> operator()(const ParticleExposure& x) const {
      return {4.0 * std::numbers::pi * x.radius_m * x.radius_m};
    }
  };
  static std::array<double, 1> Coefficients(const Config& r) {
    if (!r.enabled) return {0.0};
    const double ts = r.surroundings_K;
    return {4.0 * r.emissivity * kStefanBoltzmann_W_m2K4 * ts * ts * ts * r.exposed_fraction};
  }
  static double Reservoir_K(const Config& r) { return r.surroundings_K; }

  // The particles' surface is the one the camera reads: the emissivity its conversion used for
  // the bed is the prior of this parameter (same surface, same job).
  static constexpr const char* kCameraEmissivityParameter = "emissivity";
  static std::vector<std::string> RegressionTerms() { return {"loss"}; }
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_EFFECTS_RADIATION_H_
