// The DEM engine's thread team: the barrier that keeps the threads of a step in lockstep, and the
// marks by which a thread waits for the lower threads' pair phase only.
#ifndef DRUMLAB_SOLVER_SRC_DEM_THREAD_TEAM_H_
#define DRUMLAB_SOLVER_SRC_DEM_THREAD_TEAM_H_

#include <sched.h>

#include <atomic>
#include <cstdint>
#include <vector>

namespace drumlab::solver::internal {

// Spins briefly on `done()`, then yields the core. OpenMP's barrier spins for a long time
// (GOMP_SPINCOUNT), which on a shared machine with more runnable threads than cores costs a time
// slice per barrier; yielding keeps an oversubscribed run near the one-thread speed while an idle
// machine still sees a spinning wait.
template <class Done>
inline void SpinThenYield(Done done) {
  for (int spin = 0; !done(); ++spin) {
    if (spin < 2000) {
      __builtin_ia32_pause();
    } else {
      sched_yield();
    }
  }
}

// A barrier that waits as SpinThenYield does.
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
    SpinThenYield([&] { return generation_.load(std::memory_order_acquire) != gen; });
  }

 private:
  const int threads_;
  std::atomic<int> arrived_{0};
  std::atomic<int> generation_{0};
};

// One mark per thread, each on its own cache line: thread t publishes the last step whose pair
// phase it finished; a thread waits until every thread below it has reached a step. The writes
// before a Publish are seen by the thread that waited for it (release / acquire).
class PhaseMarks {
 public:
  explicit PhaseMarks(int threads) : marks_(static_cast<std::size_t>(threads)) {}
  void Publish(int tid, std::int64_t step) { marks_[tid].step.store(step, std::memory_order_release); }
  void WaitBelow(int tid, std::int64_t step) const {
    for (int t = 0; t < tid; ++t)
      SpinThenYield([&] { return marks_[t].step.load(std::memory_order_acquire) >= step; });
  }

 private:
  struct alignas(64) Mark {
    std::atomic<std::int64_t> step{-1};
  };
  std::vector<Mark> marks_;
};

}  // namespace drumlab::solver::internal

#endif  // DRUMLAB_SOLVER_SRC_DEM_THREAD_TEAM_H_
