// The candidate effects (diagnosis notes, calibration notes §7): which parameters each one has,
// where they are searched and what is physically plausible, and how a value is set on the
// solver's EffectsConfig.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "drumlab/core/errors.h"
#include "internal.h"

namespace drumlab::diagnosis {

// Convection has two forms (Evaluate fits both): fixed h, or Ranz-Marshall (h from each
// particle's speed, Nu = 2 + 0.6 Re^½ Pr^⅓), whose free number is the exposed share of the
// surface; that share is searched past 1 for the same reason as the emissivity.
std::vector<ParamSpec> SpecsOf(const std::string& effect, const std::string& convection_model) {
  if (effect == "convection") {
    if (convection_model == "ranz_marshall") {
      return {{"convection.exposed_fraction", 1e-3, 3.0, 0.3, true, 0.02, 1.0}};
    }
    return {{"convection.h_W_m2K", 0.1, 150.0, 10.0, true, 7.0, 100.0}};
  }
  if (effect == "wall_heating") {
    return {{"wall_heating.heat_capacity_J_K", 100.0, 2e4, 1000.0, true, 100.0, 2e4},
            {"wall_heating.loss_W_K", 1e-3, 10.0, 0.5, true, 0.0, 10.0}};
  }
  // Linearised radiation is a conductance 4εσT³A; the search runs past ε = 1 so that a fit
  // needing more than a black body says so (with its interval) instead of sticking to the bound.
  if (effect == "radiation") return {{"radiation.emissivity", 0.0, 3.0, 0.4, false, 0.02, 1.0}};
  if (effect == "ambient_drift") return {{"ambient_drift.K_per_h", -6.0, 6.0, 0.0, false, -3.0, 3.0}};
  if (effect == "camera_gain") return {{"camera_gain.factor", 0.5, 2.0, 1.0, false, 0.8, 1.25}};
  throw UsageError("unknown candidate effect `" + effect + "`");
}

std::vector<std::string> Split(const std::string& effect) {
  std::vector<std::string> parts;
  std::stringstream ss(effect);
  std::string p;
  while (std::getline(ss, p, '+')) parts.push_back(p);
  return parts;
}

double FromUnit(const ParamSpec& s, double z) {
  z = std::clamp(z, 0.0, 1.0);
  if (s.log_scale) return s.lower * std::pow(s.upper / s.lower, z);
  return s.lower + z * (s.upper - s.lower);
}

// dv/dz of FromUnit: the Jacobian is taken in the search coordinate z, then mapped to v.
double UnitScale(const ParamSpec& s, double v) {
  return s.log_scale ? v * std::log(s.upper / s.lower) : s.upper - s.lower;
}

double ToUnit(const ParamSpec& s, double v) {
  if (s.log_scale) return std::log(v / s.lower) / std::log(s.upper / s.lower);
  return (v - s.lower) / (s.upper - s.lower);
}

const std::vector<std::string>& CandidateEffects() {
  static const std::vector<std::string> c = {"convection", "wall_heating", "radiation", "camera_gain",
                                             "ambient_drift"};
  return c;
}

void SetEffectParameter(solver::EffectsConfig& fx, const std::string& key, double value) {
  if (key == "convection.h_W_m2K") {
    fx.convection.enabled = true;
    fx.convection.model = "fixed";
    fx.convection.h_W_m2K = value;
  } else if (key == "convection.exposed_fraction") {
    fx.convection.enabled = true;
    fx.convection.model = "ranz_marshall";
    fx.convection.exposed_fraction = value;
  } else if (key == "wall_heating.heat_capacity_J_K") {
    fx.wall_heating.enabled = true;
    fx.wall_heating.heat_capacity_J_K = value;
  } else if (key == "wall_heating.loss_W_K") {
    fx.wall_heating.enabled = true;
    fx.wall_heating.loss_W_K = value;
  } else if (key == "radiation.emissivity") {
    fx.radiation.enabled = true;
    fx.radiation.emissivity = value;
  } else if (key == "ambient_drift.K_per_h") {
    fx.ambient_drift.enabled = true;
    fx.ambient_drift.K_per_h = value;
  } else if (key == "camera_gain.factor") {
    fx.camera_gain.enabled = true;
    fx.camera_gain.factor = value;
  } else {
    throw UsageError("unknown effect parameter `" + key + "`");
  }
}

}  // namespace drumlab::diagnosis
