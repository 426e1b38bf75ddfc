// DEM engine: neighbour search, the step's phases (integration, particle-particle and wall
// contacts through the contact model chosen by name, checks) and the energy bookkeeping. The
// contact law itself lives in solver/src/contact/, one file per sub-model.
#include "engine.h"

#include <omp.h>
#include <sched.h>

#include <atomic>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <numeric>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "drumlab/core/errors.h"
#include "contact/registry.h"
#include "contact_law.h"
#include "dem_internal.h"

namespace drumlab::solver {

using internal::ClosestOnTriangle;
using contact::ContactConst;
using internal::TriangleRegion;

namespace {

constexpr std::int64_t kKeyShift = 24;  // key = wall << 24 | triangle
// 1 - 1e-12: fl(a / b) > m implies a > kRatioGuard * fl(m * b) (two roundings of 2^-53 each).
constexpr double kRatioGuard = 1.0 - 1e-12;

// Per-thread scratch, padded so threads do not share cache lines for the scalars.
struct alignas(64) ThreadScalars {
  std::array<double, kMechanisms * kPartners> dissipated{};
  std::array<double, kMechanisms> wall_share{};
  double input_work = 0.0;
  double max_ratio = 0.0;  // particle-particle overlap / radius
  int max_ratio_particle = -1;
  double max_ratio_wall = 0.0;
  int max_ratio_particle_wall = -1;
  double max_disp2 = 0.0;
  int fail_particle = -1;
  BlowUpCause fail_cause = BlowUpCause::kNotFinite;  // of fail_particle
};

// What one thread's particle-particle contacts add to a particle in a step: force, torque and
// heat per mechanism, side by side so a contact touches one cache line per partner.
struct PairAccumulator {
  Vec3 f, t;
  std::array<double, kMechanisms> heat{};
};

struct ThreadForces {
  std::vector<PairAccumulator> acc;  // per particle
};

struct WallHit {
  std::int64_t key = -1;
  int wall = 0;
  Vec3 normal;  // from the particle centre towards the wall (lab frame)
  Vec3 point;   // contact point (lab frame)
  double overlap = 0.0;
};

inline Vec3 RotateZ(Vec3 a, double c, double s) { return {c * a.x - s * a.y, s * a.x + c * a.y, a.z}; }

// A barrier that spins briefly and then yields the core. OpenMP's barrier spins for a long time
// (GOMP_SPINCOUNT), which on a shared machine with more runnable threads than cores costs a time
// slice per barrier; yielding keeps an oversubscribed run near the one-thread speed while an idle
// machine still sees a spinning barrier.
class YieldingBarrier {
 public:
  explicit YieldingBarrier(int threads) : threads_(threads) {}
  void Wait() {
    if (threads_ == 1) return;
    const int gen = generation_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) == threads_ - 1) {
      arrived_.store(0, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_release);
      return;
    }
    for (int spin = 0; generation_.load(std::memory_order_acquire) == gen; ++spin) {
      if (spin < 2000) {
        __builtin_ia32_pause();
      } else {
        sched_yield();
      }
    }
  }

 private:
  const int threads_;
  std::atomic<int> arrived_{0};
  std::atomic<int> generation_{0};
};

struct MeshHit {
  std::int64_t key;
  Vec3 q;
  double d2;
  bool face;
};
constexpr int kMaxMeshHits = 32;

// Per-thread scratch for the wall loop, allocated once: arrays of Vec3-holding structs on the
// stack would be zeroed for every particle and step.
struct WallScratch {
  WallHit hits[kWallSlots];
  ContactHistory new_hist[kWallSlots];
  MeshHit mesh[kMaxMeshHits];
};

}  // namespace

struct DemEngine::Impl {
  EngineOptions opt;
  std::vector<WallSpec> walls;
  EngineState s;
  EngineState checkpoint;
  bool checkpoint_valid = false;
  bool neighbours_valid = false;
  std::vector<Vec3> vp, wp;  // velocity estimates at the force evaluation
  std::vector<ThreadForces> buffers;
  std::vector<ThreadScalars> scalars;
  // contact constants per material pair and per (particle material, wall)
  std::vector<ContactConst> pp_const;  // [mi * nm + mj]
  std::vector<ContactConst> pw_const;  // [mi * nw + wall]
  int nm = 0;
  // The contact model resolved from the option names, and the step phases instantiated for it.
  contact::ResolvedContactModel model;
  struct StepThread;
  using Phase = void (Impl::*)(StepThread&);
  Phase pair_forces[2] = {nullptr, nullptr};  // [uniform]: one radius and material, or any
  Phase pair_phase = nullptr;                  // the one of this Step call
  Phase walls_kick_checks[2] = {nullptr, nullptr};  // [has_mesh]
  Phase walls_phase = nullptr;                        // the one of this Step call
  double (*elastic_force)(double e_star, double r_eff, double delta) = nullptr;
  double (*elastic_energy)(double e_star, double r_eff, double delta) = nullptr;
  // 1/m, 1/I, dt/(2m), dt/(2I) per particle, refreshed at each Step call.
  std::vector<double> inv_mass, inv_inertia, half_dt_inv_mass, half_dt_inv_inertia;
  double max_radius = 0.0;
  bool has_mesh = false;
  // mesh triangle grid in the wall frame
  struct MeshGrid {
    Vec3 lo;
    double cell = 1.0;
    int nx = 0, ny = 0, nz = 0;
    std::vector<std::int32_t> start;  // nx*ny*nz + 1
    std::vector<std::int64_t> items;  // wall << 24 | tri
  } grid;
  std::vector<std::uint32_t> stamp;
  std::uint32_t stamp_value = 0;
  std::vector<std::int64_t> stamp_keys;
  // An analytic wall at the current angle: a plane (point p, unit normal n towards the
  // particles, lab frame) or a cylinder about the z axis.
  struct AnalyticWall {
    bool plane = true;
    int index = 0;          // in `walls`
    std::int64_t key = 0;   // index << kKeyShift
    Vec3 p, n;
    double radius_m = 0.0;
  };
  // Wall geometry at the current angle, one copy per thread (threads run a step apart at most).
  struct WallFrame {
    double cos_a = 1.0, sin_a = 0.0;
    std::vector<AnalyticWall> analytic;  // in wall order
  };
  std::vector<WallFrame> frames;
  std::vector<WallScratch> scratch;
  bool uniform = false;  // one radius and one material: pair constants precomputed
  double uniform_r_eff = 0.0, uniform_m_eff = 0.0, uniform_sqrt_r_eff = 0.0;
  EngineTimings timings;
  int threads_used = 1;     // ThreadsFor(particle count), set by EnsureBuffers
  int threads_logged = -1;  // the last choice written to the log

  explicit Impl(EngineOptions o) : opt(std::move(o)) {
    if (opt.threads < 1) opt.threads = 1;
    ResolveContactModel();
    nm = static_cast<int>(opt.materials.size());
    if (nm == 0) throw UsageError("DemEngine: no materials given");
    for (auto& h : s.heat_J) h.clear();
    BuildPairConstants();
  }

  ContactConst MakeConst(const Material& a, const Material& b, const PairCoefficients& pc, bool wall) const {
    ContactConst c;
    c.e_star = EffectiveYoung(a.youngs_modulus_Pa, a.poisson_ratio, b.youngs_modulus_Pa, b.poisson_ratio);
    c.g_star = EffectiveShear(a.youngs_modulus_Pa, a.poisson_ratio, b.youngs_modulus_Pa, b.poisson_ratio);
    c.damp = contact::DampingCoefficient(model, pc.restitution);
    c.mu_s = std::max(pc.static_friction, pc.dynamic_friction);
    c.mu_d = pc.dynamic_friction;
    c.mu_r = pc.rolling_friction;
    c.friction_decay_s_m = opt.friction_decay_s_m;
    c.ct_ratio = std::sqrt(4.0 * c.g_star / c.e_star);
    if (opt.partition == "conductivity") {
      c.share_i = a.conductivity_W_mK / (a.conductivity_W_mK + b.conductivity_W_mK);
    } else {
      c.share_i = 0.5;
    }
    (void)wall;
    return c;
  }

  void BuildPairConstants() {
    pp_const.assign(static_cast<std::size_t>(nm * nm), {});
    for (int a = 0; a < nm; ++a)
      for (int b = 0; b < nm; ++b)
        pp_const[a * nm + b] = MakeConst(opt.materials[a], opt.materials[b], opt.particle_particle, false);
    const int nw = static_cast<int>(walls.size());
    pw_const.assign(static_cast<std::size_t>(nm * std::max(nw, 1)), {});
    for (int a = 0; a < nm; ++a)
      for (int w = 0; w < nw; ++w)
        pw_const[a * nw + w] =
            MakeConst(opt.materials[a], opt.materials[walls[w].material], opt.particle_wall, true);
  }

  std::size_t n() const { return s.x.size(); }

  // Threads that pay (issue 26): a second thread costs two barriers per step and the force
  // buffers' cache lines moving between the cores, about as much as the contact work of ~1,500
  // particles of the paper's bed on this project's 2-core machine (idle, main a523709: 800
  // particles ran at 0.84x on 2 threads, 8,000 at 1.42x). So a step runs on at most one thread per
  // min_particles_per_thread particles, and never more than requested.
  int ThreadsFor(std::size_t np) const {
    if (opt.min_particles_per_thread <= 0) return opt.threads;
    const std::size_t paying = np / static_cast<std::size_t>(opt.min_particles_per_thread);
    return static_cast<int>(std::clamp<std::size_t>(paying, 1, static_cast<std::size_t>(opt.threads)));
  }

  void EnsureBuffers() {
    const std::size_t np = n();
    threads_used = ThreadsFor(np);
    if (threads_used != threads_logged && np > 0) {
      threads_logged = threads_used;
      if (threads_used < opt.threads) {
        spdlog::info("DEM engine: {} of the {} requested threads for {} particles (a thread pays from {} particles "
                     "each: EngineOptions::min_particles_per_thread)",
                     threads_used, opt.threads, np, opt.min_particles_per_thread);
      } else {
        spdlog::info("DEM engine: {} thread(s) for {} particles", threads_used, np);
      }
    }
    const int nt = threads_used;
    if (static_cast<int>(buffers.size()) != nt || (nt > 0 && buffers[0].acc.size() != np)) {
      buffers.assign(nt, {});
      for (auto& b : buffers) b.acc.assign(np, {});
    }
    scalars.assign(2 * static_cast<std::size_t>(nt), {});
    vp.resize(np);
    wp.resize(np);
    for (auto& h : s.heat_J) h.resize(np, 0.0);
    s.dissipated_J.resize(np, 0.0);
    s.wall_key.resize(np * kWallSlots, -1);
    s.wall_history.resize(np * kWallSlots);
    stamp.resize(std::max<std::size_t>(stamp.size(), 1));
  }

  // ---- neighbour search ------------------------------------------------------------------
  void BuildMeshGrid() {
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

  int CellIndex(double offset, int count) const {
    const int c = static_cast<int>(std::floor(offset / grid.cell));
    return std::clamp(c, 0, count - 1);
  }

  const std::array<Vec3, 3>& Triangle(std::int64_t key) const {
    return walls[key >> kKeyShift].mesh.triangles[key & ((std::int64_t{1} << kKeyShift) - 1)];
  }

  void BuildMeshCandidates(double angle) {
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

  // The neighbour list: pairs (i < j) within R_i + R_j + skin, sorted by (i, j), with the contact
  // history of the pairs already listed carried over. The threads of a step share the work (each
  // searches and carries over the pairs of its own range of i; the ranges are concatenated in
  // order), so the list is the same for any thread count; `barrier` is null for one thread. The
  // arrays are kept between builds and swapped with the state's: no allocation once they have
  // grown.
  struct NeighbourBuild {
    Vec3 lo;
    double cell = 1.0;
    int nx = 1, ny = 1, nz = 1;
    std::vector<std::int32_t> head, next, cell_of;
    std::vector<std::vector<std::int32_t>> part_i, part_j, mine;  // per thread
    std::vector<std::size_t> offset;                               // per thread, into the new list
    std::vector<std::size_t> start;  // thread t searches the partners of i in [start[t], start[t + 1])
    std::vector<std::int32_t> occupancy;  // pairs of particle i in the last list
    std::vector<std::int32_t> new_i, new_j;
    std::vector<ContactHistory> new_h;
  } nb;

  void BuildNeighbours(double angle) { BuildNeighbours(0, 1, nullptr, angle); }

  void BuildNeighbours(int tid, int threads, YieldingBarrier* barrier, double angle) {
    auto sync = [&]() {
      if (barrier != nullptr) barrier->Wait();
    };
    const std::size_t np = n();
    if (tid == 0) BinParticles(threads);
    sync();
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
  }

  // The cell list of the particles (master): cells of at least 2 R_max + skin, linked lists in
  // particle order.
  void BinParticles(int threads) {
    const std::size_t np = n();
    max_radius = 0.0;
    for (double r : s.radius) max_radius = std::max(max_radius, r);
    nb.part_i.resize(threads);
    nb.part_j.resize(threads);
    nb.mine.resize(threads);
    nb.offset.resize(threads);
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
    nb.head.assign(cells, -1);
    nb.next.resize(np);
    nb.cell_of.resize(np);
    for (std::size_t i = np; i-- > 0;) {
      const int cx = std::min(nb.nx - 1, static_cast<int>((s.x[i].x - lo.x) / cell));
      const int cy = std::min(nb.ny - 1, static_cast<int>((s.x[i].y - lo.y) / cell));
      const int cz = std::min(nb.nz - 1, static_cast<int>((s.x[i].z - lo.z) / cell));
      const std::size_t c = (static_cast<std::size_t>(cz) * nb.ny + cy) * nb.nx + cx;
      nb.cell_of[i] = static_cast<std::int32_t>(c);
      nb.next[i] = nb.head[c];
      nb.head[c] = static_cast<std::int32_t>(i);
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
  void FindPairs(std::size_t i0, std::size_t i1, std::vector<std::int32_t>& out_i, std::vector<std::int32_t>& out_j,
                 std::vector<std::int32_t>& mine) const {
    out_i.clear();
    out_j.clear();
    if (n() < 2) return;
    const int nx = nb.nx, ny = nb.ny, nz = nb.nz;
    for (std::size_t i = i0; i < i1; ++i) {
      const std::size_t c = static_cast<std::size_t>(nb.cell_of[i]);
      const int cx = static_cast<int>(c % nx), cy = static_cast<int>((c / nx) % ny),
                cz = static_cast<int>(c / (static_cast<std::size_t>(nx) * ny));
      mine.clear();
      for (int dz = -1; dz <= 1; ++dz) {
        const int z = cz + dz;
        if (z < 0 || z >= nz) continue;
        for (int dy = -1; dy <= 1; ++dy) {
          const int y = cy + dy;
          if (y < 0 || y >= ny) continue;
          for (int dx = -1; dx <= 1; ++dx) {
            const int x = cx + dx;
            if (x < 0 || x >= nx) continue;
            for (std::int32_t j = nb.head[(static_cast<std::size_t>(z) * ny + y) * nx + x]; j >= 0; j = nb.next[j]) {
              if (static_cast<std::size_t>(j) <= i) continue;
              const double reach = s.radius[i] + s.radius[j] + opt.skin_m;
              if (Norm2(s.x[j] - s.x[i]) < reach * reach) mine.push_back(j);
            }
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
  void CarryHistory(const std::vector<std::int32_t>& pi, const std::vector<std::int32_t>& pj, std::size_t offset) {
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

  // ---- the step -----------------------------------------------------------------------------
  void PrepareWalls(double angle, WallFrame& wf) const {
    wf.cos_a = std::cos(angle);
    wf.sin_a = std::sin(angle);
    wf.analytic.clear();  // keeps its capacity: no allocation after the first step
    for (std::size_t w = 0; w < walls.size(); ++w) {
      const WallSpec& spec = walls[w];
      if (spec.kind == WallSpec::Kind::kMesh) continue;
      AnalyticWall a;
      a.plane = spec.kind == WallSpec::Kind::kPlane;
      a.index = static_cast<int>(w);
      a.key = static_cast<std::int64_t>(w) << kKeyShift;
      if (a.plane) {
        a.n = RotateZ(spec.normal, wf.cos_a, wf.sin_a);
        a.p = RotateZ(spec.point, wf.cos_a, wf.sin_a);
      } else {
        a.radius_m = spec.radius_m;
      }
      wf.analytic.push_back(a);
    }
  }

  void PrepareUniform() {
    uniform = !s.x.empty();
    for (std::size_t i = 1; i < s.x.size() && uniform; ++i)
      uniform = s.radius[i] == s.radius[0] && s.material[i] == s.material[0] && s.mass[i] == s.mass[0];
    if (uniform) {
      uniform_r_eff = s.radius[0] * s.radius[0] / (s.radius[0] + s.radius[0]);
      uniform_m_eff = s.mass[0] * s.mass[0] / (s.mass[0] + s.mass[0]);
      uniform_sqrt_r_eff = std::sqrt(uniform_r_eff);
    }
  }

  // Wall hits of particle i at the current positions (lab frame), in wall order (the order of
  // the history slots and of the force sums). Analytic walls are read from the frame's compact
  // table; kMesh adds the mesh candidates of the last build.
  template <bool kMesh>
  [[gnu::always_inline]] inline int FindWallHits(std::size_t i, const WallFrame& wf, WallHit* hits, int capacity,
                                                 MeshHit* mesh_scratch) const {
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
      const Vec3 p = RotateZ(x, cos_a, -sin_a);
      MeshHit* local = mesh_scratch;
      int nl = 0;
      for (std::int32_t k = s.mesh_candidates_offset[i]; k < s.mesh_candidates_offset[i + 1]; ++k) {
        const std::int64_t key = s.mesh_candidates[k];
        const auto& t = Triangle(key);
        TriangleRegion region;
        const Vec3 q = ClosestOnTriangle(p, t[0], t[1], t[2], &region);
        const double d2 = Norm2(q - p);
        if (d2 >= r * r || d2 <= 0 || nl >= kMaxMeshHits) continue;
        local[nl++] = {key, q, d2, region == TriangleRegion::kFace};
      }
      // Edge and vertex hits of a wall with a face hit are the same contact seen from a neighbour;
      // edge/vertex hits at the same point (shared edges, fan centres) count once.
      for (int a = 0; a < nl; ++a) {
        const int wall_a = static_cast<int>(local[a].key >> kKeyShift);
        bool keep = true;
        if (!local[a].face) {
          for (int b = 0; b < nl && keep; ++b) {
            if (b == a || (local[b].key >> kKeyShift) != wall_a) continue;
            if (local[b].face) keep = false;
            else if (b < a && Norm2(local[b].q - local[a].q) <= 1e-18 + 1e-12 * local[a].d2) keep = false;
          }
        }
        if (!keep || count >= capacity) continue;
        const double d = std::sqrt(local[a].d2);
        const Vec3 nw = (1.0 / d) * (local[a].q - p);
        hits[count++] = {local[a].key, wall_a, RotateZ(nw, cos_a, sin_a), RotateZ(local[a].q, cos_a, sin_a), r - d};
      }
      return count;
    }
  }
  int FindWallHits(std::size_t i, const WallFrame& wf, WallHit* hits, int capacity, MeshHit* mesh_scratch) const {
    return has_mesh ? FindWallHits<true>(i, wf, hits, capacity, mesh_scratch)
                    : FindWallHits<false>(i, wf, hits, capacity, mesh_scratch);
  }

  // Energy stored in a contact's springs (normal model plus the Mindlin spring).
  double SpringEnergy(const ContactConst& c, double r_eff, const ContactHistory& h) const {
    if (h.overlap_m <= 0.0) return 0.0;
    return elastic_energy(c.e_star, r_eff, h.overlap_m) + h.tangential_energy_J;
  }

  // ---- contact model --------------------------------------------------------------------------
  // Resolves the option names through the registry and instantiates the contact phases for the
  // chosen combination; an unknown name is a UsageError naming the key and the known names.
  void ResolveContactModel() {
    contact::ContactModelChoice names;
    names.normal = opt.normal;
    names.damping = opt.damping;
    names.friction = opt.friction;
    names.rolling = opt.rolling;
    names.rolling_lever_arm = opt.rolling_lever_arm;
    std::string reason;
    if (!contact::ResolveContactModel(names, &model, &reason)) throw UsageError("DemEngine: " + reason);
    contact::WithContactModel(model, [&]<class Model>() {
      pair_forces[0] = &Impl::PairForces<Model, false>;
      pair_forces[1] = &Impl::PairForces<Model, true>;
      walls_kick_checks[0] = &Impl::WallsKickChecks<Model, false>;
      walls_kick_checks[1] = &Impl::WallsKickChecks<Model, true>;
      elastic_force = &Model::Normal::ElasticForce;
      elastic_energy = &Model::Normal::ElasticEnergy;
    });
  }

  // ---- the step's phases ----------------------------------------------------------------------
  // What one thread of Step carries from phase to phase.
  struct StepThread {
    int tid = 0;
    ThreadForces* buf = nullptr;
    WallFrame* wf = nullptr;
    WallScratch* scratch = nullptr;
    ThreadScalars* sc = nullptr;  // this step's scalars
    YieldingBarrier* barrier = nullptr;
    double lap_start = 0.0;
    // The master thread's phase clock: Lap adds the time since the last lap to `*phase`.
    void StartLap() {
      if (tid == 0) lap_start = omp_get_wtime();
    }
    void Lap(double* phase) {
      if (tid != 0) return;
      const double now = omp_get_wtime();
      *phase += now - lap_start;
      lap_start = now;
    }
  };
  // Constants of one Step call.
  struct StepConstants {
    double dt = 0.0, half = 0.0;
    Vec3 g;
    double omega = 0.0;
    Vec3 wall_spin;  // the walls' spin as the rolling resistance sees it
    int nw = 0;
    bool contain = false;
    double half_skin2 = 0.0;
    int threads = 1;
  } cst;
  // Progress of one Step call (steps booked, the failing step).
  struct StepRun {
    std::int64_t steps = 0;
    std::int64_t first_step = 0;
    std::int64_t completed = 0;  // steps whose bookkeeping is done
    std::int64_t failed_step = -1;
    bool failure = false;
    double start_wall = 0.0;
    double neighbour_before = 0.0;
  } run;

  // Lists, buffers, constants and the first checkpoint before the step loop.
  void PrepareStep(std::int64_t steps) {
    EnsureBuffers();
    if (!neighbours_valid) {
      max_radius = 0.0;
      for (double r : s.radius) max_radius = std::max(max_radius, r);
      BuildMeshGrid();
      BuildNeighbours(s.wall_angle_rad);
    }
    PrepareUniform();
    pair_phase = pair_forces[uniform ? 1 : 0];
    walls_phase = walls_kick_checks[has_mesh ? 1 : 0];
    const std::size_t np = n();
    const double half = 0.5 * opt.time_step_s;
    inv_mass.resize(np);
    inv_inertia.resize(np);
    half_dt_inv_mass.resize(np);
    half_dt_inv_inertia.resize(np);
    for (std::size_t i = 0; i < np; ++i) {
      inv_mass[i] = 1.0 / s.mass[i];
      inv_inertia[i] = 1.0 / s.inertia[i];
      half_dt_inv_mass[i] = half / s.mass[i];
      half_dt_inv_inertia[i] = half / s.inertia[i];
    }
    if (!checkpoint_valid) {
      checkpoint = s;
      checkpoint_valid = true;
    }
    cst.dt = opt.time_step_s;
    cst.half = half;
    cst.g = opt.gravity_m_s2;
    cst.omega = s.wall_omega_rad_s;
    cst.wall_spin = {0.0, 0.0, opt.wall_rotation_in_rolling ? s.wall_omega_rad_s : 0.0};
    cst.nw = static_cast<int>(walls.size());
    cst.contain = opt.contain_radius_m > 0;
    cst.half_skin2 = 0.25 * opt.skin_m * opt.skin_m;
    cst.threads = threads_used;
    run = {};
    run.steps = steps;
    run.first_step = s.step;
    run.start_wall = omp_get_wtime();
    run.neighbour_before = timings.neighbour_s;
    frames.resize(cst.threads);
    scratch.resize(cst.threads);
    for (auto& q : scalars) q = {};
  }

  StepThread ThreadContext(int tid, YieldingBarrier* barrier) {
    StepThread th;
    th.tid = tid;
    th.buf = &buffers[tid];
    th.wf = &frames[tid];
    th.scratch = &scratch[tid];
    th.barrier = barrier;
    return th;
  }

  // The scalars of step k on thread tid (two sets, by parity: a step's are read during the next).
  ThreadScalars& Scalars(std::int64_t k, int tid) {
    return scalars[static_cast<std::size_t>(k & 1) * cst.threads + tid];
  }

  // Adds the per-thread scalars of step k to the state; master only.
  void BookStep(std::int64_t k, double angle) {
    for (int t = 0; t < cst.threads; ++t) {
      const ThreadScalars& q = Scalars(k, t);
      for (int idx = 0; idx < kMechanisms * kPartners; ++idx) s.dissipated_total_J[idx] += q.dissipated[idx];
      for (int mech = 0; mech < kMechanisms; ++mech) s.wall_share_J[mech] += q.wall_share[mech];
      s.input_work_J += q.input_work;
      s.max_overlap_ratio = std::max(s.max_overlap_ratio, q.max_ratio);
      s.max_wall_overlap_ratio = std::max(s.max_wall_overlap_ratio, q.max_ratio_wall);
    }
    ++s.step;
    s.time_s = static_cast<double>(s.step) * cst.dt;
    s.wall_angle_rad = angle;
    run.completed = k + 1;
  }

  // True when step k failed a check; the same answer on every thread.
  bool StepFailed(std::int64_t k) {
    for (int t = 0; t < cst.threads; ++t) {
      const ThreadScalars& q = Scalars(k, t);
      if (q.fail_particle >= 0 || q.max_ratio > opt.max_overlap_ratio || q.max_ratio_wall > opt.max_wall_overlap_ratio)
        return true;
    }
    return false;
  }

  // Every checkpoint_every_steps: all threads stop, the master books step k - 1 and copies the
  // state when it passed the checks.
  void CheckpointIfDue(StepThread& th, std::int64_t k, double prev_angle) {
    const std::int64_t every = opt.checkpoint_every_steps;
    if (k == 0 || every <= 0 || (run.first_step + k) % every != 0) return;
    th.barrier->Wait();
    if (th.tid == 0 && !StepFailed(k - 1)) {
      BookStep(k - 1, prev_angle);
      checkpoint = s;
    }
    th.barrier->Wait();
  }

  // Phase A: first half kick and drift (velocity Verlet), and the end-of-step velocity estimate
  // the damping and friction see; same chunks as phase C.
  template <bool kMesh>
  void KickDrift(StepThread& th) {
    const double dt = cst.dt, half = cst.half;
    const WallFrame& wf = *th.wf;
    const std::size_t np = n();
    double max_disp2 = 0.0;
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < np; ++i) {
      const Vec3 a = inv_mass[i] * s.f[i];
      const Vec3 al = inv_inertia[i] * s.t[i];
      s.v[i] += half * a;
      s.w[i] += half * al;
      s.x[i] += dt * s.v[i];
      vp[i] = s.v[i] + half * a;  // estimate of the end-of-step velocity
      wp[i] = s.w[i] + half * al;
      max_disp2 = std::max(max_disp2, Norm2(s.x[i] - s.x_ref[i]));
      if constexpr (kMesh)
        max_disp2 = std::max(max_disp2, Norm2(RotateZ(s.x[i], wf.cos_a, -wf.sin_a) - s.x_ref_wall[i]));
    }
    th.sc->max_disp2 = max_disp2;
  }
  void HalfKickAndDrift(StepThread& th, double angle) {
    PrepareWalls(angle, *th.wf);
    if (has_mesh) {
      KickDrift<true>(th);
    } else {
      KickDrift<false>(th);
    }
  }

  // Rebuilds the neighbour lists when some particle moved more than half the skin since the last
  // build (every thread sees the same displacements, so all take the same branch).
  void UpdateNeighboursIfMoved(StepThread& th, std::int64_t k, double angle) {
    double worst = 0.0;
    for (int t = 0; t < cst.threads; ++t) worst = std::max(worst, Scalars(k, t).max_disp2);
    if (worst <= cst.half_skin2) return;
    const double ta = th.tid == 0 ? omp_get_wtime() : 0.0;
    BuildNeighbours(th.tid, cst.threads, cst.threads > 1 ? th.barrier : nullptr, angle);
    th.barrier->Wait();
    if (th.tid == 0) timings.neighbour_s += omp_get_wtime() - ta;
  }

  // Phase B: particle-particle contacts into this thread's buffer.
  template <class Model, bool kUniform>
  void PairForces(StepThread& th) {
    ThreadForces& buf = *th.buf;
    ThreadScalars sc = *th.sc;  // a local the buffer writes cannot alias; stored back at the end
    const double dt = cst.dt;
    const std::size_t npairs = s.pair_i.size();
    constexpr int kSlide = HeatIndex(Mechanism::kSliding, Partner::kParticleParticle);
    constexpr int kRoll = HeatIndex(Mechanism::kRolling, Partner::kParticleParticle);
    constexpr int kVis = HeatIndex(Mechanism::kViscous, Partner::kParticleParticle);
    [[maybe_unused]] const ContactConst* uniform_const =
        kUniform ? &pp_const[s.material[0] * nm + s.material[0]] : nullptr;
    auto pair_const = [&](std::int32_t i, std::int32_t j) -> const ContactConst& {
      if constexpr (kUniform) return *uniform_const;
      return pp_const[s.material[i] * nm + s.material[j]];
    };
#pragma omp for schedule(static) nowait
    for (std::size_t p = 0; p < npairs; ++p) {
      ContactHistory& h = s.pair_history[p];
      const std::int32_t i = s.pair_i[p], j = s.pair_j[p];
      const Vec3 d = s.x[j] - s.x[i];
      const double dist2 = Norm2(d);
      const double rsum = s.radius[i] + s.radius[j];
      if (dist2 >= rsum * rsum) {
        if (h.overlap_m > 0.0) {
          // The contact opened: the energy left in the tangential spring is lost (friction).
          const double q = h.tangential_energy_J;
          const double si = pair_const(i, j).share_i;
          sc.dissipated[kSlide] += q;
          buf.acc[i].heat[0] += si * q;
          buf.acc[j].heat[0] += (1.0 - si) * q;
          h = {};
        }
        continue;
      }
      const double dist = std::sqrt(dist2);
      const Vec3 nrm = (1.0 / dist) * d;
      const double delta = rsum - dist;
      const double ri = s.radius[i], rj = s.radius[j];
      // The overlap check divides only when the overlap may be the thread's largest so far: the
      // bound below the division's rounding keeps the maximum bit for bit.
      const double r_min = std::min(ri, rj);
      if (delta > kRatioGuard * (sc.max_ratio * r_min)) {
        const double ratio = delta / r_min;
        if (ratio > sc.max_ratio) {
          sc.max_ratio = ratio;
          sc.max_ratio_particle = i;
        }
      }
      const double ai = ri - 0.5 * delta, aj = rj - 0.5 * delta;
      const Vec3 vrel = vp[i] - vp[j] + Cross(ai * wp[i] + aj * wp[j], nrm);
      double r_eff, m_eff, sqrt_r_eff;
      if constexpr (kUniform) {
        r_eff = uniform_r_eff;
        m_eff = uniform_m_eff;
        sqrt_r_eff = uniform_sqrt_r_eff;
      } else {
        r_eff = ri * rj / rsum;
        m_eff = s.mass[i] * s.mass[j] / (s.mass[i] + s.mass[j]);
        sqrt_r_eff = std::sqrt(r_eff);
      }
      const ContactConst& c = pair_const(i, j);
      const contact::ContactForce o = Model::Force(c, sqrt_r_eff, m_eff, delta, nrm, vrel, dt, h);
      PairAccumulator& acc_i = buf.acc[i];
      PairAccumulator& acc_j = buf.acc[j];
      acc_i.f += o.force;
      acc_j.f -= o.force;
      const Vec3 tq = Cross(nrm, o.ft);
      acc_i.t += ai * tq;
      acc_j.t += aj * tq;
      // Rolling: the torque that stops the relative rotation in a step has the reduced inertia.
      contact::RollingResult roll;
      if (Model::Roll(c, Model::Lever::Pair(ri, rj, r_eff), o, wp[i] - wp[j], dt,
                      [&](double sp) { return sp / (dt * (inv_inertia[i] + inv_inertia[j])); }, &roll)) {
        acc_i.t -= roll.torque;
        acc_j.t += roll.torque;
      }
      const double d_roll = roll.d_roll;
      sc.dissipated[kSlide] += o.d_slide;
      sc.dissipated[kRoll] += d_roll;
      sc.dissipated[kVis] += o.d_vis;
      const double si = c.share_i, sj = 1.0 - c.share_i;
      acc_i.heat[0] += si * o.d_slide;
      acc_j.heat[0] += sj * o.d_slide;
      acc_i.heat[1] += si * d_roll;
      acc_j.heat[1] += sj * d_roll;
      acc_i.heat[2] += si * o.d_vis;
      acc_j.heat[2] += sj * o.d_vis;
    }
    *th.sc = sc;
  }

  // Phase C, per particle: the pair forces of every thread's buffer, the wall contacts, the
  // second half kick and the checks (no barrier after: phase A of the next step touches only this
  // thread's particles). The thread's scalars and the particle's dissipated energy are held in
  // locals, which the per-particle arrays written here cannot alias; they take the same additions
  // in the same order as before, so results are bit for bit those of the array updates.
  template <class Model, bool kMesh>
  void WallsKickChecks(StepThread& th) {
    const std::size_t np = n();
    ThreadScalars sc = *th.sc;
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < np; ++i) {
      Vec3 f = s.mass[i] * cst.g;
      Vec3 t{};
      double dissipated = s.dissipated_J[i];
      GatherPairForces(i, f, t, dissipated);
      if (cst.nw > 0) WallContacts<Model, kMesh>(th, sc, i, f, t, dissipated);
      s.dissipated_J[i] = dissipated;
      SecondHalfKick(i, f, t);
      CheckParticle(sc, i);
    }
    *th.sc = sc;
  }

  // Sums particle i's pair forces, torques and heat over the thread buffers and clears them.
  void GatherPairForces(std::size_t i, Vec3& f, Vec3& t, double& dissipated) {
    double heat[kMechanisms];
    for (int mech = 0; mech < kMechanisms; ++mech)
      heat[mech] = s.heat_J[HeatIndex(static_cast<Mechanism>(mech), Partner::kParticleParticle)][i];
    for (int b = 0; b < cst.threads; ++b) {
      PairAccumulator& a = buffers[b].acc[i];
      f += a.f;
      t += a.t;
      a.f = {};
      a.t = {};
      for (int mech = 0; mech < kMechanisms; ++mech) {
        const double q = a.heat[mech];
        if (q != 0.0) {
          heat[mech] += q;
          dissipated += q;
          a.heat[mech] = 0.0;
        }
      }
    }
    for (int mech = 0; mech < kMechanisms; ++mech)
      s.heat_J[HeatIndex(static_cast<Mechanism>(mech), Partner::kParticleParticle)][i] = heat[mech];
  }

  // Wall contacts of particle i with history slots (keys contiguous from slot 0). A particle
  // without a wall contact now or in the last step returns after the geometric tests.
  template <class Model, bool kMesh>
  [[gnu::always_inline]] inline void WallContacts(StepThread& th, ThreadScalars& sc, std::size_t i, Vec3& f, Vec3& t,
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
    ContactHistory* new_hist = ws.new_hist;
    bool matched[kWallSlots] = {};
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
        if (!matched[slot] && (keys[slot] >> kKeyShift) == hits[k2].wall) {
          new_hist[k2] = hist[slot];
          matched[slot] = found[k2] = true;
          break;
        }
      if (!found[k2]) new_hist[k2] = ContactHistory{};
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
      const contact::ContactForce o = Model::Force(c, sqrt_ri, s.mass[i], hit.overlap, hit.normal, vrel, dt,
                                                   new_hist[k2]);
      f += o.force;
      t += arm * Cross(hit.normal, o.ft);
      sc.input_work += Dot(o.force, vw) * dt;
      // Rolling against the wall's spin; the wall's inertia is infinite.
      contact::RollingResult roll;
      if (Model::Roll(c, Model::Lever::Wall(ri), o, wp[i] - cst.wall_spin, dt,
                      [&](double sp) { return sp * s.inertia[i] / dt; }, &roll)) {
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
    for (int slot = 0; slot < old_count; ++slot) {
      if (matched[slot] || hist[slot].overlap_m <= 0.0) continue;
      const double q = hist[slot].tangential_energy_J;
      const int wall = static_cast<int>(keys[slot] >> kKeyShift);
      const double share = pw_const[s.material[i] * nw + wall].share_i;
      sc.dissipated[kIdx[0]] += q;
      heat[0] += share * q;
      dissipated += share * q;
      sc.wall_share[0] += (1.0 - share) * q;
    }
    for (int mech = 0; mech < kMechanisms; ++mech) s.heat_J[kIdx[mech]][i] = heat[mech];
    for (int slot = 0; slot < nh; ++slot) {
      keys[slot] = hits[slot].key;
      hist[slot] = new_hist[slot];
    }
    for (int slot = nh; slot < old_count; ++slot) {
      keys[slot] = -1;
      hist[slot] = {};
    }
  }

  void SecondHalfKick(std::size_t i, Vec3 f, Vec3 t) {
    s.f[i] = f;
    s.t[i] = t;
    s.v[i] += half_dt_inv_mass[i] * f;
    s.w[i] += half_dt_inv_inertia[i] * t;
  }

  // NaN and containment checks of particle i (overlaps are checked where they are computed).
  [[gnu::always_inline]] inline void CheckParticle(ThreadScalars& sc, std::size_t i) const {
    if (sc.fail_particle >= 0) return;
    const Vec3 x = s.x[i];
    const double ri = s.radius[i];
    if (!std::isfinite(x.x + x.y + x.z + s.v[i].x + s.v[i].y + s.v[i].z + s.w[i].x + s.w[i].y + s.w[i].z)) {
      sc.fail_particle = static_cast<int>(i);
      sc.fail_cause = BlowUpCause::kNotFinite;
    } else if (cst.contain) {
      const double rr = opt.contain_radius_m + ri;
      if (x.x * x.x + x.y * x.y > rr * rr || x.z < opt.contain_z_min_m - ri || x.z > opt.contain_z_max_m + ri) {
        sc.fail_particle = static_cast<int>(i);
        sc.fail_cause = BlowUpCause::kLeftDrum;
      }
    }
  }

  // After the loop: the last step (or the failing one) is checked and booked; master only.
  void BookLastStep(double angle, double prev_angle) {
    const std::int64_t steps = run.steps;
    const std::int64_t last = run.failed_step >= 0 ? run.failed_step : steps - 1;
    if (run.failed_step < 0 && StepFailed(last)) run.failed_step = last;
    if (run.completed <= last)
      BookStep(last, run.failed_step >= 0 && run.failed_step < steps - 1 ? prev_angle : angle);
    run.failure = run.failed_step >= 0;
  }

  void FinishTimings() {
    timings.total_s += omp_get_wtime() - run.start_wall;
    // The master's phase-A window contains the rebuilds done in it.
    timings.integrate_s -= timings.neighbour_s - run.neighbour_before;
  }

  // Throws the BlowUpError of the failed step: the particle, the cause and the numbers.
  [[noreturn]] void ThrowBlowUp() const {
    const int par = static_cast<int>(run.failed_step & 1);
    const int nt = cst.threads;
    int p = -1;
    BlowUpCause cause = BlowUpCause::kNotFinite;
    double ratio = 0.0, limit = 0.0;
    bool wall = false;
    for (int t = 0; t < nt && p < 0; ++t) {
      const ThreadScalars& q = scalars[par * nt + t];
      if (q.fail_particle >= 0) {
        p = q.fail_particle;
        cause = q.fail_cause;
      }
    }
    for (int t = 0; t < nt && p < 0; ++t) {
      const ThreadScalars& q = scalars[par * nt + t];
      if (q.max_ratio > opt.max_overlap_ratio) {
        p = q.max_ratio_particle;
        cause = BlowUpCause::kOverlap;
        ratio = q.max_ratio;
        limit = opt.max_overlap_ratio;
      } else if (q.max_ratio_wall > opt.max_wall_overlap_ratio) {
        p = q.max_ratio_particle_wall;
        cause = BlowUpCause::kOverlap;
        ratio = q.max_ratio_wall;
        limit = opt.max_wall_overlap_ratio;
        wall = true;
      }
    }
    std::string what;
    const Vec3 x = s.x[p];
    switch (cause) {
      case BlowUpCause::kNotFinite:
        what = "position, velocity or angular velocity is not finite";
        break;
      case BlowUpCause::kLeftDrum:
        what = fmt::format("left the drum: at ({:.6g}, {:.6g}, {:.6g}) m, radius from the axis {:.6g} m, drum "
                           "radius {:.6g} m, z range [{:.6g}, {:.6g}] m",
                           x.x, x.y, x.z, std::hypot(x.x, x.y), opt.contain_radius_m, opt.contain_z_min_m,
                           opt.contain_z_max_m);
        break;
      case BlowUpCause::kOverlap:
        what = fmt::format("has a {} overlap of {:.3g} % of its radius, above the limit {:.3g} % (time step too "
                           "large or stiffness too low)",
                           wall ? "particle-wall" : "particle-particle", 100.0 * ratio, 100.0 * limit);
        break;
    }
    throw BlowUpError(fmt::format("DEM blow-up at step {} (t = {:.9g} s): particle {} {}; the last good state is "
                                  "from step {}",
                                  s.step, s.time_s, p, what, checkpoint.step),
                      s.step, p, cause);
  }
};

// ------------------------------------------------------------------------------------------------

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

// One step is: checkpoint (when due), half kick and drift, neighbour update, particle-particle
// contacts, then per particle the wall contacts, the second half kick and the checks. The heat of
// every contact goes to the per-particle ledgers inside the contact phases (the thermal hook).
// Threads keep step by step in lockstep with two barriers; the checks and the bookkeeping of a step
// are read during the next, so a failing step is found one step late and the state is the failing
// one.
void DemEngine::Step(std::int64_t steps) {
  Impl& m = *impl_;
  if (steps <= 0 || m.n() == 0) return;
  m.PrepareStep(steps);
  YieldingBarrier barrier(m.cst.threads);

#pragma omp parallel num_threads(m.cst.threads)
  {
    Impl::StepThread th = m.ThreadContext(omp_get_thread_num(), &barrier);
    double angle = m.s.wall_angle_rad;
    double prev_angle = angle;
    for (std::int64_t k = 0; k < steps; ++k) {
      th.sc = &m.Scalars(k, th.tid);
      *th.sc = {};
      m.CheckpointIfDue(th, k, prev_angle);
      th.StartLap();
      prev_angle = angle;
      angle += m.cst.omega * m.cst.dt;
      m.HalfKickAndDrift(th, angle);
      barrier.Wait();
      // Everybody sees the previous step's checks and the displacements: same decisions.
      if (k > 0 && m.StepFailed(k - 1)) {
        if (th.tid == 0) m.run.failed_step = k - 1;
        break;
      }
      if (th.tid == 0 && k > 0 && m.run.completed < k) m.BookStep(k - 1, prev_angle);
      m.UpdateNeighboursIfMoved(th, k, angle);
      th.Lap(&m.timings.integrate_s);
      (m.*m.pair_phase)(th);
      barrier.Wait();
      th.Lap(&m.timings.pair_s);
      (m.*m.walls_phase)(th);
      th.Lap(&m.timings.particle_s);
    }
#pragma omp barrier
#pragma omp single
    m.BookLastStep(angle, prev_angle);
  }
  m.FinishTimings();
  if (m.run.failure) m.ThrowBlowUp();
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
