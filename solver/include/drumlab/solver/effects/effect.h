// What a heat-transfer effect of the gap diagnosis is made of (docs/effects.md). Every effect is
// one header in this folder, registered by one line in registry.h; the config, the particle
// network, the lumped model, the heat balance and the diagnosis take everything they need about
// an effect from its header, through the hooks below.
//
// An effect E has
//   kName, Config (its [effects.<kName>] section, with Visit: keys, units, validation),
//   Slot (a struct holding `Config <kName>`, so EffectsConfig has a member of that name) and
//   Of(slot) (that member);
//   Parameters(): what the diagnosis fits (search and plausible ranges), empty when nothing;
// and overrides of the EffectDefaults hooks it needs:
//   a loss from every particle to a reservoir (kLoss): kBalanceKey, kWeightNames, a Weighting
//     (the particle's weights for one exposure, resolved once per geometry), Coefficients(config)
//     (W/K per unit weight) and Reservoir_K(config). The particle's conductance is
//     sum_f Coefficients_f * Weights_f; both models use it: the network per particle and step,
//     the lumped model on the window-mean exposure summed over the bed (the weights are linear in
//     the exposure, so that sum is the window mean of the network's bed conductance);
//   the walls as a heat capacity (kWallNode, WallNode(config));
//   a drift of every ambient temperature (DriftRate_K_s(config));
//   a gain on the measured rise (MeasurementGain(config));
// and what the gap diagnosis needs to know about it without naming it (docs/effects.md):
//   RegressionTerms(): the terms of the diagnosis' sparse regression its loss looks like
//     ("loss": −∫ΔT dt per particle, "speed_loss": the same × √rpm, "drift": t, "wall": ∫∫ΔT,
//     "scale": the model rise itself);
//   DiagnosisNote(): what a user should know when reading its fit (empty: nothing);
//   kAirExchange (its loss goes to the room air: gone when the mesh front is covered),
//   kCameraReading (it acts on the camera's reading, not on the bed: a thermocouple does not see
//     it), kCameraEmissivityParameter (its parameter that is the bed surface's emissivity, which
//     the camera conversion of the same job states: the diagnosis takes it as the prior).
#ifndef DRUMLAB_SOLVER_EFFECTS_EFFECT_H_
#define DRUMLAB_SOLVER_EFFECTS_EFFECT_H_

#include <span>
#include <string>
#include <vector>

#include "drumlab/core/config.h"
#include "drumlab/solver/thermal_frame.h"

namespace drumlab::solver {

// One parameter the diagnosis fits: the bounds of its search, its start, and the physically
// plausible range (docs/diagnosis.md §candidates). Log-scaled parameters are searched linearly in ln v.
struct EffectParameter {
  std::string key;   // field of the effect's section, e.g. "h_W_m2K"
  std::string form;  // the value of the effect's `model` key this parameter belongs to ("" = none)
  double lower, upper, start;
  bool log_scale;
  double plausible_lo, plausible_hi;
};

// What a particle's losses depend on, over one thermal step (network) or as a window mean
// (lumped). Every loss is linear in sqrt_speed and wall_contact.
struct ParticleExposure {
  double radius_m = 0.0;
  double sqrt_speed = 0.0;               // mean of sqrt(|v|) [m^0.5 s^-0.5]; 0 when unknown
  std::span<const double> wall_contact;  // per wall of the geometry: share of the time in contact [-]
};

// The walls as one lumped heat capacity with a conductance to the room (instead of a fixed
// temperature).
struct WallNodeParams {
  bool enabled = false;
  double heat_capacity_J_K = 0.0;
  double loss_W_K = 0.0;
};

// The hooks an effect does not have.
struct EffectDefaults {
  static constexpr bool kLoss = false;
  static constexpr bool kWallNode = false;
  // In the diagnosis' default candidate list (DefaultCandidateEffects()).
  static constexpr bool kDefaultCandidate = true;
  // Multiplies the rise exactly as λ does: reported as indistinguishable, never paired.
  static constexpr bool kScalesLikeLambda = false;
  template <class C>
  static double DriftRate_K_s(const C&) { return 0.0; }
  template <class C>
  static double MeasurementGain(const C&) { return 1.0; }
  template <class C>
  static bool NeedsSpeed(const C&) { return false; }
  static constexpr bool kAirExchange = false;
  static constexpr bool kCameraReading = false;
  static constexpr const char* kCameraEmissivityParameter = nullptr;
  static std::vector<std::string> RegressionTerms() { return {}; }
  static std::string DiagnosisNote() { return {}; }
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_EFFECTS_EFFECT_H_
