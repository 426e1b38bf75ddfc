// Test-local stand-in for the drum: analytic mechanics (dissipated power and dynamic angle of
// repose as smooth functions of the contact coefficients, paper-scale magnitudes from the
// calibration notes §3.3) and a lumped bed/wall ODE integrated with RK4. Only for unit tests of
// the calibration machinery; the library itself uses the solver's thermal model.
#ifndef DRUMLAB_TESTS_CALIBRATION_STANDIN_H_
#define DRUMLAB_TESTS_CALIBRATION_STANDIN_H_

#include <atomic>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "drumlab/calibration/forward_model.h"
#include "drumlab/calibration/job.h"
#include "drumlab/core/curves.h"

namespace drumlab::calibration::testing {

inline double Coefficient(const MechanicalParameters& theta, const std::string& name, double fallback) {
  auto it = theta.values.find("contact.particle_particle." + name);
  return it == theta.values.end() ? fallback : it->second;
}

struct StandInMechanics {
  double heat_capacity_J_K, power_W, wall_conductance_W_K, area_m2, angle_deg, flight_fraction;
};

inline StandInMechanics Mechanics(const MechanicalParameters& theta, const Condition& c) {
  const double mu_k = Coefficient(theta, "dynamic_friction", 0.5);
  const double e = Coefficient(theta, "restitution", 0.6);
  const double mu_r = Coefficient(theta, "rolling_friction", 0.03);
  const double n = c.particles;
  const double d = 0.00635, m = 7750.0 * std::numbers::pi / 6.0 * d * d * d;
  StandInMechanics s;
  s.heat_capacity_J_K = n * m * 460.0;
  // Friction sets the angle of repose, restitution how much of the bed is airborne.
  s.angle_deg = 22.0 + 18.0 * mu_k + 30.0 * mu_r + 0.05 * c.rpm;
  s.flight_fraction = 0.01 + 0.15 * e * (c.rpm / 55.0) * (c.rpm / 55.0);
  const double r_cm = 0.112 - 4.75e-5 * n;  // 93 / 83 / 74 mm at 400 / 600 / 800 particles
  const double omega = c.rpm * 2.0 * std::numbers::pi / 60.0;
  // Quasi-static input M g r sin(beta) omega, scaled by how dissipative the contacts are.
  s.power_W = n * m * 9.81 * r_cm * std::sin(s.angle_deg * std::numbers::pi / 180.0) * omega *
              (1.0 + 0.6 * (1.0 - e)) * (1.0 + 0.4 * mu_k);
  s.wall_conductance_W_K = 0.25 * n / 600.0;  // every particle of the 2-layer bed touches a side wall
  s.area_m2 = n * std::numbers::pi * d * d;
  return s;
}

// Rise of the bed at `times` for λ, with the effects of solver/config.h (their stand-in forms).
inline std::vector<double> StandInRise(const StandInMechanics& s, const solver::EffectsConfig& fx, double lambda,
                                       const std::vector<double>& times) {
  const double t0 = 293.15;
  const double gc = fx.convection.enabled ? fx.convection.h_W_m2K * fx.convection.exposed_fraction * s.area_m2 : 0.0;
  const double gr = fx.radiation.enabled ? 4.0 * fx.radiation.emissivity * 5.670374419e-8 * std::pow(t0, 3) *
                                               fx.radiation.exposed_fraction * s.area_m2
                                         : 0.0;
  const double drift = fx.ambient_drift.enabled ? fx.ambient_drift.K_per_h / 3600.0 : 0.0;
  const bool heating = fx.wall_heating.enabled;
  const double cw = fx.wall_heating.heat_capacity_J_K, gwa = fx.wall_heating.loss_W_K;
  const double gain = fx.camera_gain.enabled ? fx.camera_gain.factor : 1.0;
  // State: bed rise T and wall rise W over T0.
  auto rhs = [&](double t, double T, double W, double* dT, double* dW) {
    const double room = drift * t;
    const double wall = heating ? W : room;
    *dT = (lambda * s.power_W - s.wall_conductance_W_K * (T - wall) - (gc + gr) * (T - room)) / s.heat_capacity_J_K;
    *dW = heating ? (s.wall_conductance_W_K * (T - W) - gwa * (W - room)) / cw : 0.0;
  };
  std::vector<double> out;
  double t = 0.0, T = 0.0, W = 0.0;
  for (double target : times) {
    while (t < target - 1e-12) {
      const double h = std::min(5.0, target - t);
      double k1T, k1W, k2T, k2W, k3T, k3W, k4T, k4W;
      rhs(t, T, W, &k1T, &k1W);
      rhs(t + h / 2, T + h / 2 * k1T, W + h / 2 * k1W, &k2T, &k2W);
      rhs(t + h / 2, T + h / 2 * k2T, W + h / 2 * k2W, &k3T, &k3W);
      rhs(t + h, T + h * k3T, W + h * k3W, &k4T, &k4W);
      T += h / 6 * (k1T + 2 * k2T + 2 * k3T + k4T);
      W += h / 6 * (k1W + 2 * k2W + 2 * k3W + k4W);
      t += h;
    }
    out.push_back(gain * T);
  }
  return out;
}

class StandInModel : public ForwardModel {
 public:
  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& c,
                             const solver::EffectsConfig& effects) override {
    ++calls;
    if (Coefficient(theta, "dynamic_friction", 0.5) > fail_above_mu_k) {
      throw std::runtime_error("blow-up: overlap > 5 % R (stand-in)");
    }
    const StandInMechanics s = Mechanics(theta, c);
    ConditionResponse r;
    r.time_s = c.time_s;
    r.offset_K = StandInRise(s, effects, 0.0, c.time_s);
    const std::vector<double> one = StandInRise(s, effects, 1.0, c.time_s);
    for (std::size_t k = 0; k < one.size(); ++k) r.unit_K.push_back(one[k] - r.offset_K[k]);
    r.dissipated_power_W = s.power_W;
    r.observables["dynamic_angle_deg"] = s.angle_deg;
    r.observables["fraction_in_flight"] = s.flight_fraction;
    return r;
  }
  std::string Describe() const override { return "analytic stand-in"; }
  std::atomic<int> calls{0};
  double fail_above_mu_k = 1e9;
};

// Synthetic measured curves: five repeats with a per-repeat gain spread and per-point noise.
inline ExperimentCurve SynthCurve(const StandInMechanics& s, const solver::EffectsConfig& fx, double lambda,
                                  const Condition& c, std::mt19937_64& rng, double spread = 0.03,
                                  double noise_K = 0.04) {
  ExperimentCurve curve;
  curve.condition = c.name;
  curve.rpm = c.rpm;
  curve.particles = c.particles;
  curve.time_s = c.time_s;
  const std::vector<double> truth = StandInRise(s, fx, lambda, c.time_s);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int r = 0; r < 5; ++r) {
    const double g = 1.0 + spread * normal(rng);
    std::vector<double> rep;
    for (std::size_t k = 0; k < truth.size(); ++k) {
      rep.push_back(k == 0 ? 0.0 : g * truth[k] + noise_K * normal(rng));
    }
    curve.repeats_K.push_back(rep);
  }
  curve.AggregateRepeats(1);
  return curve;
}

inline std::vector<double> PaperTimes() { return {0, 300, 600, 900, 1200, 1500, 1800}; }

}  // namespace drumlab::calibration::testing

#endif  // DRUMLAB_TESTS_CALIBRATION_STANDIN_H_
