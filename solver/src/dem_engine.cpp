// DEM engine: the public interface of DemEngine (particles, walls, state, energies, contacts and
// frames). The engine's parts, one job per file: dem_engine_impl.h (the state of Impl),
// dem_model.cpp (contact model and pair constants), dem_thread_team.{h,cpp} (threads per step, the
// barrier, the buffers), dem_neighbours.cpp (mesh grid, cell and Verlet lists), dem_walls.h (wall
// contacts), dem_step.cpp (the step's phases), dem_blowup.cpp (blow-up diagnostics). The contact
// law itself lives in solver/src/contact/, one file per sub-model.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

#include "dem_walls.h"

namespace drumlab::solver {

using internal::kKeyShift;
using internal::WallHit;
using internal::WallScratch;

DemEngine::DemEngine(EngineOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
DemEngine::~DemEngine() = default;
DemEngine::DemEngine(DemEngine&&) noexcept = default;
DemEngine& DemEngine::operator=(DemEngine&&) noexcept = default;

int DemEngine::AddParticle(Vec3 position, double radius_m, int material, Vec3 velocity, Vec3 angular_velocity) {
  auto& s = impl_->s;
  if (material < 0 || material >= impl_->nm) {
    throw UsageError(fmt::format("AddParticle: material {} out of range (0..{})", material, impl_->nm - 1));
  }
  if (!(radius_m > 0)) throw UsageError(fmt::format("AddParticle: radius {} m must be positive", radius_m));
  const double rho = impl_->opt.materials[material].density_kg_m3;
  const double m = rho * 4.0 / 3.0 * std::numbers::pi * radius_m * radius_m * radius_m;
  s.x.push_back(position);
  s.v.push_back(velocity);
  s.w.push_back(angular_velocity);
  s.f.push_back(m * impl_->opt.gravity_m_s2);
  s.t.push_back({});
  s.radius.push_back(radius_m);
  s.mass.push_back(m);
  s.inertia.push_back(0.4 * m * radius_m * radius_m);
  s.material.push_back(material);
  s.dissipated_J.push_back(0.0);
  if (!s.order.empty()) s.order.push_back(static_cast<std::int32_t>(s.x.size()) - 1);  // the step's last
  for (auto& h : s.heat_J) h.push_back(0.0);
  for (int k = 0; k < kWallSlots; ++k) {
    s.wall_key.push_back(-1);
    s.wall_history.push_back({});
  }
  impl_->neighbours_valid = false;
  impl_->checkpoint_valid = false;
  return static_cast<int>(s.x.size()) - 1;
}

int DemEngine::AddWall(WallSpec wall) {
  if (wall.material < 0 || wall.material >= impl_->nm) {
    throw UsageError(fmt::format("AddWall {}: material {} out of range", wall.name, wall.material));
  }
  if (wall.kind == WallSpec::Kind::kPlane) {
    const double len = Norm(wall.normal);
    if (!(len > 0)) throw UsageError(fmt::format("AddWall {}: plane normal is zero", wall.name));
    wall.normal *= 1.0 / len;
  }
  impl_->walls.push_back(std::move(wall));
  impl_->BuildPairConstants();
  impl_->neighbours_valid = false;
  return static_cast<int>(impl_->walls.size()) - 1;
}

void DemEngine::SetWallAngularVelocity(double omega_rad_s) { impl_->s.wall_omega_rad_s = omega_rad_s; }
const EngineOptions& DemEngine::options() const { return impl_->opt; }
const EngineState& DemEngine::state() const { return impl_->s; }
EngineState& DemEngine::mutable_state() { return impl_->s; }
void DemEngine::InvalidateNeighbours() { impl_->neighbours_valid = false; }
const EngineState& DemEngine::last_good_state() const { return impl_->checkpoint_valid ? impl_->checkpoint : impl_->s; }
std::size_t DemEngine::particle_count() const { return impl_->n(); }
const std::vector<WallSpec>& DemEngine::walls() const { return impl_->walls; }

void DemEngine::SetState(EngineState state) {
  // A state read from a file indexes the walls and their triangles: every index is checked
  // before a step reads through it (a damaged restart must not read past an array).
  const std::vector<WallSpec>& walls = impl_->walls;
  const auto valid_key = [&](std::int64_t key) {
    const std::int64_t w = key >> internal::kKeyShift, t = key & ((std::int64_t{1} << internal::kKeyShift) - 1);
    if (w < 0 || w >= static_cast<std::int64_t>(walls.size())) return false;
    const WallSpec& wall = walls[static_cast<std::size_t>(w)];
    return wall.kind == WallSpec::Kind::kMesh ? t < static_cast<std::int64_t>(wall.mesh.triangles.size()) : t == 0;
  };
  // A state of another wall geometry starts its wall contacts afresh (below): its keys are not read.
  const bool same_walls = !impl_->has_mesh || state.x_ref_wall.size() == state.x.size();
  for (std::size_t k = 0; same_walls && k < state.wall_key.size(); ++k) {
    if (state.wall_key[k] >= 0 && !valid_key(state.wall_key[k]))
      throw InputError(fmt::format("engine state: wall contact {} names wall {} triangle {}, which a drum of {} walls "
                                   "does not have",
                                   k, state.wall_key[k] >> internal::kKeyShift,
                                   state.wall_key[k] & ((std::int64_t{1} << internal::kKeyShift) - 1), walls.size()));
  }
  std::vector<std::int32_t> inverse;
  if (!state.order.empty() && !internal::InvertPermutation(state.order, state.x.size(), &inverse))
    throw InputError(fmt::format("engine state: the step order ({} entries) is not a permutation of the {} particles",
                                 state.order.size(), state.x.size()));
  const std::vector<std::int32_t>& offset = state.mesh_candidates_offset;
  if (impl_->has_mesh && same_walls && !offset.empty()) {
    bool ok = offset.size() == state.x.size() + 1 && offset.front() == 0 &&
              offset.back() == static_cast<std::int32_t>(state.mesh_candidates.size());
    for (std::size_t i = 1; ok && i < offset.size(); ++i) ok = offset[i] >= offset[i - 1];
    for (std::size_t k = 0; ok && k < state.mesh_candidates.size(); ++k) ok = valid_key(state.mesh_candidates[k]);
    if (!ok)
      throw InputError(fmt::format("engine state: the mesh candidate lists ({} offsets, {} entries) do not index {} "
                                   "particles and the drum's triangles",
                                   offset.size(), state.mesh_candidates.size(), state.x.size()));
  }
  impl_->s = std::move(state);
  impl_->max_radius = 0.0;
  for (double r : impl_->s.radius) impl_->max_radius = std::max(impl_->max_radius, r);
  impl_->BuildMeshGrid();
  impl_->EnsureBuffers();
  // A state from another wall geometry (e.g. an analytic restart continued on meshes) has no mesh
  // candidates: rebuild the lists then.
  impl_->neighbours_valid = impl_->s.x_ref.size() == impl_->s.x.size() &&
                            (!impl_->has_mesh || impl_->s.x_ref_wall.size() == impl_->s.x.size());
  if (impl_->has_mesh && impl_->s.x_ref_wall.size() != impl_->s.x.size()) {
    // Wall keys of another geometry mean other contacts: start the wall contacts afresh.
    std::fill(impl_->s.wall_key.begin(), impl_->s.wall_key.end(), -1);
    std::fill(impl_->s.wall_history.begin(), impl_->s.wall_history.end(), ContactHistory{});
  }
  impl_->checkpoint = impl_->s;
  impl_->checkpoint_valid = true;
}

// ---- energies, contacts, frames --------------------------------------------------------------

double DemEngine::KineticEnergy() const {
  const auto& s = impl_->s;
  double e = 0.0;
  for (std::size_t i = 0; i < s.x.size(); ++i) e += 0.5 * (s.mass[i] * Norm2(s.v[i]) + s.inertia[i] * Norm2(s.w[i]));
  return e;
}

double DemEngine::PotentialEnergy() const {
  const auto& s = impl_->s;
  double e = 0.0;
  for (std::size_t i = 0; i < s.x.size(); ++i) e -= s.mass[i] * Dot(impl_->opt.gravity_m_s2, s.x[i]);
  return e;
}

double DemEngine::ElasticEnergy() const {
  const Impl& m = *impl_;
  const auto& s = m.s;
  double e = 0.0;
  for (std::size_t p = 0; p < s.pair_i.size(); ++p) {
    const int i = s.pair_i[p], j = s.pair_j[p];
    e += m.SpringEnergy(m.pp_const[s.material[i] * m.nm + s.material[j]],
                        s.radius[i] * s.radius[j] / (s.radius[i] + s.radius[j]), s.pair_history[p]);
  }
  const int nw = static_cast<int>(m.walls.size());
  for (std::size_t i = 0; i < s.x.size() && nw > 0; ++i)
    for (int k = 0; k < kWallSlots; ++k) {
      const std::int64_t key = s.wall_key[i * kWallSlots + k];
      if (key < 0) continue;
      e += m.SpringEnergy(m.pw_const[s.material[i] * nw + static_cast<int>(key >> kKeyShift)], s.radius[i],
                          s.wall_history[i * kWallSlots + k]);
    }
  return e;
}

void DemEngine::ResetLedger() {
  auto& s = impl_->s;
  impl_->EnsureBuffers();
  s.input_work_J = 0.0;
  s.dissipated_total_J.fill(0.0);
  s.wall_share_J.fill(0.0);
  for (auto& h : s.heat_J) std::fill(h.begin(), h.end(), 0.0);
  std::fill(s.dissipated_J.begin(), s.dissipated_J.end(), 0.0);
  s.initial_mechanical_J = KineticEnergy() + PotentialEnergy() + ElasticEnergy();
  s.frame_start_time_s = s.time_s;
  s.max_overlap_ratio = 0.0;
  s.max_wall_overlap_ratio = 0.0;
}

void DemEngine::ResetClock() {
  auto& s = impl_->s;
  s.step = 0;
  s.time_s = 0.0;
  s.frame_start_time_s = 0.0;
}

std::vector<ContactSample> DemEngine::Contacts() const {
  const Impl& m = *impl_;
  const auto& s = m.s;
  std::vector<ContactSample> out;
  out.reserve(s.pair_i.size() / 2 + s.x.size());
  for (std::size_t p = 0; p < s.pair_i.size(); ++p) {
    const auto& h = s.pair_history[p];
    if (h.overlap_m <= 0.0) continue;
    const int i = s.pair_i[p], j = s.pair_j[p];
    const double r_eff = s.radius[i] * s.radius[j] / (s.radius[i] + s.radius[j]);
    const double fel = m.elastic_force(m.pp_const[s.material[i] * m.nm + s.material[j]].e_star, r_eff, h.overlap_m);
    out.push_back({i, j, static_cast<float>(h.overlap_m), static_cast<float>(fel)});
  }
  const int nw = static_cast<int>(m.walls.size());
  for (std::size_t i = 0; i < s.x.size() && nw > 0; ++i)
    for (int k = 0; k < kWallSlots; ++k) {
      const std::int64_t key = s.wall_key[i * kWallSlots + k];
      const auto& h = s.wall_history[i * kWallSlots + k];
      if (key < 0 || h.overlap_m <= 0.0) continue;
      const int w = static_cast<int>(key >> kKeyShift);
      const double fel = m.elastic_force(m.pw_const[s.material[i] * nw + w].e_star, s.radius[i], h.overlap_m);
      out.push_back({static_cast<std::int32_t>(i), -1 - w, static_cast<float>(h.overlap_m), static_cast<float>(fel)});
    }
  return out;
}

std::vector<Vec3> DemEngine::ElasticWallForces() const {
  const Impl& m = *impl_;
  const auto& s = m.s;
  const int nw = static_cast<int>(m.walls.size());
  std::vector<Vec3> force(static_cast<std::size_t>(nw));
  if (nw == 0 || s.wall_key.size() < s.x.size() * kWallSlots) return force;
  Impl::WallFrame wf;
  m.PrepareWalls(s.wall_angle_rad, wf);
  WallScratch scratch;
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    const int nh = m.FindWallHits(i, wf, scratch.hits, kWallSlots, scratch.mesh);
    for (int k = 0; k < nh; ++k) {
      const WallHit& hit = scratch.hits[k];
      const ContactHistory* h = nullptr;
      for (int slot = 0; slot < kWallSlots && h == nullptr; ++slot)
        if (s.wall_key[i * kWallSlots + slot] == hit.key) h = &s.wall_history[i * kWallSlots + slot];
      const double fel = m.elastic_force(m.pw_const[s.material[i] * nw + hit.wall].e_star, s.radius[i], hit.overlap);
      Vec3 f = -fel * hit.normal;  // hit.normal points from the particle towards the wall
      if (h != nullptr && h->overlap_m > 0.0) f += h->tangential_force_N;
      force[static_cast<std::size_t>(hit.wall)] += f;
    }
  }
  return force;
}

std::vector<int> DemEngine::ContactCounts(const std::vector<int>& ignore_walls) const {
  const auto& s = impl_->s;
  std::vector<int> count(s.x.size(), 0);
  for (std::size_t p = 0; p < s.pair_i.size(); ++p) {
    if (s.pair_history[p].overlap_m <= 0.0) continue;
    ++count[s.pair_i[p]];
    ++count[s.pair_j[p]];
  }
  for (std::size_t i = 0; i < s.x.size(); ++i)
    for (int k = 0; k < kWallSlots; ++k) {
      const std::int64_t key = s.wall_key[i * kWallSlots + k];
      if (key < 0 || s.wall_history[i * kWallSlots + k].overlap_m <= 0.0) continue;
      const int w = static_cast<int>(key >> kKeyShift);
      if (std::find(ignore_walls.begin(), ignore_walls.end(), w) != ignore_walls.end()) continue;
      ++count[i];
    }
  return count;
}

void DemEngine::TakeFrame(ContactFrame* frame) {
  auto& s = impl_->s;
  impl_->EnsureBuffers();
  frame->time_s = s.time_s;
  frame->interval_s = s.time_s - s.frame_start_time_s;
  frame->contacts = Contacts();
  for (int k = 0; k < kMechanisms * kPartners; ++k) {
    auto& dst = frame->absorbed_J[k];
    dst.assign(s.heat_J[k].begin(), s.heat_J[k].end());  // double: heat = lambda x dissipation to round-off
    std::fill(s.heat_J[k].begin(), s.heat_J[k].end(), 0.0);
  }
  frame->wall_share_J = s.wall_share_J;
  s.wall_share_J.fill(0.0);
  frame->speed_m_s.resize(s.x.size());
  for (std::size_t i = 0; i < s.x.size(); ++i) frame->speed_m_s[i] = static_cast<float>(Norm(s.v[i]));
  s.frame_start_time_s = s.time_s;
}

const EngineTimings& DemEngine::timings() const { return impl_->timings; }
int DemEngine::threads_used() const { return impl_->ThreadsFor(impl_->n()); }
DemEngine::StepSplit DemEngine::step_split() const {
  return {impl_->part_start, impl_->pair_start, impl_->shared_start, impl_->shared_index};
}

double DemEngine::RayleighStep() const {
  const auto& s = impl_->s;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    const auto& mat = impl_->opt.materials[s.material[i]];
    best = std::min(best, RayleighTimeStep(s.radius[i], mat.density_kg_m3, mat.youngs_modulus_Pa, mat.poisson_ratio));
  }
  return best;
}

}  // namespace drumlab::solver

