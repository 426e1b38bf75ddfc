// The DEM engine's thread team: how many threads a step of the current particles runs on, and
// the per-thread buffers sized for them.
#include <algorithm>

#include <spdlog/spdlog.h>

#include "dem_engine_impl.h"

namespace drumlab::solver {

// Threads that pay (issue 26): a second thread costs a barrier per step (~0.25 us) and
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
  scalars.assign(kScalarSets * static_cast<std::size_t>(nt), {});
  vp.resize(np);
  wp.resize(np);
  for (auto& h : s.heat_J) h.resize(np, 0.0);
  s.dissipated_J.resize(np, 0.0);
  s.wall_key.resize(np * kWallSlots, -1);
  s.wall_history.resize(np * kWallSlots);
  stamp.resize(std::max<std::size_t>(stamp.size(), 1));
}

// The threads' shares of a step: contiguous ranges of the (spatially sorted) particles that
// carry equal estimated work, each thread with the pairs of its own particles. Split by count
// instead, the pairs and the particles part at different places (the lower rows of a bed list up
// to 64 % of its pairs), and every particle in between had its pair forces written by one core
// and gathered by the other, every step. The work of particle i (DemEngine::StepWork): its phases
// A and C (kick, drift, the gather, the wall tests and the end-wall contact most particles have),
// its listed pairs, and those of them in contact at the last build. callgrind counts about 600,
// 25 and 580 instructions (bench/README.md); timed per thread on 2 threads, a particle costs as
// much as 750 units of the pairs' (84 and 82 ns per particle against 0.11 ns per unit, paper drum
// and the wide drum of 8,000 particles, 2026-12-25). A pure function of the list and the
// positions of its build (both part of the state), so a resumed run splits as the uninterrupted
// one did.
void DemEngine::Impl::SplitStepWork(int threads) {
  const std::size_t np = n(), npairs = s.pair_i.size();
  const auto nt = static_cast<std::size_t>(threads);
  part_start.assign(nt + 1, np);
  pair_start.assign(nt + 1, npairs);
  shared_start.assign(nt + 1, 0);
  shared_index.clear();
  shared.assign(np, 0);
  part_start[0] = 0;
  pair_start[0] = 0;
  if (threads == 1) return;
  const bool have_ref = s.x_ref.size() == np;
  work_prefix.assign(np + 1, StepWork::kParticle);
  work_prefix[0] = 0.0;
  for (std::size_t p = 0; p < npairs; ++p) {
    const auto i = static_cast<std::size_t>(s.pair_i[p]), j = static_cast<std::size_t>(s.pair_j[p]);
    const double reach = s.radius[i] + s.radius[j];
    const bool touching = have_ref && Norm2(s.x_ref[j] - s.x_ref[i]) < reach * reach;
    work_prefix[i + 1] += StepWork::kListedPair + (touching ? StepWork::kTouchingPair : 0.0);
  }
  for (std::size_t i = 0; i < np; ++i) work_prefix[i + 1] += work_prefix[i];
  for (std::size_t t = 1; t < nt; ++t) {
    const double target = work_prefix[np] * static_cast<double>(t) / static_cast<double>(nt);
    part_start[t] = static_cast<std::size_t>(std::lower_bound(work_prefix.begin(), work_prefix.end(), target) -
                                             work_prefix.begin());
    part_start[t] = std::clamp(part_start[t], part_start[t - 1], np);
  }
  // Pairs are sorted by their first particle: thread t's start where its particles' do. A partner
  // j beyond its pair's thread is shared (pairs reach forward only: j > i); particles that moved
  // far since the last sort make such partners anywhere, so they are marked one by one.
  std::size_t p = 0;
  for (std::size_t t = 0; t < nt; ++t) {
    pair_start[t] = p;
    for (; p < npairs && static_cast<std::size_t>(s.pair_i[p]) < part_start[t + 1]; ++p)
      if (static_cast<std::size_t>(s.pair_j[p]) >= part_start[t + 1]) shared[static_cast<std::size_t>(s.pair_j[p])] = 1;
  }
  for (std::size_t t = 0; t < nt; ++t) {
    shared_start[t] = shared_index.size();
    for (std::size_t i = part_start[t]; i < part_start[t + 1]; ++i)
      if (shared[i] != 0) shared_index.push_back(static_cast<std::int32_t>(i));
  }
  shared_start[nt] = shared_index.size();
}

}  // namespace drumlab::solver
