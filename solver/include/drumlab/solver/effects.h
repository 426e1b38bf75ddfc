// The registered heat-transfer effects (drumlab/solver/effects/registry.h) by name: what the
// config, the diagnosis and the heat balance ask of them without naming one.
#ifndef DRUMLAB_SOLVER_EFFECTS_H_
#define DRUMLAB_SOLVER_EFFECTS_H_

#include <string>
#include <vector>

#include "drumlab/solver/config.h"

namespace drumlab::solver {

// Every registered effect, in registry order.
std::vector<std::string> EffectNames();
// The diagnosis' default candidates: the effects with parameters that are not left out of the
// default list (kDefaultCandidate).
std::vector<std::string> DefaultCandidateEffects();
// The parameters the diagnosis fits for `effect`; throws UsageError naming the known effects.
std::vector<EffectParameter> EffectParameters(const std::string& effect);
// Whether `effect` multiplies the rise exactly as λ does (camera gain).
bool EffectScalesLikeLambda(const std::string& effect);
// Sets effects.<key> ("convection.h_W_m2K", ...) and enables the effect; a parameter that belongs
// to a form (EffectParameter::form) also sets the effect's `model` key to it. Throws UsageError
// for a key that is no effect's parameter.
void SetEffectParameter(EffectsConfig& effects, const std::string& key, double value);
// The heat-balance key of every loss effect, in registry order (HeatBalance::losses_J).
std::vector<std::string> EffectLossKeys();
// The names of the lumped model's loss weights, "<effect>.<weight>", in LumpedModel order.
std::vector<std::string> EffectLossWeightNames();
// The walls as a node (wall heating), the drift of every ambient temperature and the camera's
// gain on the rise, from whichever effects provide them.
WallNodeParams WallNodeOf(const EffectsConfig& effects);
double AmbientDriftRate_K_s(const EffectsConfig& effects);
double MeasurementGain(const EffectsConfig& effects);

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_EFFECTS_H_
