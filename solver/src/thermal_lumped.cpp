// Lumped mode: the bed as one heat capacity, solved exactly as an affine linear ODE through the
// matrix exponential of the augmented system z = [T, Tw, t, 1 (, cumulative heats)].
#include <algorithm>
#include <cmath>
#include <numbers>

#include "drumlab/core/errors.h"
#include "drumlab/solver/thermal.h"
#include "effects/losses.h"

namespace drumlab::solver {

namespace {

// Small dense matrices, row-major; n <= 8 + the number of loss effects.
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

constexpr std::size_t kLosses = Effects::kLosses;

struct LumpedParams {
  double c, p, pw, g, gwa, cw, drift, aw;
  std::array<double, kLosses> gl{}, al{};  // per loss effect: conductance, reservoir over T0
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
  q.gl = model.LossConductances_W_K(effects);
  const WallNodeParams node = WallNodeOf(effects);
  q.heating = node.enabled;
  q.gwa = node.loss_W_K;
  q.cw = node.heat_capacity_J_K;
  if (ambient_terms) {
    const double t0 = thermal.initial_temperature_K;
    q.drift = AmbientDriftRate_K_s(effects);
    q.aw = thermal.wall_temperature_K - t0;
    effects::LossTerms::ReservoirRises_K(effects, t0, q.al.data());
  }
  return q;
}

// States: 0 T, 1 Tw, 2 t, 3 one; with the balance: 4 E_gen, 5 E_genw, 6 E_walls, 7 E_room, then
// one cumulative heat per loss effect.
constexpr int kBalanceStates = 8 + static_cast<int>(kLosses);

Matrix Generator(const LumpedParams& q, int n) {
  Matrix m(static_cast<std::size_t>(n) * n, 0.0);
  auto at = [&](int r, int c) -> double& { return m[r * n + c]; };
  double g_all = q.g, g_losses = 0.0, p_all = q.p;
  for (std::size_t k = 0; k < kLosses; ++k) {
    g_all += q.gl[k];
    g_losses += q.gl[k];
    p_all += q.gl[k] * q.al[k];
  }
  at(0, 0) = -g_all / q.c;
  at(0, 1) = q.g / q.c;
  at(0, 2) = g_losses * q.drift / q.c;
  at(0, 3) = p_all / q.c;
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
    if (q.heating) {
      at(7, 1) = q.gwa;  // Gwa (Tw - aw - drift t)
      at(7, 2) = -q.gwa * q.drift;
      at(7, 3) = -q.gwa * q.aw;
    }
    for (std::size_t k = 0; k < kLosses; ++k) {
      const int r = 8 + static_cast<int>(k);  // G_k (T - a_k - drift t)
      at(r, 0) = q.gl[k];
      at(r, 2) = -q.gl[k] * q.drift;
      at(r, 3) = -q.gl[k] * q.al[k];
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

std::size_t LumpedModel::LossWeightIndex(const std::string& name) {
  const std::vector<std::string> names = EffectLossWeightNames();
  for (std::size_t f = 0; f < names.size(); ++f)
    if (names[f] == name) return f;
  throw UsageError("lumped model: no loss weight `" + name + "`");
}

std::array<double, Effects::kLosses> LumpedModel::LossConductances_W_K(const EffectsConfig& effects) const {
  std::array<double, effects::LossTerms::kWeights> c{};
  effects::LossTerms::Coefficients(effects, c.data());
  std::array<double, Effects::kLosses> g{};
  for (std::size_t k = 0; k < g.size(); ++k) g[k] = effects::LossTerms::Conductance(c.data(), loss_weights.data(), k);
  return g;
}

LumpedModel LumpedModelFromWindow(const ThermalWindow& window, const ThermalConfig& thermal) {
  const ReplayModel replay = BuildReplayModel(window, thermal);
  const ThermalGeometry& g = window.geometry;
  LumpedModel m;
  const std::size_t n = window.particles();
  for (std::size_t i = 0; i < n; ++i) m.heat_capacity_J_K += g.mass_kg[i] * g.materials[g.material[i]].heat_capacity_J_kgK;
  const double length = window.length_s();
  if (!(length > 0.0)) throw UsageError("lumped model: the thermal window covers no time");
  // Window-mean exposure of each particle: <sqrt|v|> and the share of the time at each wall.
  const std::size_t walls = g.walls.size();
  std::vector<double> mean_sqrt(n, 0.0), contact(n * walls, 0.0);
  std::vector<std::size_t> last_block(n * walls, window.blocks.size());  // counts a contact once per block
  for (std::size_t b = 0; b < window.blocks.size(); ++b) {
    const ThermalWindow::Block& block = window.blocks[b];
    const double w = block.covered_s / length;
    for (double a : replay.absorbed_J[b]) m.absorbed_power_W += a / length;
    m.wall_share_power_W += replay.wall_share_J[b] / length;
    const ThermalLinks& links = replay.links[b];
    for (std::size_t k = 0; k < links.size(); ++k) {
      if (links.j[k] < 0) {
        m.wall_conductance_W_K += w * links.conductance_W_K[k];
        const std::size_t at = links.i[k] * walls + static_cast<std::size_t>(-1 - links.j[k]);
        if (last_block[at] != b) contact[at] += w, last_block[at] = b;
      } else {
        m.particle_conductance_W_K += w * links.conductance_W_K[k];
      }
    }
    for (std::size_t i = 0; i < n && i < block.mean_sqrt_speed.size(); ++i) mean_sqrt[i] += w * block.mean_sqrt_speed[i];
  }
  // The loss weights are linear in the exposure: summed at the window-mean exposure they are the
  // window mean of the network's (effects/effect.h).
  const effects::LossTerms losses(g);
  std::array<double, effects::LossTerms::kWeights> w{};
  for (std::size_t i = 0; i < n; ++i) {
    losses.Weights({g.radius_m[i], mean_sqrt[i], std::span<const double>(contact).subspan(i * walls, walls)}, w.data());
    for (std::size_t f = 0; f < w.size(); ++f) m.loss_weights[f] += w[f];
  }
  return m;
}

ThermalCurve LumpedCurve(const LumpedModel& model, const ThermalConfig& thermal,
                         const EffectsConfig& effects, std::span<const double> times_s) {
  constexpr int n = kBalanceStates;
  ThermalCurve curve;
  curve.mode = "lumped";
  curve.initial_temperature_K = thermal.initial_temperature_K;
  curve.camera_gain = MeasurementGain(effects);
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
    const WallNodeParams node = WallNodeOf(effects);
    b.wall_node = node.enabled;
    b.generated_absorbed_J = z[4];
    b.generated_wall_J = z[5];
    b.particles_to_walls_J = z[6];
    b.walls_to_room_J = z[7];
    for (std::size_t k = 0; k < kLosses; ++k) b.losses_J[k] = z[8 + k];
    b.particle_energy_change_J = model.heat_capacity_J_K * (z[0] - z0[0]);
    b.wall_energy_change_J = b.wall_node ? node.heat_capacity_J_K * (z[1] - z0[1]) : 0.0;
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
  const double gain = MeasurementGain(effects);
  std::vector<double> out(times_s.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = gain * states[k][0];
  return out;
}

}  // namespace drumlab::solver
