#include "ensemble.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <map>
#include <thread>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "engine.h"

namespace drumlab::solver::internal {

namespace {

template <class T>
void RequireSome(const std::vector<const T*>& v, const char* what) {
  if (v.empty()) throw UsageError(fmt::format("ensemble mean of no {}", what));
}

// out = mean of member over the items (vectors elementwise; the lengths must agree).
template <class T>
void MeanOf(const std::vector<const T*>& items, std::vector<double> T::*member, T& out) {
  const std::size_t n = (items[0]->*member).size();
  std::vector<double> m(n, 0.0);
  for (const T* it : items) {
    const std::vector<double>& v = it->*member;
    if (v.size() != n) throw RuntimeFailure(fmt::format("ensemble: series of {} and {} values", n, v.size()));
    for (std::size_t k = 0; k < n; ++k) m[k] += v[k];
  }
  for (double& x : m) x /= static_cast<double>(items.size());
  out.*member = std::move(m);
}

template <class T>
void MeanOf(const std::vector<const T*>& items, double T::*member, T& out) {
  double m = 0.0;
  for (const T* it : items) m += it->*member;
  out.*member = m / static_cast<double>(items.size());
}

template <std::size_t N>
std::array<double, N> MeanArray(const std::vector<const std::array<double, N>*>& a) {
  std::array<double, N> out{};
  for (const auto* x : a)
    for (std::size_t k = 0; k < N; ++k) out[k] += (*x)[k];
  for (double& v : out) v /= static_cast<double>(a.size());
  return out;
}

HeatBalance MeanBalance(const std::vector<const HeatBalance*>& b) {
  HeatBalance out = *b[0];
  for (double HeatBalance::*m :
       {&HeatBalance::generated_absorbed_J, &HeatBalance::generated_wall_J, &HeatBalance::particles_to_walls_J,
        &HeatBalance::walls_to_room_J, &HeatBalance::particle_energy_change_J, &HeatBalance::wall_energy_change_J})
    MeanOf(b, m, out);
  std::vector<const std::array<double, Effects::kLosses>*> losses;
  for (const HeatBalance* x : b) losses.push_back(&x->losses_J);
  out.losses_J = MeanArray(losses);
  return out;
}


}  // namespace

MeanStd MeanAndStd(const std::vector<double>& values) {
  MeanStd r;
  if (values.empty()) return r;
  for (double v : values) r.mean += v;
  r.mean /= static_cast<double>(values.size());
  if (values.size() < 2) return r;
  double ss = 0.0;
  for (double v : values) ss += (v - r.mean) * (v - r.mean);
  r.std = std::sqrt(ss / static_cast<double>(values.size() - 1));
  return r;
}

ThermalCurve MeanCurve(const std::vector<const ThermalCurve*>& curves) {
  RequireSome(curves, "curves");
  ThermalCurve out = *curves[0];
  for (std::vector<double> ThermalCurve::*m :
       {&ThermalCurve::time_s, &ThermalCurve::mean_rise_ambient_K, &ThermalCurve::mean_rise_source_K,
        &ThermalCurve::variance_ambient_K2, &ThermalCurve::variance_source_K2, &ThermalCurve::covariance_K2,
        &ThermalCurve::wall_rise_ambient_K, &ThermalCurve::wall_rise_source_K})
    MeanOf(curves, m, out);
  std::vector<const HeatBalance*> ambient, source;
  for (const ThermalCurve* c : curves) {
    ambient.push_back(&c->ambient);
    source.push_back(&c->source);
  }
  out.ambient = MeanBalance(ambient);
  out.source = MeanBalance(source);
  return out;
}

HeatTally MeanTally(const std::vector<const HeatTally*>& tallies) {
  RequireSome(tallies, "heat tallies");
  HeatTally out = *tallies[0];
  std::vector<const std::array<double, kMechanisms * kPartners>*> gen, abs;
  std::vector<const std::array<double, kMechanisms>*> wall;
  for (const HeatTally* t : tallies) {
    gen.push_back(&t->generated_J);
    abs.push_back(&t->absorbed_J);
    wall.push_back(&t->wall_share_J);
  }
  out.generated_J = MeanArray(gen);
  out.absorbed_J = MeanArray(abs);
  out.wall_share_J = MeanArray(wall);
  MeanOf(tallies, &HeatTally::covered_s, out);
  // The series rows share their times (same run length and interval); keep the common prefix.
  std::size_t rows = out.series_generated_J.size();
  for (const HeatTally* t : tallies) rows = std::min(rows, t->series_generated_J.size());
  out.series_time_s.resize(std::min(rows, out.series_time_s.size()));
  out.series_generated_J.resize(rows);
  for (std::size_t r = 0; r < rows; ++r) {
    std::vector<const std::array<double, kMechanisms * kPartners>*> row;
    for (const HeatTally* t : tallies) row.push_back(&t->series_generated_J[r]);
    out.series_generated_J[r] = MeanArray(row);
  }
  return out;
}

LumpedModel MeanLumped(const std::vector<const LumpedModel*>& models) {
  RequireSome(models, "lumped models");
  LumpedModel out = *models[0];
  for (double LumpedModel::*m :
       {&LumpedModel::heat_capacity_J_K, &LumpedModel::absorbed_power_W, &LumpedModel::wall_share_power_W,
        &LumpedModel::wall_conductance_W_K, &LumpedModel::particle_conductance_W_K})
    MeanOf(models, m, out);
  std::vector<const std::array<double, Effects::kLossWeights>*> weights;
  for (const LumpedModel* x : models) weights.push_back(&x->loss_weights);
  out.loss_weights = MeanArray(weights);
  return out;
}

MechanicsSummary MeanMechanics(const std::vector<const MechanicsSummary*>& summaries) {
  RequireSome(summaries, "mechanics summaries");
  MechanicsSummary out = *summaries[0];
  for (double MechanicsSummary::*m :
       {&MechanicsSummary::simulated_time_s, &MechanicsSummary::settle_time_s, &MechanicsSummary::particle_steps_per_s, &MechanicsSummary::energy_balance_relative_error,
        &MechanicsSummary::dynamic_angle_of_repose_deg, &MechanicsSummary::centre_of_mass_angle_deg,
        &MechanicsSummary::surface_curvature_deg, &MechanicsSummary::fraction_in_flight,
        &MechanicsSummary::mean_contacts_per_particle})
    MeanOf(summaries, m, out);
  double wall = 0.0;
  for (const MechanicsSummary* s : summaries) {
    wall += s->wall_time_s;
    out.max_overlap_ratio = std::max(out.max_overlap_ratio, s->max_overlap_ratio);
    out.max_wall_overlap_ratio = std::max(out.max_wall_overlap_ratio, s->max_wall_overlap_ratio);
  }
  out.wall_time_s = wall;  // the ensemble's cost, not a mean
  std::vector<const EnergyLedger*> ledgers;
  for (const MechanicsSummary* s : summaries) ledgers.push_back(&s->energy);
  for (double EnergyLedger::*m : {&EnergyLedger::input_work_J, &EnergyLedger::kinetic_J, &EnergyLedger::potential_J,
                                  &EnergyLedger::elastic_J, &EnergyLedger::initial_mechanical_J})
    MeanOf(ledgers, m, out.energy);
  std::vector<const std::array<double, kMechanisms * kPartners>*> d;
  for (const EnergyLedger* e : ledgers) d.push_back(&e->dissipated_J);
  out.energy.dissipated_J = MeanArray(d);
  std::map<std::string, int> votes;
  for (const MechanicsSummary* s : summaries) ++votes[s->regime];
  for (const auto& [regime, n] : votes)
    if (n > votes[out.regime]) out.regime = regime;
  if (out.have_settled_packing) {
    std::vector<const PackingStatistics*> p;
    for (const MechanicsSummary* s : summaries)
      if (s->have_settled_packing) p.push_back(&s->settled_packing);
    for (double PackingStatistics::*m : {&PackingStatistics::solid_fraction_of_drum,
                                         &PackingStatistics::off_plane_share, &PackingStatistics::end_wall_weight_share})
      MeanOf(p, m, out.settled_packing);
  }
  return out;
}

int PackingsSideBySide(const SimulationConfig& config) {
  const int threads = std::max(1, config.run.threads);
  if (config.particles.packings < 2 || threads < 2 || config.particles.count >= kSideBySideBelowParticles) return 1;
  return std::min(threads, config.particles.packings);
}

void RunSideBySide(int count, int workers, const std::function<void(int k)>& run) {
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(std::max(count, 0)));
  std::atomic<int> next{0};
  auto work = [&]() {
    for (int k = next++; k < count; k = next++) {
      try {
        run(k);
      } catch (...) {
        errors[static_cast<std::size_t>(k)] = std::current_exception();
      }
    }
  };
  if (workers <= 1) {
    for (int k = 0; k < count; ++k) run(k);  // the first failure stops the run, as before
    return;
  }
  {
    std::vector<std::thread> pool;
    for (int w = 0; w < std::min(workers, count); ++w) pool.emplace_back(work);
    for (std::thread& t : pool) t.join();
  }
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace drumlab::solver::internal
