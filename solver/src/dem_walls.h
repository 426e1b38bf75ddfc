// The DEM engine's wall contacts (inside the step's phase C, hence inline): the analytic walls at
// the current angle, the hits of a particle on the analytic and mesh walls, and the contact forces
// with their history slots.
#ifndef DRUMLAB_SOLVER_SRC_DEM_WALLS_H_
#define DRUMLAB_SOLVER_SRC_DEM_WALLS_H_

#include <cmath>

#include "dem_engine_impl.h"

namespace drumlab::solver {

inline void DemEngine::Impl::PrepareWalls(double angle, WallFrame& wf) const {
  wf.cos_a = std::cos(angle);
  wf.sin_a = std::sin(angle);
  wf.analytic.clear();  // keeps its capacity: no allocation after the first step
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const WallSpec& spec = walls[w];
    if (spec.kind == WallSpec::Kind::kMesh) continue;
    AnalyticWall a;
    a.plane = spec.kind == WallSpec::Kind::kPlane;
    a.index = static_cast<int>(w);
    a.key = static_cast<std::int64_t>(w) << internal::kKeyShift;
    if (a.plane) {
      a.n = internal::RotateZ(spec.normal, wf.cos_a, wf.sin_a);
      a.p = internal::RotateZ(spec.point, wf.cos_a, wf.sin_a);
    } else {
      a.radius_m = spec.radius_m;
    }
    wf.analytic.push_back(a);
  }
}

// Wall hits of particle i at the current positions (lab frame), in wall order (the order of
// the history slots and of the force sums). Analytic walls are read from the frame's compact
// table; kMesh adds the mesh candidates of the last build.
template <bool kMesh>
[[gnu::always_inline]] inline int DemEngine::Impl::FindWallHits(std::size_t i, const WallFrame& wf, WallHit* hits,
                                                                int capacity, MeshHit* mesh_scratch) const {
  const double cos_a = wf.cos_a, sin_a = wf.sin_a;
  int count = 0;
  const Vec3 x = s.x[i];
  const double r = s.radius[i];
  for (const AnalyticWall& wall : wf.analytic) {
    if (count >= capacity) break;
    if (wall.plane) {
      const double h = Dot(x - wall.p, wall.n);
      if (h < r) hits[count++] = {wall.key, wall.index, -wall.n, x - h * wall.n, r - h};
    } else {
      const double r2 = x.x * x.x + x.y * x.y;
      const double inner = wall.radius_m - r;
      if (inner < 0 || r2 > inner * inner) {
        const double rho = std::sqrt(r2);
        if (rho > 0) {
          const Vec3 nrm{x.x / rho, x.y / rho, 0.0};
          hits[count++] = {wall.key, wall.index, nrm, Vec3{nrm.x * wall.radius_m, nrm.y * wall.radius_m, x.z},
                           rho + r - wall.radius_m};
        }
      }
    }
  }
  if constexpr (!kMesh) {
    (void)cos_a;
    (void)sin_a;
    (void)mesh_scratch;
    return count;
  } else {
    // Mesh walls: candidates from the last build, in the wall frame.
    const Vec3 p = internal::RotateZ(x, cos_a, -sin_a);
    MeshHit* local = mesh_scratch;
    int nl = 0;
    for (std::int32_t k = s.mesh_candidates_offset[i]; k < s.mesh_candidates_offset[i + 1]; ++k) {
      const std::int64_t key = s.mesh_candidates[k];
      const auto& t = Triangle(key);
      internal::TriangleRegion region;
      const Vec3 q = internal::ClosestOnTriangle(p, t[0], t[1], t[2], &region);
      const double d2 = Norm2(q - p);
      if (d2 >= r * r || d2 <= 0 || nl >= internal::kMaxMeshHits) continue;
      local[nl++] = {key, q, d2, region == internal::TriangleRegion::kFace};
    }
    // Edge and vertex hits of a wall with a face hit are the same contact seen from a neighbour;
    // edge/vertex hits at the same point (shared edges, fan centres) count once.
    for (int a = 0; a < nl; ++a) {
      const int wall_a = static_cast<int>(local[a].key >> internal::kKeyShift);
      bool keep = true;
      if (!local[a].face) {
        for (int b = 0; b < nl && keep; ++b) {
          if (b == a || (local[b].key >> internal::kKeyShift) != wall_a) continue;
          if (local[b].face) keep = false;
          else if (b < a && Norm2(local[b].q - local[a].q) <= 1e-18 + 1e-12 * local[a].d2) keep = false;
        }
      }
      if (!keep || count >= capacity) continue;
      const double d = std::sqrt(local[a].d2);
      const Vec3 nw = (1.0 / d) * (local[a].q - p);
      hits[count++] = {local[a].key, wall_a, internal::RotateZ(nw, cos_a, sin_a),
                       internal::RotateZ(local[a].q, cos_a, sin_a), r - d};
    }
    return count;
  }
}
inline int DemEngine::Impl::FindWallHits(std::size_t i, const WallFrame& wf, WallHit* hits, int capacity,
                                           MeshHit* mesh_scratch) const {
  return has_mesh ? FindWallHits<true>(i, wf, hits, capacity, mesh_scratch)
                  : FindWallHits<false>(i, wf, hits, capacity, mesh_scratch);
}

// Wall contacts of particle i with history slots (keys contiguous from slot 0). A particle
// without a wall contact now or in the last step returns after the geometric tests. `law` is the
// contact model with its sub-models' parameters (MakeContactModel).
template <class Model, bool kMesh>
[[gnu::always_inline]] inline void DemEngine::Impl::WallContacts(const Model& law, StepThread& th, ThreadScalars& sc,
                                                                 std::size_t i, Vec3& f, Vec3& t,
                                                                 double& dissipated) {
  WallScratch& ws = *th.scratch;
  WallHit* hits = ws.hits;
  const int nh = FindWallHits<kMesh>(i, *th.wf, hits, kWallSlots, ws.mesh);
  std::int64_t* keys = &s.wall_key[i * kWallSlots];
  if (nh == 0 && keys[0] < 0) return;
  const double dt = cst.dt;
  const int nw = cst.nw;
  const double omega = cst.omega;
  ContactHistory* hist = &s.wall_history[i * kWallSlots];
  int old_count = 0;
  while (old_count < kWallSlots && keys[old_count] >= 0) ++old_count;
  // The same contacts in the same slots as in the last step (the bed on its end walls, most
  // particles in most steps): the histories are updated in place, with nothing to match, to open
  // or to copy back; the values are those of the general path.
  bool same = nh == old_count;
  for (int k2 = 0; k2 < nh && same; ++k2) same = keys[k2] == hits[k2].key;
  ContactHistory* new_hist = same ? hist : ws.new_hist;
  bool matched[kWallSlots] = {};
  if (!same) {
    bool found[kWallSlots] = {};
    for (int k2 = 0; k2 < nh; ++k2) {
      for (int slot = 0; slot < old_count; ++slot)
        if (keys[slot] == hits[k2].key) {
          new_hist[k2] = hist[slot];
          matched[slot] = found[k2] = true;
          break;
        }
    }
    // A contact that moved onto a neighbouring triangle of the same mesh keeps its history
    // (tangential spring and stick/slip state), or a sliding particle would regain static
    // friction at every facet.
    for (int k2 = 0; k2 < nh; ++k2) {
      if (found[k2]) continue;
      for (int slot = 0; slot < old_count; ++slot)
        if (!matched[slot] && (keys[slot] >> internal::kKeyShift) == hits[k2].wall) {
          new_hist[k2] = hist[slot];
          matched[slot] = found[k2] = true;
          break;
        }
      if (!found[k2]) new_hist[k2] = ContactHistory{};
    }
  }
  constexpr int kIdx[kMechanisms] = {HeatIndex(Mechanism::kSliding, Partner::kParticleWall),
                                     HeatIndex(Mechanism::kRolling, Partner::kParticleWall),
                                     HeatIndex(Mechanism::kViscous, Partner::kParticleWall)};
  double heat[kMechanisms];
  for (int mech = 0; mech < kMechanisms; ++mech) heat[mech] = s.heat_J[kIdx[mech]][i];
  const double ri = s.radius[i];
  const double sqrt_ri = std::sqrt(ri);
  for (int k2 = 0; k2 < nh; ++k2) {
    const WallHit& hit = hits[k2];
    const double ratio = hit.overlap / ri;
    if (ratio > sc.max_ratio_wall) {
      sc.max_ratio_wall = ratio;
      sc.max_ratio_particle_wall = static_cast<int>(i);
    }
    const double arm = ri - hit.overlap;
    const Vec3 vw{-omega * hit.point.y, omega * hit.point.x, 0.0};  // wall surface velocity
    const Vec3 vrel = vp[i] + arm * Cross(wp[i], hit.normal) - vw;
    const ContactConst& c = pw_const[s.material[i] * nw + hit.wall];
    // A wall is a partner of infinite radius and mass: R* = R_i, m* = m_i.
    const contact::ContactForce o = law.Force(c, sqrt_ri, s.mass[i], hit.overlap, hit.normal, vrel, dt, new_hist[k2]);
    f += o.force;
    t += arm * Cross(hit.normal, o.ft);
    sc.input_work += Dot(o.force, vw) * dt;
    // Rolling against the wall's spin; the wall's inertia is infinite.
    contact::RollingResult roll;
    if (law.Roll(c, law.lever.Wall(ri), o, wp[i] - cst.wall_spin, dt, dt * inv_inertia[i], &roll)) {
      t -= roll.torque;
      // A spinning wall does work through the rolling torque too: the particle gains
      // M.omega_i = -D + M.omega_wall, so M.omega_wall is input work.
      sc.input_work -= Dot(roll.torque, cst.wall_spin) * dt;
    }
    const double sp_share = c.share_i, sw = 1.0 - c.share_i;
    const double dd[3] = {o.d_slide, roll.d_roll, o.d_vis};
    for (int mech = 0; mech < kMechanisms; ++mech) {
      sc.dissipated[kIdx[mech]] += dd[mech];
      heat[mech] += sp_share * dd[mech];
      dissipated += sp_share * dd[mech];
      sc.wall_share[mech] += sw * dd[mech];
    }
  }
  // Slots of contacts that opened: their tangential spring energy is lost (friction).
  for (int slot = 0; slot < old_count && !same; ++slot) {
    if (matched[slot] || hist[slot].overlap_m <= 0.0) continue;
    const double q = hist[slot].tangential_energy_J;
    const int wall = static_cast<int>(keys[slot] >> internal::kKeyShift);
    const double share = pw_const[s.material[i] * nw + wall].share_i;
    sc.dissipated[kIdx[0]] += q;
    heat[0] += share * q;
    dissipated += share * q;
    sc.wall_share[0] += (1.0 - share) * q;
  }
  for (int mech = 0; mech < kMechanisms; ++mech) s.heat_J[kIdx[mech]][i] = heat[mech];
  if (same) return;
  for (int slot = 0; slot < nh; ++slot) {
    keys[slot] = hits[slot].key;
    hist[slot] = new_hist[slot];
  }
  for (int slot = nh; slot < old_count; ++slot) {
    keys[slot] = -1;
    hist[slot] = {};
  }
}

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_SRC_DEM_WALLS_H_
