// The DEM engine's neighbour search: the triangle grid of the mesh walls and each particle's mesh
// candidates, the cell list of the particles and the Verlet list of particle pairs with their
// contact history carried over.
#include <algorithm>
#include <cmath>

#include "dem_engine_impl.h"

namespace drumlab::solver {

using internal::ClosestOnTriangle;
using internal::kKeyShift;
using internal::RotateZ;
using internal::TriangleRegion;

void DemEngine::Impl::BuildMeshGrid() {
  has_mesh = false;
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  std::size_t total = 0;
  for (const auto& w : walls) {
    if (w.kind != WallSpec::Kind::kMesh) continue;
    has_mesh = true;
    total += w.mesh.triangles.size();
    for (const auto& t : w.mesh.triangles)
      for (const auto& v : t) {
        lo = {std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z)};
        hi = {std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z)};
      }
  }
  if (!has_mesh) return;
  const double reach = max_radius + opt.skin_m;
  grid.cell = std::max(2.0 * reach, 1e-9);
  grid.lo = lo - Vec3{reach, reach, reach};
  const Vec3 ext = hi - lo + Vec3{2 * reach, 2 * reach, 2 * reach};
  // Keep the grid below ~2e6 cells.
  while ((ext.x / grid.cell + 1) * (ext.y / grid.cell + 1) * (ext.z / grid.cell + 1) > 2e6) grid.cell *= 1.5;
  grid.nx = static_cast<int>(ext.x / grid.cell) + 1;
  grid.ny = static_cast<int>(ext.y / grid.cell) + 1;
  grid.nz = static_cast<int>(ext.z / grid.cell) + 1;
  const std::size_t cells = static_cast<std::size_t>(grid.nx) * grid.ny * grid.nz;
  std::vector<std::vector<std::int64_t>> lists(cells);
  for (int wi = 0; wi < static_cast<int>(walls.size()); ++wi) {
    const auto& w = walls[wi];
    if (w.kind != WallSpec::Kind::kMesh) continue;
    for (std::size_t ti = 0; ti < w.mesh.triangles.size(); ++ti) {
      const auto& t = w.mesh.triangles[ti];
      Vec3 a{std::min({t[0].x, t[1].x, t[2].x}), std::min({t[0].y, t[1].y, t[2].y}),
             std::min({t[0].z, t[1].z, t[2].z})};
      Vec3 b{std::max({t[0].x, t[1].x, t[2].x}), std::max({t[0].y, t[1].y, t[2].y}),
             std::max({t[0].z, t[1].z, t[2].z})};
      const int x0 = CellIndex(a.x - grid.lo.x, grid.nx), x1 = CellIndex(b.x - grid.lo.x, grid.nx);
      const int y0 = CellIndex(a.y - grid.lo.y, grid.ny), y1 = CellIndex(b.y - grid.lo.y, grid.ny);
      const int z0 = CellIndex(a.z - grid.lo.z, grid.nz), z1 = CellIndex(b.z - grid.lo.z, grid.nz);
      for (int cx = x0; cx <= x1; ++cx)
        for (int cy = y0; cy <= y1; ++cy)
          for (int cz = z0; cz <= z1; ++cz)
            lists[(static_cast<std::size_t>(cz) * grid.ny + cy) * grid.nx + cx].push_back(
                (static_cast<std::int64_t>(wi) << kKeyShift) | static_cast<std::int64_t>(ti));
    }
  }
  grid.start.assign(cells + 1, 0);
  grid.items.clear();
  grid.items.reserve(total * 4);
  for (std::size_t c = 0; c < cells; ++c) {
    grid.start[c] = static_cast<std::int32_t>(grid.items.size());
    grid.items.insert(grid.items.end(), lists[c].begin(), lists[c].end());
  }
  grid.start[cells] = static_cast<std::int32_t>(grid.items.size());
}

void DemEngine::Impl::BuildMeshCandidates(double angle) {
  const std::size_t np = n();
  s.mesh_candidates_offset.assign(np + 1, 0);
  s.mesh_candidates.clear();
  if (!has_mesh) return;
  const double c = std::cos(angle), sn = std::sin(angle);
  std::int64_t total_items = 0;
  for (std::size_t i = 0; i < np; ++i) {
    s.mesh_candidates_offset[i] = static_cast<std::int32_t>(s.mesh_candidates.size());
    const Vec3 p = RotateZ(s.x[i], c, -sn);  // wall frame
    const double reach = s.radius[i] + opt.skin_m;
    const int x0 = CellIndex(p.x - reach - grid.lo.x, grid.nx), x1 = CellIndex(p.x + reach - grid.lo.x, grid.nx);
    const int y0 = CellIndex(p.y - reach - grid.lo.y, grid.ny), y1 = CellIndex(p.y + reach - grid.lo.y, grid.ny);
    const int z0 = CellIndex(p.z - reach - grid.lo.z, grid.nz), z1 = CellIndex(p.z + reach - grid.lo.z, grid.nz);
    stamp_keys.clear();
    for (int cz = z0; cz <= z1; ++cz)
      for (int cy = y0; cy <= y1; ++cy)
        for (int cx = x0; cx <= x1; ++cx) {
          const std::size_t cell = (static_cast<std::size_t>(cz) * grid.ny + cy) * grid.nx + cx;
          for (std::int32_t k = grid.start[cell]; k < grid.start[cell + 1]; ++k) stamp_keys.push_back(grid.items[k]);
        }
    std::sort(stamp_keys.begin(), stamp_keys.end());
    stamp_keys.erase(std::unique(stamp_keys.begin(), stamp_keys.end()), stamp_keys.end());
    total_items += static_cast<std::int64_t>(stamp_keys.size());
    for (std::int64_t key : stamp_keys) {
      const auto& t = Triangle(key);
      TriangleRegion region;
      const Vec3 q = ClosestOnTriangle(p, t[0], t[1], t[2], &region);
      if (Norm2(q - p) <= reach * reach) s.mesh_candidates.push_back(static_cast<std::int32_t>(key));
    }
    (void)total_items;
  }
  s.mesh_candidates_offset[np] = static_cast<std::int32_t>(s.mesh_candidates.size());
}

void DemEngine::Impl::BuildNeighbours(double angle) { BuildNeighbours(0, 1, nullptr, angle); }

void DemEngine::Impl::BuildNeighbours(int tid, int threads, YieldingBarrier* barrier, double angle) {
  auto sync = [&]() {
    if (barrier != nullptr) barrier->Wait();
  };
  if (tid == 0) {
    if (opt.sort_every_rebuilds > 0 && s.rebuilds % opt.sort_every_rebuilds == 0) SortBySpace();
    BinParticles(threads);
  }
  sync();
  const std::size_t np = n();
  const std::size_t i0 = nb.start[tid], i1 = nb.start[tid + 1];
  FindPairs(i0, i1, nb.part_i[tid], nb.part_j[tid], nb.mine[tid]);
  sync();
  if (tid == 0) {
    std::size_t total = 0;
    for (int t = 0; t < threads; ++t) {
      nb.offset[t] = total;
      total += nb.part_i[t].size();
    }
    nb.new_i.resize(total);
    nb.new_j.resize(total);
    nb.new_h.resize(total);
  }
  sync();
  CarryHistory(nb.part_i[tid], nb.part_j[tid], nb.offset[tid]);
  sync();
  if (tid != 0) return;
  s.pair_i.swap(nb.new_i);
  s.pair_j.swap(nb.new_j);
  s.pair_history.swap(nb.new_h);
  s.x_ref = s.x;
  if (has_mesh) {
    const double c = std::cos(angle), sn = std::sin(angle);
    s.x_ref_wall.resize(np);
    for (std::size_t i = 0; i < np; ++i) s.x_ref_wall[i] = RotateZ(s.x[i], c, -sn);
    BuildMeshCandidates(angle);
  } else {
    s.x_ref_wall.clear();
    s.mesh_candidates_offset.assign(np + 1, 0);
    s.mesh_candidates.clear();
  }
  ++s.rebuilds;
  neighbours_valid = true;
  SplitStepWork(threads_used);
}

// The cells of the particles: cells of at least 2 R_max + skin over their bounding box, the cell
// of each particle (nb.cell_of) and each cell's first entry in cell order (nb.cell_start).
void DemEngine::Impl::PlaceInCells() {
  const std::size_t np = n();
  max_radius = 0.0;
  for (double r : s.radius) max_radius = std::max(max_radius, r);
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const auto& p : s.x) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  double cell = 2.0 * max_radius + opt.skin_m;
  const Vec3 ext = hi - lo;
  while ((ext.x / cell + 1) * (ext.y / cell + 1) * (ext.z / cell + 1) > 4.0 * static_cast<double>(np) + 1e5)
    cell *= 1.5;
  nb.lo = lo;
  nb.cell = cell;
  nb.nx = static_cast<int>(ext.x / cell) + 1;
  nb.ny = static_cast<int>(ext.y / cell) + 1;
  nb.nz = static_cast<int>(ext.z / cell) + 1;
  const std::size_t cells = static_cast<std::size_t>(nb.nx) * nb.ny * nb.nz;
  // Counting sort by cell, particles in index order within a cell: each cell's particles, their
  // positions and radii lie contiguous for the search, with no list to chase.
  nb.cell_start.assign(cells + 1, 0);
  nb.cell_of.resize(np);
  for (std::size_t i = 0; i < np; ++i) {
    const int cx = std::min(nb.nx - 1, static_cast<int>((s.x[i].x - lo.x) / cell));
    const int cy = std::min(nb.ny - 1, static_cast<int>((s.x[i].y - lo.y) / cell));
    const int cz = std::min(nb.nz - 1, static_cast<int>((s.x[i].z - lo.z) / cell));
    const std::size_t c = (static_cast<std::size_t>(cz) * nb.ny + cy) * nb.nx + cx;
    nb.cell_of[i] = static_cast<std::int32_t>(c);
    ++nb.cell_start[c + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) nb.cell_start[c + 1] += nb.cell_start[c];
}

// The cell list of the particles (master): the particles sorted by cell (in index order within a
// cell).
void DemEngine::Impl::BinParticles(int threads) {
  const std::size_t np = n();
  nb.part_i.resize(threads);
  nb.part_j.resize(threads);
  nb.mine.resize(threads);
  nb.offset.resize(threads);
  PlaceInCells();
  nb.fill.assign(nb.cell_start.begin(), nb.cell_start.end() - 1);
  nb.sorted_index.resize(np);
  nb.sorted_x.resize(np);
  nb.sorted_r.resize(np);
  for (std::size_t i = 0; i < np; ++i) {
    const std::int32_t k = nb.fill[static_cast<std::size_t>(nb.cell_of[i])]++;
    nb.sorted_index[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(i);
    nb.sorted_x[static_cast<std::size_t>(k)] = s.x[i];
    nb.sorted_r[static_cast<std::size_t>(k)] = s.radius[i];
  }
  // Particle i walks the 27 cells around it and keeps its partners j > i, so equal ranges of i
  // are not equal work: weigh i by the mean pairs per particle (the walk) plus 0.6 x its pairs in
  // the last list (callgrind, paper drum: the walk ~60 % of the search). The list itself does not
  // depend on the split.
  nb.start.assign(static_cast<std::size_t>(threads) + 1, np);
  nb.start[0] = 0;
  if (threads > 1) {
    nb.occupancy.assign(np, 0);
    for (std::int32_t i : s.pair_i)
      if (static_cast<std::size_t>(i) < np) ++nb.occupancy[static_cast<std::size_t>(i)];
    const double walk = static_cast<double>(s.pair_i.size()) / static_cast<double>(std::max<std::size_t>(np, 1)) + 1.0;
    const double total = walk * static_cast<double>(np) + 0.6 * static_cast<double>(s.pair_i.size());
    double done = 0.0;
    int t = 1;
    for (std::size_t i = 0; i < np && t < threads; ++i) {
      while (t < threads && done >= total * t / threads) nb.start[t++] = i;
      done += walk + 0.6 * nb.occupancy[i];
    }
  }
}

// The pairs (i, j > i) of particles i in [i0, i1), sorted.
void DemEngine::Impl::FindPairs(std::size_t i0, std::size_t i1, std::vector<std::int32_t>& out_i,
                                 std::vector<std::int32_t>& out_j, std::vector<std::int32_t>& mine) const {
  out_i.clear();
  out_j.clear();
  if (n() < 2) return;
  const int nx = nb.nx, ny = nb.ny, nz = nb.nz;
  for (std::size_t i = i0; i < i1; ++i) {
    const std::size_t c = static_cast<std::size_t>(nb.cell_of[i]);
    const int cx = static_cast<int>(c % nx), cy = static_cast<int>((c / nx) % ny),
              cz = static_cast<int>(c / (static_cast<std::size_t>(nx) * ny));
    mine.clear();
    const Vec3 xi = s.x[i];
    const double ri = s.radius[i];
    // The three cells of a row (dx = -1, 0, 1) are contiguous in the sorted arrays.
    const int x_lo = std::max(cx - 1, 0), x_hi = std::min(cx + 1, nx - 1);
    for (int dz = -1; dz <= 1; ++dz) {
      const int z = cz + dz;
      if (z < 0 || z >= nz) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int y = cy + dy;
        if (y < 0 || y >= ny) continue;
        const std::size_t row = (static_cast<std::size_t>(z) * ny + y) * nx;
        const std::int32_t k_end = nb.cell_start[row + x_hi + 1];
        for (std::int32_t k = nb.cell_start[row + x_lo]; k < k_end; ++k) {
          const std::int32_t j = nb.sorted_index[static_cast<std::size_t>(k)];
          if (static_cast<std::size_t>(j) <= i) continue;
          const double reach = ri + nb.sorted_r[static_cast<std::size_t>(k)] + opt.skin_m;
          if (Norm2(nb.sorted_x[static_cast<std::size_t>(k)] - xi) < reach * reach) mine.push_back(j);
        }
      }
    }
    std::sort(mine.begin(), mine.end());
    for (std::int32_t j : mine) {
      out_i.push_back(static_cast<std::int32_t>(i));
      out_j.push_back(j);
    }
  }
}

// Copies a thread's pairs into the new list at `offset` with the history of the old list (both
// sorted by (i, j)); a pair not listed before starts without history.
void DemEngine::Impl::CarryHistory(const std::vector<std::int32_t>& pi, const std::vector<std::int32_t>& pj,
                                    std::size_t offset) {
  const std::size_t no = s.pair_i.size();
  auto before = [&](std::size_t o, std::int32_t i, std::int32_t j) {
    return s.pair_i[o] < i || (s.pair_i[o] == i && s.pair_j[o] < j);
  };
  std::size_t o = 0;
  if (!pi.empty()) {
    // First old pair not before this range's first pair.
    std::size_t lo = 0, hi = no;
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (before(mid, pi[0], pj[0])) lo = mid + 1;
      else hi = mid;
    }
    o = lo;
  }
  for (std::size_t k = 0; k < pi.size(); ++k) {
    while (o < no && before(o, pi[k], pj[k])) ++o;
    nb.new_i[offset + k] = pi[k];
    nb.new_j[offset + k] = pj[k];
    nb.new_h[offset + k] =
        (o < no && s.pair_i[o] == pi[k] && s.pair_j[o] == pj[k]) ? s.pair_history[o] : ContactHistory{};
  }
}

}  // namespace drumlab::solver
