// The DEM engine's thread team: how many threads a step of the current particles runs on, and
// the per-thread buffers sized for them.
#include <algorithm>

#include <spdlog/spdlog.h>

#include "dem_engine_impl.h"

namespace drumlab::solver {

// Threads that pay (issue 26): a second thread costs two barriers per step (~0.25 us each) and
// the cache lines of the particles its contacts share with the other thread's. In index order
// those were most of them, and 800 particles ran at 0.84x on 2 threads (main a523709); with the
// particles sorted by cell (dem_spatial_order.cpp) a thread's contacts stay in its region, and on
// this project's 2-core machine the paper's drum runs 1.45x faster on 2 threads at 50 particles,
// 1.66x at 150, 1.71x at 600, 1.72x at 800 (bench/README.md, 2026-12-25). So a step runs on at
// most one thread per min_particles_per_thread particles (25: the smallest bed measured, halved),
// and never more than requested.
int DemEngine::Impl::ThreadsFor(std::size_t np) const {
  if (opt.min_particles_per_thread <= 0) return opt.threads;
  const std::size_t paying = np / static_cast<std::size_t>(opt.min_particles_per_thread);
  return static_cast<int>(std::clamp<std::size_t>(paying, 1, static_cast<std::size_t>(opt.threads)));
}

void DemEngine::Impl::EnsureBuffers() {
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

}  // namespace drumlab::solver
