// The step's particle order (LAMMPS's atom sort): every few neighbour rebuilds the step renumbers
// the particles by neighbour cell, so that a particle's partners lie near it in memory and each
// thread's range of particles is a region of the bed whose contacts rarely reach another thread's
// (on 2 threads the pair phase then halves, where in fill order its cache lines went back and
// forth between the cores). The engine's state stays in particle order between Step calls; the
// order is part of the state (restart files keep it), so a resumed run sorts as the uninterrupted
// one did and stays bit for bit.
#include <algorithm>
#include <array>
#include <numeric>

#include <fmt/format.h>

#include "dem_engine_impl.h"

namespace drumlab::solver {
namespace {

// to[dst_of_src[i] * stride + k] = from[i * stride + k]; an array that is not per particle (an
// empty x_ref before the first build, no wall-frame positions without meshes) is copied as it is.
template <class T>
void PermuteArray(const std::vector<T>& from, const std::vector<std::int32_t>& dst_of_src, std::size_t stride,
                  std::vector<T>& to) {
  const std::size_t n = dst_of_src.size();
  if (from.size() != n * stride) {
    to = from;
    return;
  }
  to.resize(from.size());
  for (std::size_t i = 0; i < n; ++i)
    std::copy_n(from.begin() + static_cast<std::ptrdiff_t>(i * stride), stride,
                to.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(dst_of_src[i]) * stride));
}

// A new EngineState field must be carried by PermuteState below (this fails when one is added).
static_assert(sizeof(EngineState) == 776, "EngineState changed: permute the new field in PermuteState");

// `to` = `from` with particle i moved to index dst_of_src[i]: the per-particle arrays permuted,
// the pair list relabelled in its own sequence, the scalars copied; `to.order` is the caller's.
void PermuteState(const EngineState& from, const std::vector<std::int32_t>& dst_of_src, EngineState& to) {
  const std::size_t n = dst_of_src.size();
  to.step = from.step;
  to.time_s = from.time_s;
  to.wall_angle_rad = from.wall_angle_rad;
  to.wall_omega_rad_s = from.wall_omega_rad_s;
  PermuteArray(from.x, dst_of_src, 1, to.x);
  PermuteArray(from.v, dst_of_src, 1, to.v);
  PermuteArray(from.w, dst_of_src, 1, to.w);
  PermuteArray(from.f, dst_of_src, 1, to.f);
  PermuteArray(from.t, dst_of_src, 1, to.t);
  PermuteArray(from.radius, dst_of_src, 1, to.radius);
  PermuteArray(from.mass, dst_of_src, 1, to.mass);
  PermuteArray(from.inertia, dst_of_src, 1, to.inertia);
  PermuteArray(from.material, dst_of_src, 1, to.material);
  PermuteArray(from.dissipated_J, dst_of_src, 1, to.dissipated_J);
  const std::size_t np = from.pair_i.size();
  to.pair_i.resize(np);
  to.pair_j.resize(np);
  for (std::size_t p = 0; p < np; ++p) {
    to.pair_i[p] = dst_of_src[static_cast<std::size_t>(from.pair_i[p])];
    to.pair_j[p] = dst_of_src[static_cast<std::size_t>(from.pair_j[p])];
  }
  to.pair_history = from.pair_history;
  PermuteArray(from.x_ref, dst_of_src, 1, to.x_ref);
  PermuteArray(from.x_ref_wall, dst_of_src, 1, to.x_ref_wall);
  to.rebuilds = from.rebuilds;
  PermuteArray(from.wall_key, dst_of_src, kWallSlots, to.wall_key);
  PermuteArray(from.wall_history, dst_of_src, kWallSlots, to.wall_history);
  const std::vector<std::int32_t>& off = from.mesh_candidates_offset;
  if (off.size() == n + 1) {
    to.mesh_candidates_offset.assign(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i)
      to.mesh_candidates_offset[static_cast<std::size_t>(dst_of_src[i]) + 1] = off[i + 1] - off[i];
    for (std::size_t d = 0; d < n; ++d) to.mesh_candidates_offset[d + 1] += to.mesh_candidates_offset[d];
    to.mesh_candidates.resize(from.mesh_candidates.size());
    for (std::size_t i = 0; i < n; ++i)
      std::copy(from.mesh_candidates.begin() + off[i], from.mesh_candidates.begin() + off[i + 1],
                to.mesh_candidates.begin() + to.mesh_candidates_offset[static_cast<std::size_t>(dst_of_src[i])]);
  } else {
    to.mesh_candidates_offset = off;
    to.mesh_candidates = from.mesh_candidates;
  }
  to.input_work_J = from.input_work_J;
  to.initial_mechanical_J = from.initial_mechanical_J;
  to.dissipated_total_J = from.dissipated_total_J;
  for (std::size_t k = 0; k < from.heat_J.size(); ++k) PermuteArray(from.heat_J[k], dst_of_src, 1, to.heat_J[k]);
  to.wall_share_J = from.wall_share_J;
  to.frame_start_time_s = from.frame_start_time_s;
  to.max_overlap_ratio = from.max_overlap_ratio;
  to.max_wall_overlap_ratio = from.max_wall_overlap_ratio;
}

}  // namespace

bool internal::InvertPermutation(const std::vector<std::int32_t>& order, std::size_t n,
                                 std::vector<std::int32_t>* inverse) {
  if (order.size() != n) return false;
  inverse->assign(n, -1);
  for (std::size_t k = 0; k < n; ++k) {
    const std::int32_t id = order[k];
    if (id < 0 || static_cast<std::size_t>(id) >= n || (*inverse)[static_cast<std::size_t>(id)] >= 0) return false;
    (*inverse)[static_cast<std::size_t>(id)] = static_cast<std::int32_t>(k);
  }
  return true;
}

void DemEngine::Impl::EnterStepOrder() {
  if (s.order.empty()) return;  // index order: the step runs on the state itself
  // SetState checked a restored order; this catches one that mutable_state's caller left out of step.
  if (!internal::InvertPermutation(s.order, n(), &order_scratch))
    throw UsageError(fmt::format("engine state: the step order holds {} entries that are not a permutation of the {} "
                                 "particles (a particle added or removed through mutable_state?)",
                                 s.order.size(), n()));
  PermuteState(s, order_scratch, spare);
  spare.order.swap(s.order);
  std::swap(s, spare);
  in_step_order = true;
}

void DemEngine::Impl::LeaveStepOrder() {
  if (!in_step_order) return;
  PermuteState(s, s.order, spare);
  spare.order.swap(s.order);
  std::swap(s, spare);
  in_step_order = false;
}

void DemEngine::Impl::CopyInParticleOrder(EngineState& to) const {
  if (!in_step_order) {
    to = s;
    return;
  }
  PermuteState(s, s.order, to);
  to.order = s.order;
}

// Renumbers the particles by cell (the cells of the neighbour search; in index order within a
// cell), and with them the per-particle arrays of the step. The axis with the most cells is the
// major one, the axis with the fewest the minor one, so a thread's contiguous range is a slab
// across the bed's longest extent holding all its layers: in a drum two grains deep the soft end
// walls let the centres spread over more than one cell (two cells along z), and z major gave one
// thread the back layer and the other the front one, every particle of the wide 8,000-particle
// bed touching the other layer shared (1,837 of 4,530 on the second thread, against 1 row of the
// bed now). A pair whose indices swap keeps its contact: the history holds the tangential force on
// the first particle, so it changes sign; the list is sorted again by (i, j) for the rebuild's
// carry-over.
void DemEngine::Impl::SortBySpace() {
  const std::size_t np = n();
  if (np < 2) return;
  PlaceInCells();
  // The cell's coordinates from its index (z, y, x major to minor), reordered by the axes' cell
  // counts (a stable order on ties: z before y before x).
  const std::array<std::size_t, 3> count{static_cast<std::size_t>(nb.nz), static_cast<std::size_t>(nb.ny),
                                         static_cast<std::size_t>(nb.nx)};
  std::array<int, 3> axis{0, 1, 2};  // major to minor, indices into `count`
  std::stable_sort(axis.begin(), axis.end(), [&](int a, int b) { return count[a] > count[b]; });
  auto key = [&](std::size_t i) {
    const std::size_t c = static_cast<std::size_t>(nb.cell_of[i]);
    const std::array<std::size_t, 3> at{c / (count[1] * count[2]), (c / count[2]) % count[1], c % count[2]};
    return (at[axis[0]] * count[axis[1]] + at[axis[1]]) * count[axis[2]] + at[axis[2]];
  };
  // A counting sort by that key in the rebuild's cell list, which is made again after.
  std::vector<std::int32_t>& start = nb.cell_start;
  std::fill(start.begin(), start.end(), 0);
  for (std::size_t i = 0; i < np; ++i) ++start[key(i) + 1];
  for (std::size_t c = 0; c + 1 < start.size(); ++c) start[c + 1] += start[c];
  std::vector<std::int32_t>& dst = order_scratch;
  dst.resize(np);
  for (std::size_t i = 0; i < np; ++i) dst[i] = start[key(i)]++;

  PermuteState(s, dst, spare);
  spare.order.resize(np);
  for (std::size_t i = 0; i < np; ++i)
    spare.order[static_cast<std::size_t>(dst[i])] = s.order.empty() ? static_cast<std::int32_t>(i) : s.order[i];
  const std::size_t npairs = spare.pair_i.size();
  for (std::size_t p = 0; p < npairs; ++p) {
    if (spare.pair_i[p] > spare.pair_j[p]) {
      std::swap(spare.pair_i[p], spare.pair_j[p]);
      spare.pair_history[p].tangential_force_N = -1.0 * spare.pair_history[p].tangential_force_N;
    }
  }
  pair_sequence.resize(npairs);
  std::iota(pair_sequence.begin(), pair_sequence.end(), std::size_t{0});
  std::sort(pair_sequence.begin(), pair_sequence.end(), [&](std::size_t a, std::size_t b) {
    const std::int32_t ia = spare.pair_i[a], ib = spare.pair_i[b];
    return ia < ib || (ia == ib && spare.pair_j[a] < spare.pair_j[b]);
  });
  s.pair_i.resize(npairs);
  s.pair_j.resize(npairs);
  s.pair_history.resize(npairs);
  for (std::size_t p = 0; p < npairs; ++p) {
    s.pair_i[p] = spare.pair_i[pair_sequence[p]];
    s.pair_j[p] = spare.pair_j[pair_sequence[p]];
    s.pair_history[p] = spare.pair_history[pair_sequence[p]];
  }
  spare.pair_i.swap(s.pair_i);
  spare.pair_j.swap(s.pair_j);
  spare.pair_history.swap(s.pair_history);
  std::swap(s, spare);
  in_step_order = true;

  // The step's own per-particle arrays (the estimates of this step's velocities, 1/m, 1/I).
  for (std::vector<Vec3>* a : {&vp, &wp}) {
    PermuteArray(*a, dst, 1, vec_scratch);
    a->swap(vec_scratch);
  }
  for (std::vector<double>* a : {&inv_mass, &inv_inertia, &half_dt_inv_mass, &half_dt_inv_inertia}) {
    PermuteArray(*a, dst, 1, double_scratch);
    a->swap(double_scratch);
  }
}

}  // namespace drumlab::solver
