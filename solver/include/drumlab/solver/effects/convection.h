// Convection from the exposed particle surface to the air in the drum, with a fixed h or with h
// from each particle's speed (Ranz & Marshall 1952, Nu = 2 + 0.6 Re^(1/2) Pr^(1/3)).
#ifndef DRUMLAB_SOLVER_EFFECTS_CONVECTION_H_
#define DRUMLAB_SOLVER_EFFECTS_CONVECTION_H_

#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "drumlab/solver/effects/effect.h"

namespace drumlab::solver {

struct ConvectionEffect {
  bool enabled = false;
  std::string model = "fixed";  // "fixed" h, or "ranz_marshall" on each particle's speed
  double h_W_m2K = 10.0;
  double air_temperature_K = 293.15;
  double exposed_fraction = 0.5;  // share of a particle's surface exposed to air
  // Air at 20 C (engineeringtoolbox), for Ranz-Marshall Nu = 2 + 0.6 Re^0.5 Pr^(1/3).
  double air_conductivity_W_mK = 0.0257;
  double air_kinematic_viscosity_m2_s = 15.11e-6;
  double air_prandtl = 0.713;
  template <class V>
  void Visit(V& v) {
    v.Field("enabled", enabled, "loss to air from the exposed particle surface");
    v.Field("model", model, "heat transfer coefficient model", config::OneOf({"fixed", "ranz_marshall"}));
    v.Field("h_W_m2K", h_W_m2K, "fixed heat transfer coefficient [W/(m2 K)]", config::NonNegative());
    v.Field("air_temperature_K", air_temperature_K, "air temperature [K]", config::Positive());
    v.Field("exposed_fraction", exposed_fraction, "exposed share of the particle surface",
            config::InRange(0.0, 1.0));
    v.Field("air_conductivity_W_mK", air_conductivity_W_mK, "air conductivity (Ranz-Marshall) [W/(m K)]",
            config::Positive());
    v.Field("air_kinematic_viscosity_m2_s", air_kinematic_viscosity_m2_s,
            "air kinematic viscosity (Ranz-Marshall) [m2/s]", config::Positive());
    v.Field("air_prandtl", air_prandtl, "air Prandtl number (Ranz-Marshall) [-]", config::Positive());
  }
};

struct Convection : EffectDefaults {
  static constexpr const char* kName = "convection";
  using Config = ConvectionEffect;
  struct Slot {
    ConvectionEffect convection;
  };
  static Config& Of(Slot& s) { return s.convection; }
  static const Config& Of(const Slot& s) { return s.convection; }

  // Both forms are fitted (the diagnosis keeps the better one). h of a 6.35 mm sphere is never
  // below the conduction limit Nu = 2, h = 2 k_air / d = 8.1 W/m²K (7 leaves margin; forced flow
  // reaches ~50). The Ranz-Marshall form's free number is the exposed share, searched past 1 for
  // the same reason as the emissivity (a fit that needs more says so).
  static std::vector<EffectParameter> Parameters() {
    return {{"h_W_m2K", "fixed", 0.1, 150.0, 10.0, true, 7.0, 100.0},
            {"exposed_fraction", "ranz_marshall", 1e-3, 3.0, 0.3, true, 0.02, 1.0}};
  }

  static constexpr bool kLoss = true;
  static constexpr const char* kBalanceKey = "particles_to_air_J";
  // A = 4 pi r^2; Ranz-Marshall: A/d and A sqrt(|v|)/sqrt(d).
  static constexpr std::array<const char*, 3> kWeightNames = {"surface_area_m2", "ranz_marshall_s1_m",
                                                              "ranz_marshall_s2"};
  struct Weighting {
    explicit Weighting(const ThermalGeometry&) {}
    std::array<double, 3> operator()(const ParticleExposure& x) const {
      const double r = x.radius_m, d = 2.0 * r;
      const double area = 4.0 * std::numbers::pi * r * r;
      return {area, area / d, area / std::sqrt(d) * x.sqrt_speed};
    }
  };
  // h A f with h fixed, or h = k/d (2 + 0.6 sqrt(d |v| / nu) Pr^(1/3)) (Ranz & Marshall 1952).
  static std::array<double, 3> Coefficients(const Config& c) {
    if (!c.enabled) return {0.0, 0.0, 0.0};
    if (c.model == "ranz_marshall") {
      const double fk = c.exposed_fraction * c.air_conductivity_W_mK;
      return {0.0, 2.0 * fk, fk * 0.6 * std::cbrt(c.air_prandtl) / std::sqrt(c.air_kinematic_viscosity_m2_s)};
    }
    return {c.h_W_m2K * c.exposed_fraction, 0.0, 0.0};
  }
  static double Reservoir_K(const Config& c) { return c.air_temperature_K; }
  static bool NeedsSpeed(const Config& c) { return c.enabled && c.model == "ranz_marshall"; }

  // The loss goes to the room's air: a covered mesh front (no air exchange) lets the enclosed
  // air, a few J/K against the bed's hundreds, follow the bed, and the loss stops.
  static constexpr bool kAirExchange = true;
  static std::vector<std::string> RegressionTerms() { return {"loss", "speed_loss"}; }
  static std::string DiagnosisNote() {
    return "convection is fitted with a fixed h and with the Ranz-Marshall h of each particle's speed, and the "
           "better form is kept (convection_model). Fixed-h convection and linearised radiation are both losses "
           "proportional to T - T_ambient over the exposed surface: their curves differ only through the "
           "magnitude, so the data alone cannot tell them apart; the verdict names both unless physics (the "
           "plausible ranges, the camera's emissivity) rules one out. The Ranz-Marshall loss grows with the drum "
           "speed, so the rpm series separates it from radiation; a covered mesh front (no air exchange) stops "
           "convection and leaves radiation";
  }
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_EFFECTS_CONVECTION_H_
