// The candidate effects (diagnosis notes, calibration notes §7) as the diagnosis uses them: the
// parameters of each, where they are searched and what is physically plausible, all taken from
// the solver's effect registry.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "drumlab/core/errors.h"
#include "drumlab/solver/effects.h"
#include "internal.h"

namespace drumlab::diagnosis {

// The parameters, their ranges and forms come from each effect's file (solver's effect registry,
// drumlab/solver/effects/); a form is the value of the effect's `model` key (convection: fixed h,
// or Ranz-Marshall h from each particle's speed).
std::vector<ParamSpec> SpecsOf(const std::string& effect, const std::string& form) {
  std::vector<ParamSpec> specs;
  for (const solver::EffectParameter& p : solver::EffectParameters(effect)) {
    if (!p.form.empty() && p.form != form) continue;
    specs.push_back({effect + "." + p.key, p.lower, p.upper, p.start, p.log_scale, p.plausible_lo, p.plausible_hi, 0.0, 0.0});
  }
  return specs;
}

void ApplyPriors(const std::vector<ParameterPrior>& priors, std::vector<ParamSpec>* specs) {
  for (ParamSpec& s : *specs) {
    for (const ParameterPrior& p : priors) {
      if (p.key != s.key) continue;
      if (!(p.std > 0.0)) throw UsageError("diagnosis: the prior of " + p.key + " needs a std > 0");
      s.prior_value = p.value;
      s.prior_std = p.std;
    }
  }
}

std::vector<ParameterPrior> CameraEmissivityPriors(double emissivity, double std, const std::string& source) {
  std::vector<ParameterPrior> priors;
  solver::Effects::ForEach([&]<class E>() {
    if constexpr (E::kCameraEmissivityParameter != nullptr)
      priors.push_back({std::string(E::kName) + "." + E::kCameraEmissivityParameter, emissivity, std, source});
  });
  return priors;
}

std::vector<std::string> FormsOf(const std::string& effect) {
  std::vector<std::string> forms;
  for (const solver::EffectParameter& p : solver::EffectParameters(effect)) {
    if (!p.form.empty() && std::find(forms.begin(), forms.end(), p.form) == forms.end()) forms.push_back(p.form);
  }
  if (forms.empty()) forms.push_back("");
  return forms;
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
  static const std::vector<std::string> c = solver::DefaultCandidateEffects();
  return c;
}

}  // namespace drumlab::diagnosis
