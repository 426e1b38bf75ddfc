// The effect registry by name (drumlab/solver/effects.h).
#include <string_view>
#include <type_traits>

#include "drumlab/core/errors.h"
#include "drumlab/solver/effects.h"
#include "effects/losses.h"

namespace drumlab::solver {

namespace {

std::string KnownEffects() {
  std::string known;
  for (const std::string& n : EffectNames()) known += (known.empty() ? "" : ", ") + n;
  return known;
}

// Assigns `value` to the double field `key` of an effect's section (through its Visit).
struct DoubleSetter {
  std::string_view key;
  double value;
  bool found = false;
  template <class T, class... Checks>
  void Field(std::string_view name, T& field, std::string_view, Checks&&...) {
    if constexpr (std::is_same_v<T, double>) {
      if (name == key) field = value, found = true;
    }
  }
};

// Sets the effect's `model` key to a form.
struct FormSetter {
  std::string_view form;
  template <class T, class... Checks>
  void Field(std::string_view name, T& field, std::string_view, Checks&&...) {
    if constexpr (std::is_same_v<T, std::string>) {
      if (name == "model") field = std::string(form);
    }
  }
};

// Calls f.template operator()<E>() for the effect named `name`; false when none is.
template <class F>
bool WithEffect(std::string_view name, F&& f) {
  bool found = false;
  Effects::ForEach([&]<class E>() {
    if (!found && name == E::kName) {
      found = true;
      f.template operator()<E>();
    }
  });
  return found;
}

}  // namespace

std::vector<std::string> EffectNames() {
  std::vector<std::string> names;
  Effects::ForEach([&]<class E>() { names.emplace_back(E::kName); });
  return names;
}

std::vector<std::string> DefaultCandidateEffects() {
  std::vector<std::string> names;
  Effects::ForEach([&]<class E>() {
    if (E::kDefaultCandidate && !E::Parameters().empty()) names.emplace_back(E::kName);
  });
  return names;
}

std::vector<EffectParameter> EffectParameters(const std::string& effect) {
  std::vector<EffectParameter> out;
  if (!WithEffect(effect, [&]<class E>() { out = E::Parameters(); }))
    throw UsageError("unknown effect `" + effect + "` (known: " + KnownEffects() + ")");
  return out;
}

bool EffectScalesLikeLambda(const std::string& effect) {
  bool scales = false;
  WithEffect(effect, [&]<class E>() { scales = E::kScalesLikeLambda; });
  return scales;
}

void SetEffectParameter(EffectsConfig& effects, const std::string& key, double value) {
  const std::size_t dot = key.find('.');
  const std::string effect = key.substr(0, dot == std::string::npos ? key.size() : dot);
  const std::string field = dot == std::string::npos ? std::string() : key.substr(dot + 1);
  bool set = false;
  WithEffect(effect, [&]<class E>() {
    for (const EffectParameter& p : E::Parameters()) {
      if (p.key != field) continue;
      typename E::Config& c = E::Of(effects);
      c.enabled = true;
      if (!p.form.empty()) {
        FormSetter form{p.form};
        c.Visit(form);
      }
      DoubleSetter setter{p.key, value};
      c.Visit(setter);
      set = setter.found;
    }
  });
  if (!set) throw UsageError("unknown effect parameter `" + key + "`");
}

std::vector<std::string> EffectLossKeys() {
  std::vector<std::string> keys;
  Effects::ForEach([&]<class E>() {
    if constexpr (E::kLoss) keys.emplace_back(E::kBalanceKey);
  });
  return keys;
}

std::vector<std::string> EffectLossWeightNames() {
  std::vector<std::string> names;
  Effects::ForEach([&]<class E>() {
    if constexpr (E::kLoss)
      for (const char* w : E::kWeightNames) names.push_back(std::string(E::kName) + "." + w);
  });
  return names;
}

WallNodeParams WallNodeOf(const EffectsConfig& effects) {
  WallNodeParams node;
  Effects::ForEach([&]<class E>() {
    if constexpr (E::kWallNode) {
      if (!node.enabled) node = E::WallNode(E::Of(effects));
    }
  });
  return node;
}

double AmbientDriftRate_K_s(const EffectsConfig& effects) {
  double rate = 0.0;
  Effects::ForEach([&]<class E>() { rate += E::DriftRate_K_s(E::Of(effects)); });
  return rate;
}

double MeasurementGain(const EffectsConfig& effects) {
  double gain = 1.0;
  Effects::ForEach([&]<class E>() { gain *= E::MeasurementGain(E::Of(effects)); });
  return gain;
}

}  // namespace drumlab::solver
