// The DEM engine's thread team: the barrier that keeps the threads of a step in lockstep.
#ifndef DRUMLAB_SOLVER_SRC_DEM_THREAD_TEAM_H_
#define DRUMLAB_SOLVER_SRC_DEM_THREAD_TEAM_H_

#include <sched.h>

#include <atomic>

namespace drumlab::solver::internal {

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

}  // namespace drumlab::solver::internal

#endif  // DRUMLAB_SOLVER_SRC_DEM_THREAD_TEAM_H_
