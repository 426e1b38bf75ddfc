// Twin experiments for the calibration tests: curves and observables made by the analytic
// stand-in (standin.h) at known parameters, and stand-ins whose windows are noisy like a DEM
// window's (observables and heat source).
#ifndef DRUMLAB_TESTS_CALIBRATION_TWIN_H_
#define DRUMLAB_TESTS_CALIBRATION_TWIN_H_

#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "drumlab/calibration/calibrate.h"
#include "standin.h"

namespace drumlab::calibration::testing {

// Twin experiment: curves and angles of repose made by the stand-in at known parameters.
struct Twin {
  double mu_k = 0.42, e = 0.72, lambda = 0.25;
  std::vector<ConditionData> data;
};

inline Twin MakeTwin(bool observables, std::uint64_t seed = 5) {
  Twin twin;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  MechanicalParameters truth;
  truth.values["contact.particle_particle.dynamic_friction"] = twin.mu_k;
  truth.values["contact.particle_particle.restitution"] = twin.e;
  for (auto [rpm, n] : {std::pair{15.0, 800}, std::pair{55.0, 800}}) {
    Condition c{ConditionName(rpm, n), rpm, n, PaperTimes()};
    const auto mech = Mechanics(truth, c);
    ExperimentCurve curve = SynthCurve(mech, {}, twin.lambda, c, rng);
    ConditionData d;
    d.condition = c;
    d.rise_K = curve.temperature_rise_K;
    for (double s : curve.std_K) d.sigma_K.push_back(std::hypot(s / std::sqrt(5.0), 0.02));
    if (observables) {
      d.observables.push_back(Observable{"dynamic_angle_deg", mech.angle_deg + 0.3 * normal(rng), 0.3});
      d.observables.push_back(Observable{"fraction_in_flight", mech.flight_fraction + 0.004 * normal(rng), 0.004});
    }
    d.curve = curve;
    twin.data.push_back(d);
  }
  return twin;
}

inline Problem MakeTwinProblem(const Twin& twin, ForwardModel* model) {
  Problem p;
  p.data = twin.data;
  p.parameters = {FittedParameter{"dynamic_friction", {"contact.particle_particle.dynamic_friction"}, 0.1, 0.9, 0.5},
                  FittedParameter{"restitution", {"contact.particle_particle.restitution"}, 0.2, 0.95, 0.5}};
  p.model = model;
  p.fingerprint = 99;
  return p;
}

// The DEM's flow observables are one window's realisation: the stand-in's values plus noise fixed
// by (θ, condition) — every θ is a new realisation, as with a chaotic DEM — and the noise's std
// reported as DemMechanicsSource reports its batch-means error. `valley`: the angle of repose
// sees only the combination μ_k + e/2 and no fraction in flight is given, a nearly degenerate case.
class NoisyWindowModel : public ForwardModel {
 public:
  NoisyWindowModel(double angle_std_deg, double flight_std, bool valley)
      : angle_std_deg_(angle_std_deg), flight_std_(flight_std), valley_(valley) {}
  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& c,
                             const solver::EffectsConfig& effects) override {
    ConditionResponse r = standin_.Evaluate(theta, c, effects);
    if (valley_) {
      const double mu_k = Coefficient(theta, "dynamic_friction", 0.5);
      const double e = Coefficient(theta, "restitution", 0.6);
      r.observables["dynamic_angle_deg"] = 22.0 + 18.0 * (mu_k + 0.5 * e) + 0.05 * c.rpm;
    }
    std::mt19937_64 rng(theta.Hash() ^ static_cast<std::uint64_t>(c.rpm * 1000.0));
    std::normal_distribution<double> normal(0.0, 1.0);
    r.observables["dynamic_angle_deg"] += angle_std_deg_ * normal(rng);
    r.observables["fraction_in_flight"] += flight_std_ * normal(rng);
    r.observable_std = {{"dynamic_angle_deg", angle_std_deg_}, {"fraction_in_flight", flight_std_}};
    return r;
  }
  std::string Describe() const override { return "analytic stand-in with window noise"; }

 private:
  StandInModel standin_;
  double angle_std_deg_, flight_std_;
  bool valley_;
};

// Twin data from a model: the curves of the stand-in and the model's own (noisy) observables at
// the truth, plus measurement noise; measured std = measurement ⊕ the truth window's own error.
inline Twin MakeNoisyTwin(ForwardModel& model, bool flight, std::uint64_t seed) {
  Twin twin = MakeTwin(false, seed);
  std::mt19937_64 rng(seed + 1);
  std::normal_distribution<double> normal(0.0, 1.0);
  MechanicalParameters truth;
  truth.values["contact.particle_particle.dynamic_friction"] = twin.mu_k;
  truth.values["contact.particle_particle.restitution"] = twin.e;
  for (ConditionData& d : twin.data) {
    const ConditionResponse r = model.Evaluate(truth, d.condition, {});
    std::vector<std::pair<std::string, double>> measured = {{"dynamic_angle_deg", 0.3}};
    if (flight) measured.emplace_back("fraction_in_flight", 0.004);
    for (const auto& [name, error] : measured) {
      d.observables.push_back(Observable{name, r.observables.at(name) + error * normal(rng),
                                         std::hypot(error, r.observable_std.at(name))});
    }
  }
  return twin;
}

// Each (θ, condition) window scales the heat source by its own random factor of relative std
// `gain_std` (a DEM window's sampling error in the dissipated power), reported as the response's
// model_gain_variance, on top of NoisyWindowModel's noisy observables. `draw` separates the
// windows of independent experiments.
class NoisyHeatModel : public ForwardModel {
 public:
  NoisyHeatModel(double gain_std, std::uint64_t draw) : windows_(0.3, 0.004, false), gain_std_(gain_std), draw_(draw) {}
  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& c,
                             const solver::EffectsConfig& effects) override {
    ConditionResponse r = windows_.Evaluate(theta, c, effects);
    std::mt19937_64 rng(theta.Hash() ^ (draw_ * 0x9e3779b97f4a7c15ULL) ^ static_cast<std::uint64_t>(c.rpm * 7919.0));
    std::normal_distribution<double> normal(0.0, 1.0);
    const double g = 1.0 + gain_std_ * normal(rng);
    for (double& u : r.unit_K) u *= g;
    r.model_gain_variance = gain_std_ * gain_std_;
    return r;
  }
  bool HasSamplingError() const override { return true; }
  std::string Describe() const override { return "analytic stand-in with a noisy heat source"; }

 private:
  NoisyWindowModel windows_;
  double gain_std_;
  std::uint64_t draw_;
};

}  // namespace drumlab::calibration::testing

#endif  // DRUMLAB_TESTS_CALIBRATION_TWIN_H_
