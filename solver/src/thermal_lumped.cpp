// Lumped mode: the bed as one heat capacity, solved exactly as an affine linear ODE through the
// matrix exponential of the augmented system z = [T, Tw, t, 1 (, cumulative heats)].
#include <algorithm>
#include <cmath>
#include <numbers>

#include "drumlab/core/errors.h"
#include "drumlab/solver/thermal.h"

namespace drumlab::solver {

namespace {

// Small dense matrices, row-major; n <= 10.
using Matrix = std::vector<double>;

Matrix Multiply(const Matrix& a, const Matrix& b, int n) {
  Matrix c(static_cast<std::size_t>(n) * n, 0.0);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < n; ++k) {
      const double aik = a[i * n + k];
      if (aik == 0.0) continue;
      for (int j = 0; j < n; ++j) c[i * n + j] += aik * b[k * n + j];
    }
  }
  return c;
}

// exp(A h) by scaling and squaring with a degree-18 Taylor series (||A h||/2^s <= 0.25: the
// truncation error is below 1e-25 relative, far under round-off).
Matrix Expm(const Matrix& a, double h, int n) {
  double norm = 0.0;  // infinity norm
  for (int i = 0; i < n; ++i) {
    double row = 0.0;
    for (int j = 0; j < n; ++j) row += std::abs(a[i * n + j] * h);
    norm = std::max(norm, row);
  }
  int s = 0;
  if (norm > 0.25) s = static_cast<int>(std::ceil(std::log2(norm / 0.25)));
  const double scale = h / std::ldexp(1.0, s);
  Matrix x(a.size());
  for (std::size_t k = 0; k < a.size(); ++k) x[k] = a[k] * scale;
  Matrix result(a.size(), 0.0), term(a.size(), 0.0);
  for (int i = 0; i < n; ++i) result[i * n + i] = term[i * n + i] = 1.0;
  for (int k = 1; k <= 18; ++k) {
    term = Multiply(term, x, n);
    for (double& t : term) t /= k;
    for (std::size_t q = 0; q < result.size(); ++q) result[q] += term[q];
  }
  for (int q = 0; q < s; ++q) result = Multiply(result, result, n);
  return result;
}

struct LumpedParams {
  double c, p, pw, g, gc, gr, gwa, cw, drift, aw, aa, as;
  bool heating;
};

LumpedParams Params(const LumpedModel& model, const ThermalConfig& thermal,
                    const EffectsConfig& effects, double lambda, bool ambient_terms) {
  LumpedParams q{};
  q.c = model.heat_capacity_J_K;
  if (!(q.c > 0.0)) throw UsageError("lumped model: heat capacity must be positive");
  q.p = lambda * model.absorbed_power_W;
  q.pw = lambda * model.wall_share_power_W;
  q.g = thermal.adiabatic_walls ? 0.0 : model.wall_conductance_W_K;
  q.gc = model.ConvectionConductance(effects.convection);
  q.gr = model.RadiationConductance(effects.radiation);
  q.heating = effects.wall_heating.enabled;
  q.gwa = effects.wall_heating.loss_W_K;
  q.cw = effects.wall_heating.heat_capacity_J_K;
  if (ambient_terms) {
    const double t0 = thermal.initial_temperature_K;
    q.drift = effects.ambient_drift.enabled ? effects.ambient_drift.K_per_h / 3600.0 : 0.0;
    q.aw = thermal.wall_temperature_K - t0;
    q.aa = effects.convection.air_temperature_K - t0;
    q.as = effects.radiation.surroundings_K - t0;
  }
  return q;
}

// States: 0 T, 1 Tw, 2 t, 3 one; with balance: 4 E_gen, 5 E_genw, 6 E_walls, 7 E_air, 8 E_rad,
// 9 E_room.
Matrix Generator(const LumpedParams& q, int n) {
  Matrix m(static_cast<std::size_t>(n) * n, 0.0);
  auto at = [&](int r, int c) -> double& { return m[r * n + c]; };
  at(0, 0) = -(q.g + q.gc + q.gr) / q.c;
  at(0, 1) = q.g / q.c;
  at(0, 2) = (q.gc + q.gr) * q.drift / q.c;
  at(0, 3) = (q.p + q.gc * q.aa + q.gr * q.as) / q.c;
  if (q.heating) {
    at(1, 0) = q.g / q.cw;
    at(1, 1) = -(q.g + q.gwa) / q.cw;
    at(1, 2) = q.gwa * q.drift / q.cw;
    at(1, 3) = (q.pw + q.gwa * q.aw) / q.cw;
  } else {
    at(1, 3) = q.drift;
  }
  at(2, 3) = 1.0;
  if (n > 4) {
    at(4, 3) = q.p;
    at(5, 3) = q.heating ? q.pw : 0.0;
    at(6, 0) = q.g;  // G (T - Tw)
    at(6, 1) = -q.g;
    at(7, 0) = q.gc;  // Gc (T - aa - drift t)
    at(7, 2) = -q.gc * q.drift;
    at(7, 3) = -q.gc * q.aa;
    at(8, 0) = q.gr;
    at(8, 2) = -q.gr * q.drift;
    at(8, 3) = -q.gr * q.as;
    if (q.heating) {
      at(9, 1) = q.gwa;  // Gwa (Tw - aw - drift t)
      at(9, 2) = -q.gwa * q.drift;
      at(9, 3) = -q.gwa * q.aw;
    }
  }
  return m;
}

// Propagates z0 to each time; returns the states.
std::vector<std::vector<double>> Propagate(const Matrix& gen, int n, std::vector<double> z,
                                           std::span<const double> times_s) {
  std::vector<std::vector<double>> out;
  out.reserve(times_s.size());
  double t_prev = 0.0, h_prev = -1.0;
  Matrix e;
  for (double t : times_s) {
    if (t < t_prev - 1e-12) throw UsageError("lumped model: output times must be ascending and >= 0");
    const double h = t - t_prev;
    if (h > 0.0) {
      if (std::abs(h - h_prev) > 1e-12 * std::max(1.0, h)) {
        e = Expm(gen, h, n);
        h_prev = h;
      }
      std::vector<double> next(n, 0.0);
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) next[i] += e[i * n + j] * z[j];
      }
      z = std::move(next);
    }
    out.push_back(z);
    t_prev = t;
  }
  return out;
}

}  // namespace

double LumpedModel::ConvectionConductance(const ConvectionEffect& c) const {
  if (!c.enabled) return 0.0;
  if (c.model == "ranz_marshall") {
    // sum_i h_i A_i with h_i = k/d_i (2 + 0.6 sqrt(d_i |v_i| / nu) Pr^(1/3)) (Ranz-Marshall).
    return c.exposed_fraction * c.air_conductivity_W_mK *
           (2.0 * ranz_marshall_s1_m +
            0.6 * std::cbrt(c.air_prandtl) / std::sqrt(c.air_kinematic_viscosity_m2_s) * ranz_marshall_s2);
  }
  return c.h_W_m2K * c.exposed_fraction * surface_area_m2;
}

double LumpedModel::RadiationConductance(const RadiationEffect& r) const {
  if (!r.enabled) return 0.0;
  const double ts = r.surroundings_K;
  return 4.0 * r.emissivity * kStefanBoltzmann_W_m2K4 * ts * ts * ts * r.exposed_fraction * surface_area_m2;
}

LumpedModel LumpedModelFromWindow(const ThermalWindow& window, const ThermalConfig& thermal) {
  const ReplayModel replay = BuildReplayModel(window, thermal);
  const ThermalGeometry& g = window.geometry;
  LumpedModel m;
  const std::size_t n = window.particles();
  for (std::size_t i = 0; i < n; ++i) {
    m.heat_capacity_J_K += g.mass_kg[i] * g.materials[g.material[i]].heat_capacity_J_kgK;
    const double r = g.radius_m[i];
    m.surface_area_m2 += 4.0 * std::numbers::pi * r * r;
  }
  const double length = window.length_s();
  if (!(length > 0.0)) throw UsageError("lumped model: the thermal window covers no time");
  std::vector<double> mean_sqrt(n, 0.0);
  for (std::size_t b = 0; b < window.blocks.size(); ++b) {
    const ThermalWindow::Block& block = window.blocks[b];
    const double w = block.covered_s / length;
    for (double a : replay.absorbed_J[b]) m.absorbed_power_W += a / length;
    m.wall_share_power_W += replay.wall_share_J[b] / length;
    const ThermalLinks& links = replay.links[b];
    for (std::size_t k = 0; k < links.size(); ++k) {
      if (links.j[k] < 0) {
        m.wall_conductance_W_K += w * links.conductance_W_K[k];
      } else {
        m.particle_conductance_W_K += w * links.conductance_W_K[k];
      }
    }
    for (std::size_t i = 0; i < n && i < block.mean_sqrt_speed.size(); ++i) mean_sqrt[i] += w * block.mean_sqrt_speed[i];
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double d = 2.0 * g.radius_m[i];
    const double area = std::numbers::pi * d * d;
    m.ranz_marshall_s1_m += area / d;
    m.ranz_marshall_s2 += area / std::sqrt(d) * mean_sqrt[i];
  }
  return m;
}

ThermalCurve LumpedCurve(const LumpedModel& model, const ThermalConfig& thermal,
                         const EffectsConfig& effects, std::span<const double> times_s) {
  constexpr int n = 10;
  ThermalCurve curve;
  curve.mode = "lumped";
  curve.initial_temperature_K = thermal.initial_temperature_K;
  curve.camera_gain = effects.camera_gain.enabled ? effects.camera_gain.factor : 1.0;
  curve.total_heat_capacity_J_K = model.heat_capacity_J_K;
  const LumpedParams qa = Params(model, thermal, effects, 0.0, true);
  const LumpedParams qs = Params(model, thermal, effects, 1.0, false);
  std::vector<double> za(n, 0.0), zs(n, 0.0);
  za[1] = qa.aw;
  za[3] = zs[3] = 1.0;
  const auto sa = Propagate(Generator(qa, n), n, za, times_s);
  const auto ss = Propagate(Generator(qs, n), n, zs, times_s);
  for (std::size_t k = 0; k < times_s.size(); ++k) {
    curve.time_s.push_back(times_s[k]);
    curve.mean_rise_ambient_K.push_back(sa[k][0]);
    curve.mean_rise_source_K.push_back(ss[k][0]);
    curve.variance_ambient_K2.push_back(0.0);
    curve.variance_source_K2.push_back(0.0);
    curve.covariance_K2.push_back(0.0);
    curve.wall_rise_ambient_K.push_back(sa[k][1]);
    curve.wall_rise_source_K.push_back(ss[k][1]);
  }
  auto balance = [&](const std::vector<double>& z0, const std::vector<double>& z, HeatBalance& b) {
    b.wall_node = effects.wall_heating.enabled;
    b.generated_absorbed_J = z[4];
    b.generated_wall_J = z[5];
    b.particles_to_walls_J = z[6];
    b.particles_to_air_J = z[7];
    b.particles_radiated_J = z[8];
    b.walls_to_room_J = z[9];
    b.particle_energy_change_J = model.heat_capacity_J_K * (z[0] - z0[0]);
    b.wall_energy_change_J = b.wall_node ? effects.wall_heating.heat_capacity_J_K * (z[1] - z0[1]) : 0.0;
  };
  if (!times_s.empty()) {
    balance(za, sa.back(), curve.ambient);
    balance(zs, ss.back(), curve.source);
  }
  curve.thermal_steps = static_cast<int>(times_s.size());
  return curve;
}

std::vector<double> LumpedMeasuredRise(const LumpedModel& model, const ThermalConfig& thermal,
                                       const EffectsConfig& effects, double lambda,
                                       std::span<const double> times_s) {
  constexpr int n = 4;
  // Both parts at once: the ambient terms plus lambda times the source.
  const LumpedParams q = Params(model, thermal, effects, lambda, true);
  std::vector<double> z(n, 0.0);
  z[1] = q.aw;
  z[3] = 1.0;
  const auto states = Propagate(Generator(q, n), n, z, times_s);
  const double gain = effects.camera_gain.enabled ? effects.camera_gain.factor : 1.0;
  std::vector<double> out(times_s.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = gain * states[k][0];
  return out;
}

}  // namespace drumlab::solver
