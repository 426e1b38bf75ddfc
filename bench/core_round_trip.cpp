// The time a cache line takes to go from one core to another and back (two threads pinned to
// cpus 0 and 1 hand a counter back and forth). On this project's 2-vCPU machine it moves between
// about 0.1 us and 0.4 us from hour to hour (the hypervisor places the vCPUs), and a drum on two
// threads, which exchanges the cache lines of the particles along its threads' boundary every
// step, runs up to 1.4x faster at 0.1 us than at 0.4 us (bench/README.md): the kernel benchmark
// prints it beside the load.
#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>

namespace {

alignas(64) std::atomic<long> counter{0};

bool Pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}

}  // namespace

int main() {
  if (std::thread::hardware_concurrency() < 2) {
    std::printf("core-to-core round trip: one cpu only\n");
    return 0;
  }
  constexpr long kTrips = 200000;
  bool pinned = true;
  std::thread partner([&] {
    pinned = Pin(1) && pinned;
    for (long k = 0; k < kTrips; ++k) {
      while (counter.load(std::memory_order_acquire) != 2 * k + 1) {
      }
      counter.store(2 * k + 2, std::memory_order_release);
    }
  });
  pinned = Pin(0) && pinned;
  const auto start = std::chrono::steady_clock::now();
  for (long k = 0; k < kTrips; ++k) {
    counter.store(2 * k + 1, std::memory_order_release);
    while (counter.load(std::memory_order_acquire) != 2 * k + 2) {
    }
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  partner.join();
  std::printf("core-to-core round trip: %.3f us (cpus 0 and 1%s)\n", s / kTrips * 1e6, pinned ? "" : ", not pinned");
  return 0;
}
