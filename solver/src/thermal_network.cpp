// Particle temperatures (paper eq. 3) on a network of contact conductances, with the extra
// effects of the gap diagnosis, integrated as two linear parts (ambient, source per unit lambda).
#include <algorithm>
#include <cmath>
#include <numbers>

#include "drumlab/core/errors.h"
#include "drumlab/solver/thermal.h"
#include "effects/losses.h"

namespace drumlab::solver {

// ---------------------------------------------------------------------------------------------
// HeatBalance and ThermalCurve.

double HeatBalance::Residual_J() const {
  double r = generated_absorbed_J - particles_to_walls_J;
  for (double loss : losses_J) r -= loss;
  r -= particle_energy_change_J;
  if (wall_node) r += particles_to_walls_J + generated_wall_J - walls_to_room_J - wall_energy_change_J;
  return r;
}

double HeatBalance::Loss_J(const std::string& balance_key) const {
  const std::vector<std::string> keys = EffectLossKeys();
  for (std::size_t k = 0; k < keys.size(); ++k)
    if (keys[k] == balance_key) return losses_J[k];
  throw UsageError("heat balance: no loss `" + balance_key + "`");
}

std::vector<double> ThermalCurve::MeanRise(double lambda) const {
  std::vector<double> out(time_s.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = MeanRise(k, lambda);
  return out;
}

std::vector<double> ThermalCurve::MeasuredRise(double lambda) const {
  std::vector<double> out = MeanRise(lambda);
  for (double& x : out) x *= camera_gain;
  return out;
}

double ThermalCurve::StdK(std::size_t k, double lambda) const {
  if (k >= variance_ambient_K2.size()) return 0.0;
  const double v = variance_ambient_K2[k] + 2.0 * lambda * covariance_K2[k] +
                   lambda * lambda * variance_source_K2[k];
  return std::sqrt(std::max(v, 0.0));
}

std::vector<double> ThermalCurve::WallRise(double lambda) const {
  std::vector<double> out(wall_rise_ambient_K.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = wall_rise_ambient_K[k] + lambda * wall_rise_source_K[k];
  return out;
}

std::vector<double> ThermalCurve::FinalTemperatures_K(double lambda) const {
  std::vector<double> out(final_rise_ambient_K.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = initial_temperature_K + final_rise_ambient_K[i] + lambda * final_rise_source_K[i];
  }
  return out;
}

HeatBalance ThermalCurve::Balance(double lambda) const {
  auto mix = [&](double a, double s) { return a + lambda * s; };
  HeatBalance b;
  b.generated_absorbed_J = mix(ambient.generated_absorbed_J, source.generated_absorbed_J);
  b.generated_wall_J = mix(ambient.generated_wall_J, source.generated_wall_J);
  b.particles_to_walls_J = mix(ambient.particles_to_walls_J, source.particles_to_walls_J);
  for (std::size_t k = 0; k < b.losses_J.size(); ++k) b.losses_J[k] = mix(ambient.losses_J[k], source.losses_J[k]);
  b.walls_to_room_J = mix(ambient.walls_to_room_J, source.walls_to_room_J);
  b.particle_energy_change_J = mix(ambient.particle_energy_change_J, source.particle_energy_change_J);
  b.wall_energy_change_J = mix(ambient.wall_energy_change_J, source.wall_energy_change_J);
  b.wall_node = source.wall_node;
  return b;
}

std::vector<double> OutputTimes(double duration_s, double interval_s) {
  if (!(interval_s > 0.0)) throw UsageError("output interval must be positive");
  std::vector<double> t;
  const auto n = static_cast<long long>(std::floor(duration_s / interval_s + 1e-9));
  for (long long k = 0; k <= n; ++k) t.push_back(static_cast<double>(k) * interval_s);
  if (duration_s - t.back() > 1e-9 * std::max(1.0, duration_s)) t.push_back(duration_s);
  return t;
}

// ---------------------------------------------------------------------------------------------
// ThermalNetwork.

ThermalNetwork::ThermalNetwork(const ThermalGeometry& geometry, const ThermalConfig& thermal,
                               const EffectsConfig& effects)
    : radius_m_(geometry.radius_m),
      thermal_(thermal),
      wall_node_(WallNodeOf(effects)),
      drift_K_s_(AmbientDriftRate_K_s(effects)),
      camera_gain_(MeasurementGain(effects)),
      needs_speed_(effects::LossTerms::NeedsSpeed(effects)),
      loss_coefficients_(effects::LossTerms::kWeights),
      walls_(geometry.walls.size()),
      losses_(std::make_shared<const effects::LossTerms>(geometry)) {
  const std::size_t n = geometry.radius_m.size();
  if (geometry.mass_kg.size() != n || geometry.material.size() != n) {
    throw UsageError("thermal geometry: radius, mass and material arrays differ in length");
  }
  effects::LossTerms::Coefficients(effects, loss_coefficients_.data());
  effects::LossTerms::ReservoirRises_K(effects, thermal.initial_temperature_K, reservoir_rise_K_.data());
  capacity_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const int m = geometry.material[i];
    if (m < 0 || m >= static_cast<int>(geometry.materials.size())) {
      throw UsageError("thermal geometry: particle " + std::to_string(i) + " has no material");
    }
    capacity_[i] = geometry.mass_kg[i] * geometry.materials[m].heat_capacity_J_kgK;
    if (!(capacity_[i] > 0.0)) {
      throw UsageError("thermal geometry: particle " + std::to_string(i) + " has no heat capacity");
    }
    total_capacity_ += capacity_[i];
  }
  for (Part* p : {&ambient_, &source_}) {
    p->rise.assign(n, 0.0);
    p->initial.assign(n, 0.0);
    p->balance.wall_node = wall_node_.enabled;
  }
  // The wall node starts at the room (= wall) temperature.
  if (wall_node_.enabled) {
    ambient_.wall_rise = ambient_.wall_initial = thermal.wall_temperature_K - thermal.initial_temperature_K;
  }
  flux_a_.assign(n, 0.0);
  flux_s_.assign(n, 0.0);
  diag_.assign(n, 0.0);
  loss_W_K_.assign(n * kLosses, 0.0);
  contact_.assign(n * walls_, 0.0);
  weights_.assign(effects::LossTerms::kWeights, 0.0);
}

void ThermalNetwork::SetInitialTemperatures(std::span<const double> temperature_K) {
  if (temperature_K.size() != capacity_.size()) {
    throw UsageError("SetInitialTemperatures: " + std::to_string(temperature_K.size()) +
                     " temperatures for " + std::to_string(capacity_.size()) + " particles");
  }
  for (std::size_t i = 0; i < capacity_.size(); ++i) {
    ambient_.rise[i] = ambient_.initial[i] = temperature_K[i] - thermal_.initial_temperature_K;
  }
}

void ThermalNetwork::Permute(std::span<const std::int32_t> from) {
  const std::size_t n = capacity_.size();
  if (from.size() != n) throw UsageError("Permute: wrong permutation size");
  std::vector<double> tmp(n);
  for (Part* p : {&ambient_, &source_}) {
    for (std::vector<double>* v : {&p->rise, &p->initial}) {
      for (std::size_t i = 0; i < n; ++i) tmp[i] = (*v)[from[i]];
      v->swap(tmp);
    }
  }
}

void ThermalNetwork::Step(const ThermalLinks& links, std::span<const double> absorbed_J,
                          double wall_generated_J, std::span<const double> sqrt_speed, double dt_s) {
  if (!(dt_s > 0.0)) return;
  const std::size_t n = capacity_.size();
  const bool heating = wall_node_.enabled;
  const bool have_absorbed = !absorbed_J.empty();
  if (have_absorbed && absorbed_J.size() != n) throw UsageError("Step: absorbed heat has the wrong size");
  const bool have_speed = sqrt_speed.size() == n;
  if (needs_speed_ && !have_speed) {
    throw UsageError("Ranz-Marshall convection needs particle speeds, which the frames do not carry");
  }
  const std::size_t m = links.size();

  // The loss effects' conductances for this step's exposure (speeds and wall contacts).
  std::fill(contact_.begin(), contact_.end(), 0.0);
  for (std::size_t k = 0; k < m; ++k) {
    if (links.j[k] < 0) contact_[links.i[k] * walls_ + static_cast<std::size_t>(-1 - links.j[k])] = 1.0;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const ParticleExposure x{radius_m_[i], have_speed ? sqrt_speed[i] : 0.0,
                             std::span<const double>(contact_).subspan(i * walls_, walls_)};
    losses_->Weights(x, weights_.data());
    double d = 0.0;
    for (std::size_t k = 0; k < kLosses; ++k) {
      const double g = effects::LossTerms::Conductance(loss_coefficients_.data(), weights_.data(), k);
      loss_W_K_[i * kLosses + k] = g;
      d += g;
    }
    diag_[i] = d;
  }

  // Stability: dt_sub <= 1 / max_i D_i (see thermal.h).
  double wall_diag = heating ? wall_node_.loss_W_K : 0.0;
  for (std::size_t k = 0; k < m; ++k) {
    const double g = links.conductance_W_K[k];
    diag_[links.i[k]] += g;
    if (links.j[k] >= 0) {
      diag_[links.j[k]] += g;
    } else {
      wall_diag += g;
    }
  }
  double max_rate = 0.0;
  for (std::size_t i = 0; i < n; ++i) max_rate = std::max(max_rate, diag_[i] / capacity_[i]);
  if (heating) max_rate = std::max(max_rate, wall_diag / wall_node_.heat_capacity_J_K);
  const int sub = std::max(1, static_cast<int>(std::ceil(dt_s * max_rate * (1.0 + 1e-12))));
  const double h = dt_s / sub;
  const double wall_cap = wall_node_.heat_capacity_J_K;

  for (int s = 0; s < sub; ++s) {
    // Ambient temperatures at the middle of the sub-step (exact for a linear drift).
    const double drift = DriftAt(time_s_ + (s + 0.5) * h);
    const double wall_amb = thermal_.wall_temperature_K - thermal_.initial_temperature_K + drift;
    std::array<double, kLosses> reservoir{};
    for (std::size_t k = 0; k < kLosses; ++k) reservoir[k] = reservoir_rise_K_[k] + drift;
    const double wa = heating ? ambient_.wall_rise : wall_amb;
    const double ws = heating ? source_.wall_rise : 0.0;
    double wall_flux_a = 0.0, wall_flux_s = 0.0;
    std::fill(flux_a_.begin(), flux_a_.end(), 0.0);
    std::fill(flux_s_.begin(), flux_s_.end(), 0.0);
    const double* ta = ambient_.rise.data();
    const double* tsrc = source_.rise.data();
    for (std::size_t k = 0; k < m; ++k) {
      const std::int32_t i = links.i[k], j = links.j[k];
      const double g = links.conductance_W_K[k];
      if (j >= 0) {
        const double qa = g * (ta[j] - ta[i]);
        const double qs = g * (tsrc[j] - tsrc[i]);
        flux_a_[i] += qa;
        flux_a_[j] -= qa;
        flux_s_[i] += qs;
        flux_s_[j] -= qs;
      } else {
        const double qa = g * (wa - ta[i]);
        const double qs = g * (ws - tsrc[i]);
        flux_a_[i] += qa;
        flux_s_[i] += qs;
        wall_flux_a -= qa;
        wall_flux_s -= qs;
      }
    }
    ambient_.balance.particles_to_walls_J += wall_flux_a * h;
    source_.balance.particles_to_walls_J += wall_flux_s * h;
    std::array<double, kLosses> loss_a{}, loss_s{};
    double gen = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double p = have_absorbed ? absorbed_J[i] / dt_s : 0.0;
      double qa = flux_a_[i], qs = flux_s_[i];
      for (std::size_t k = 0; k < kLosses; ++k) {
        const double g = loss_W_K_[i * kLosses + k];
        const double la = g * (reservoir[k] - ta[i]), ls = -g * tsrc[i];
        loss_a[k] -= la;
        loss_s[k] -= ls;
        qa += la;
        qs += ls;
      }
      gen += p;
      const double inv = h / capacity_[i];
      ambient_.rise[i] += qa * inv;
      source_.rise[i] += (qs + p) * inv;
    }
    for (std::size_t k = 0; k < kLosses; ++k) {
      ambient_.balance.losses_J[k] += loss_a[k] * h;
      source_.balance.losses_J[k] += loss_s[k] * h;
    }
    source_.balance.generated_absorbed_J += gen * h;
    if (heating) {
      const double loss = wall_node_.loss_W_K;
      const double pw = wall_generated_J / dt_s;
      const double room_a = loss * (ambient_.wall_rise - wall_amb), room_s = loss * source_.wall_rise;
      ambient_.balance.walls_to_room_J += room_a * h;
      source_.balance.walls_to_room_J += room_s * h;
      source_.balance.generated_wall_J += pw * h;
      ambient_.wall_rise += (wall_flux_a - room_a) * h / wall_cap;
      source_.wall_rise += (wall_flux_s + pw - room_s) * h / wall_cap;
    }
  }
  time_s_ += dt_s;
  steps_ += sub;
}

double ThermalNetwork::MeanRise(double lambda) const {
  double sum = 0.0;
  for (std::size_t i = 0; i < capacity_.size(); ++i) sum += ambient_.rise[i] + lambda * source_.rise[i];
  return capacity_.empty() ? 0.0 : sum / static_cast<double>(capacity_.size());
}

double ThermalNetwork::Temperature_K(std::size_t i, double lambda) const {
  return thermal_.initial_temperature_K + ambient_.rise[i] + lambda * source_.rise[i];
}

void ThermalNetwork::Record(ThermalCurve& curve) const {
  const std::size_t n = capacity_.size();
  double ma = 0.0, ms = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    ma += ambient_.rise[i];
    ms += source_.rise[i];
  }
  const double inv_n = n ? 1.0 / static_cast<double>(n) : 0.0;
  ma *= inv_n;
  ms *= inv_n;
  double vaa = 0.0, vss = 0.0, vas = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double da = ambient_.rise[i] - ma, ds = source_.rise[i] - ms;
    vaa += da * da;
    vss += ds * ds;
    vas += da * ds;
  }
  curve.time_s.push_back(time_s_);
  curve.mean_rise_ambient_K.push_back(ma);
  curve.mean_rise_source_K.push_back(ms);
  curve.variance_ambient_K2.push_back(vaa * inv_n);
  curve.variance_source_K2.push_back(vss * inv_n);
  curve.covariance_K2.push_back(vas * inv_n);
  const double wall_amb = thermal_.wall_temperature_K - thermal_.initial_temperature_K + DriftAt(time_s_);
  const bool heating = wall_node_.enabled;
  curve.wall_rise_ambient_K.push_back(heating ? ambient_.wall_rise : wall_amb);
  curve.wall_rise_source_K.push_back(heating ? source_.wall_rise : 0.0);
}

void ThermalNetwork::Finish(ThermalCurve& curve) const {
  curve.initial_temperature_K = thermal_.initial_temperature_K;
  curve.camera_gain = camera_gain_;
  curve.total_heat_capacity_J_K = total_capacity_;
  curve.thermal_steps = steps_;
  curve.final_rise_ambient_K = ambient_.rise;
  curve.final_rise_source_K = source_.rise;
  auto close = [&](const Part& p, HeatBalance& b) {
    b = p.balance;
    b.particle_energy_change_J = 0.0;
    for (std::size_t i = 0; i < capacity_.size(); ++i) b.particle_energy_change_J += capacity_[i] * (p.rise[i] - p.initial[i]);
    b.wall_energy_change_J = wall_node_.enabled ? wall_node_.heat_capacity_J_K * (p.wall_rise - p.wall_initial) : 0.0;
  };
  close(ambient_, curve.ambient);
  close(source_, curve.source);
}

// ---------------------------------------------------------------------------------------------
// DirectThermal.

DirectThermal::DirectThermal(const ThermalGeometry& geometry, const ThermalConfig& thermal,
                             const EffectsConfig& effects)
    : table_(geometry, ParseContactRadiusModel(thermal.contact_radius),
             ParseRadiusCorrection(thermal.radius_correction), thermal.adiabatic_walls),
      network_(geometry, thermal, effects),
      thermal_(thermal) {
  curve_.mode = "direct";
  network_.Record(curve_);
  next_output_s_ = thermal.output_interval_s;
  absorbed_.assign(geometry.radius_m.size(), 0.0);
  sqrt_speed_.assign(geometry.radius_m.size(), 0.0);
}

void DirectThermal::Consume(const ContactFrame& frame) {
  const std::size_t n = absorbed_.size();
  links_.clear();
  for (const ContactSample& c : frame.contacts) {
    if (c.i < 0 || static_cast<std::size_t>(c.i) >= n || c.j >= static_cast<std::int32_t>(n)) {
      throw RuntimeFailure("thermal frame at t = " + std::to_string(frame.time_s) +
                           " s has a contact with an out-of-range particle index");
    }
    const double g = table_.Conductance(c);
    if (g <= 0.0) continue;
    links_.i.push_back(c.i);
    links_.j.push_back(c.j);
    links_.conductance_W_K.push_back(g);
  }
  std::fill(absorbed_.begin(), absorbed_.end(), 0.0);
  for (const auto& a : frame.absorbed_J) {
    if (a.empty()) continue;
    if (a.size() != n) throw RuntimeFailure("thermal frame: absorbed heat array has the wrong size");
    for (std::size_t i = 0; i < n; ++i) absorbed_[i] += a[i];
  }
  double wall = 0.0;
  for (double w : frame.wall_share_J) wall += w;
  std::span<const double> speeds;
  if (frame.speed_m_s.size() == n) {
    for (std::size_t i = 0; i < n; ++i) sqrt_speed_[i] = std::sqrt(std::max(0.0f, frame.speed_m_s[i]));
    speeds = sqrt_speed_;
  }
  network_.Step(links_, absorbed_, wall, speeds, frame.interval_s);
  const double eps = 1e-9 * thermal_.output_interval_s;
  if (network_.time_s() >= next_output_s_ - eps) {
    network_.Record(curve_);
    while (next_output_s_ <= network_.time_s() + eps) next_output_s_ += thermal_.output_interval_s;
  }
}

ThermalCurve DirectThermal::Finish() {
  if (curve_.time_s.empty() || curve_.time_s.back() < network_.time_s()) network_.Record(curve_);
  network_.Finish(curve_);
  return curve_;
}

// ---------------------------------------------------------------------------------------------
// HeatTally.

void HeatTally::Add(const ContactFrame& frame) {
  std::array<double, kMechanisms * kPartners> inc{};
  for (int k = 0; k < kMechanisms * kPartners; ++k) {
    double s = 0.0;
    for (double x : frame.absorbed_J[k]) s += x;
    absorbed_J[k] += s;
    inc[k] = s;
  }
  for (int m = 0; m < kMechanisms; ++m) {
    wall_share_J[m] += frame.wall_share_J[m];
    inc[HeatIndex(static_cast<Mechanism>(m), Partner::kParticleWall)] += frame.wall_share_J[m];
  }
  for (int k = 0; k < kMechanisms * kPartners; ++k) {
    generated_J[k] += inc[k];
    pending_[k] += inc[k];
  }
  covered_s += frame.interval_s;
  pending_s_ += frame.interval_s;
  if (interval_s > 0.0 && pending_s_ >= interval_s * (1.0 - 1e-9)) {
    series_time_s.push_back(covered_s);
    series_generated_J.push_back(pending_);
    pending_ = {};
    pending_s_ = 0.0;
  }
}

double HeatTally::Total_J() const {
  double s = 0.0;
  for (double x : generated_J) s += x;
  return s;
}

std::array<double, kMechanisms> HeatTally::MechanismShares() const {
  std::array<double, kMechanisms> out{};
  const double total = Total_J();
  if (total <= 0.0) return out;
  for (int m = 0; m < kMechanisms; ++m) {
    for (int p = 0; p < kPartners; ++p) out[m] += generated_J[m * kPartners + p] / total;
  }
  return out;
}

std::array<double, kPartners> HeatTally::PartnerShares() const {
  std::array<double, kPartners> out{};
  const double total = Total_J();
  if (total <= 0.0) return out;
  for (int m = 0; m < kMechanisms; ++m) {
    for (int p = 0; p < kPartners; ++p) out[p] += generated_J[m * kPartners + p] / total;
  }
  return out;
}

}  // namespace drumlab::solver
