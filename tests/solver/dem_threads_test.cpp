// Threads that pay (issue 26): the engine's thread choice, a step on two threads against one (the
// neighbour list built by the step's threads is the same list; the state equal to round-off; two
// runs on two threads bit for bit; the same on three), the step's work split (each thread the
// pairs of its own particles, balanced shares), packings side by side against one after the other, and the
// step's particle order (sorted against unsorted steps, the state in particle order, a restart
// that resumes the order bit for bit, an order that is not a permutation refused).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <utility>
#include <cstring>
#include <random>

#include "drumlab/core/errors.h"
#include "drumlab/core/progress.h"
#include "drumlab/solver/dem.h"
#include "engine.h"
#include "ensemble.h"

namespace drumlab::solver {
namespace {

EngineOptions Options(int threads, int min_particles_per_thread, int sort_every_rebuilds = 10) {
  EngineOptions o;
  o.sort_every_rebuilds = sort_every_rebuilds;
  o.time_step_s = 1e-5;
  o.threads = threads;
  o.min_particles_per_thread = min_particles_per_thread;
  Material m;
  m.youngs_modulus_Pa = 1e8;
  m.poisson_ratio = 0.25;
  m.density_kg_m3 = 7750.0;
  o.materials = {m};
  o.skin_m = 4e-4;
  o.max_overlap_ratio = 0.2;
  return o;
}

// A lattice of spheres with random velocities in a cylinder on a floor: they collide and move
// far enough for the neighbour list to be rebuilt several times.
DemEngine Bed(int threads, int min_particles_per_thread, int count, int sort_every_rebuilds = 10) {
  DemEngine e(Options(threads, min_particles_per_thread, sort_every_rebuilds));
  WallSpec ring;
  ring.kind = WallSpec::Kind::kCylinder;
  ring.radius_m = 0.05;
  e.AddWall(ring);
  WallSpec floor;
  floor.kind = WallSpec::Kind::kPlane;
  floor.point = {0.0, -0.03, 0.0};
  floor.normal = {0.0, 1.0, 0.0};
  e.AddWall(floor);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  const double r = 0.002, gap = 2.1 * r;
  for (int k = 0; k < count; ++k) {
    const Vec3 x{(k % 10 - 4.5) * gap, -0.028 + r + (k / 100) * gap, ((k / 10) % 10) * gap};
    e.AddParticle(x, r, 0, {u(rng), u(rng), u(rng)}, {0.0, 0.0, 0.0});
  }
  return e;
}

TEST(Threads, ASmallBedRunsOnOneThreadALargeOneOnTwo) {
  EXPECT_EQ(Bed(2, 1500, 400).threads_used(), 1);  // 400 < 2 x 1500
  EXPECT_EQ(Bed(2, 0, 400).threads_used(), 2);     // 0: every requested thread
  EXPECT_EQ(Bed(2, 100, 400).threads_used(), 2);
  EXPECT_EQ(Bed(1, 100, 400).threads_used(), 1);   // never more than requested
}

TEST(Threads, TwoAndThreeThreadsBuildTheSameNeighbourListAndAgreeToRoundOff) {
  DemEngine one = Bed(1, 0, 400);
  one.Step(1000);
  const EngineState& a = one.state();
  ASSERT_GT(a.rebuilds, 3);
  for (int threads : {2, 3}) {
    DemEngine many = Bed(threads, 0, 400), again = Bed(threads, 0, 400);
    ASSERT_EQ(many.threads_used(), threads);
    for (DemEngine* e : {&many, &again}) e->Step(1000);
    const EngineState &b = many.state(), &c = again.state();
    EXPECT_EQ(a.rebuilds, b.rebuilds) << threads;
    EXPECT_EQ(a.pair_i, b.pair_i) << threads;
    EXPECT_EQ(a.pair_j, b.pair_j) << threads;
    double dissipated = 0.0;  // the spheres collided
    for (double d : b.dissipated_total_J) dissipated += d;
    EXPECT_GT(dissipated, 0.0);
    double worst = 0.0;
    for (std::size_t i = 0; i < a.x.size(); ++i) worst = std::max(worst, Norm(a.x[i] - b.x[i]));
    EXPECT_LT(worst, 1e-9) << threads;
    // Deterministic for a given thread count (a thread that gathered a particle before another
    // thread's pairs were done with it would make two runs differ).
    EXPECT_EQ(std::memcmp(b.x.data(), c.x.data(), b.x.size() * sizeof(Vec3)), 0) << threads;
    EXPECT_EQ(std::memcmp(b.v.data(), c.v.data(), b.v.size() * sizeof(Vec3)), 0) << threads;
    EXPECT_EQ(std::memcmp(b.w.data(), c.w.data(), b.w.size() * sizeof(Vec3)), 0) << threads;
    EXPECT_EQ(b.dissipated_total_J, c.dissipated_total_J) << threads;
  }
}

// The step's work split: thread t computes the pairs of its own particles, the partners its
// pairs reach in a higher thread's range are exactly that thread's shared particles (gathered
// only after the pair phase: the race the marks guard), the ranges tile the particles and the list, and
// each thread's estimated work (DemEngine::StepWork: a particle, a listed pair, a touching one at
// the list's build) is its share to within the largest particle's.
TEST(Threads, EachThreadComputesThePairsOfItsParticlesInBalancedShares) {
  for (int threads : {2, 3}) {
    DemEngine e = Bed(threads, 0, 400);
    e.Step(700);
    const EngineState& st = e.state();
    const DemEngine::StepSplit split = e.step_split();
    const std::size_t n = st.x.size(), npairs = st.pair_i.size();
    ASSERT_EQ(n, 400u);
    ASSERT_EQ(split.particle_start.size(), static_cast<std::size_t>(threads) + 1) << threads;
    ASSERT_EQ(split.pair_start.size(), static_cast<std::size_t>(threads) + 1);
    ASSERT_EQ(split.shared_start.size(), static_cast<std::size_t>(threads) + 1);
    ASSERT_EQ(split.shared_start.back(), split.shared.size());
    EXPECT_EQ(split.particle_start.front(), 0u);
    EXPECT_EQ(split.particle_start.back(), n);
    EXPECT_EQ(split.pair_start.front(), 0u);
    EXPECT_EQ(split.pair_start.back(), npairs);
    // The state is in particle order; the split in the step's: step index k holds particle order[k].
    ASSERT_EQ(st.order.size(), n);
    std::vector<std::size_t> step_index(n);
    for (std::size_t k = 0; k < n; ++k) step_index[static_cast<std::size_t>(st.order[k])] = k;
    auto owner = [&](std::size_t k) {
      int t = 0;
      while (k >= split.particle_start[t + 1]) ++t;
      return t;
    };
    std::vector<int> marked(n, 0);  // the split's shared particles, checked against its threads
    for (int t = 0; t < threads; ++t) {
      for (std::size_t q = split.shared_start[t]; q < split.shared_start[t + 1]; ++q) {
        const auto k = static_cast<std::size_t>(split.shared[q]);
        ASSERT_LT(k, n);
        EXPECT_EQ(owner(k), t) << "shared particle " << k << " listed under thread " << t;
        if (q > split.shared_start[t]) {
          EXPECT_LT(split.shared[q - 1], split.shared[q]);
        }
        marked[k] = 1;
      }
    }
    std::vector<int> reached(n, 0);  // partners of pairs of a lower thread
    std::vector<double> work(threads, 0.0);
    using W = DemEngine::StepWork;
    for (std::size_t k = 0; k < n; ++k) work[owner(k)] += W::kParticle;
    double largest = W::kParticle;
    std::vector<double> particle_work(n, W::kParticle);
    for (int t = 0; t < threads; ++t) {
      EXPECT_LE(split.particle_start[t], split.particle_start[t + 1]);
      EXPECT_LE(split.shared_start[t], split.shared_start[t + 1]);
      for (std::size_t p = split.pair_start[t]; p < split.pair_start[t + 1]; ++p) {
        const std::size_t i = step_index[static_cast<std::size_t>(st.pair_i[p])];
        const std::size_t j = step_index[static_cast<std::size_t>(st.pair_j[p])];
        ASSERT_EQ(owner(i), t) << "pair " << p << " of thread " << t << " has its first particle elsewhere";
        ASSERT_LT(i, j);
        const int tj = owner(j);
        if (tj != t) reached[j] = 1;
        const Vec3 d = st.x_ref[st.pair_j[p]] - st.x_ref[st.pair_i[p]];
        const double reach = st.radius[st.pair_i[p]] + st.radius[st.pair_j[p]];
        const double w = W::kListedPair + (Norm2(d) < reach * reach ? W::kTouchingPair : 0.0);
        work[t] += w;
        particle_work[i] += w;
      }
    }
    // Exactly the particles lower threads' pairs reach are gathered after their pair phase: one
    // left out would be read while another thread still adds to it (the race the marks guard).
    for (std::size_t k = 0; k < n; ++k) EXPECT_EQ(marked[k], reached[k]) << "particle " << k;
    for (double w : particle_work) largest = std::max(largest, w);
    double total = 0.0;
    for (double w : work) total += w;
    for (int t = 0; t < threads; ++t)
      EXPECT_NEAR(work[t], total / threads, largest) << threads << " threads, thread " << t;
    // The bed has contacts across the threads' boundaries, so the shared parts are not empty.
    EXPECT_GT(split.shared.size(), 0u);
    EXPECT_EQ(split.shared_start[1], 0u);  // nothing below thread 0
  }
}

TEST(Threads, SmallDrumsRunTheirPackingsSideBySide) {
  SimulationConfig c;
  c.particles.count = 60;
  c.particles.packings = 3;
  c.run.threads = 2;
  EXPECT_EQ(internal::PackingsSideBySide(c), 2);
  c.run.threads = 1;
  EXPECT_EQ(internal::PackingsSideBySide(c), 1);
  c.run.threads = 2;
  c.particles.count = 8000;  // a second thread pays: one packing at a time on both
  EXPECT_EQ(internal::PackingsSideBySide(c), 1);
}

TEST(Threads, PackingsSideBySideGiveTheSequentialResults) {
  Progress::SetQuiet(true);
  SimulationConfig c;
  c.particles.count = 60;
  c.drum.rpm = 60.0;
  c.run.threads = 1;
  c.run.log_every_steps = 1000000000;
  auto packings = [&](int workers) {
    std::vector<std::vector<Vec3>> x(3);
    internal::RunSideBySide(3, workers, [&](int k) {
      SimulationConfig one = c;
      one.particles.seed += static_cast<std::uint64_t>(k);
      DemSimulation sim(one);
      sim.FillAndSettle();
      sim.Advance(0.01);
      const auto p = sim.particles().position_m;
      x[static_cast<std::size_t>(k)].assign(p.begin(), p.end());
    });
    return x;
  };
  const auto sequential = packings(1), side_by_side = packings(2);
  for (std::size_t k = 0; k < 3; ++k) {
    ASSERT_EQ(sequential[k].size(), 60u);
    ASSERT_EQ(side_by_side[k].size(), 60u);
    EXPECT_EQ(std::memcmp(sequential[k].data(), side_by_side[k].data(), 60 * sizeof(Vec3)), 0) << "packing " << k;
  }
  EXPECT_NE(std::memcmp(sequential[0].data(), sequential[1].data(), 60 * sizeof(Vec3)), 0);  // other seeds
  // The lowest failing packing's error comes back after the others have run.
  std::atomic<int> ran{0};
  EXPECT_THROW(internal::RunSideBySide(4, 2,
                                       [&](int k) {
                                         if (k == 1) throw RuntimeFailure("packing 1 failed");
                                         ++ran;
                                       }),
               RuntimeFailure);
  EXPECT_EQ(ran.load(), 3);
}

// The pairs of a state by (lower, higher particle index), with the tangential force on the lower.
std::map<std::pair<int, int>, Vec3> PairsByParticle(const EngineState& s) {
  std::map<std::pair<int, int>, Vec3> out;
  for (std::size_t p = 0; p < s.pair_i.size(); ++p) {
    const int i = s.pair_i[p], j = s.pair_j[p];
    const Vec3 ft = s.pair_history[p].tangential_force_N;
    out[{std::min(i, j), std::max(i, j)}] = i < j ? ft : -1.0 * ft;
  }
  return out;
}

TEST(SpatialOrder, SortedStepsAgreeWithUnsortedOnesToRoundOffInParticleOrder) {
  // Sorted at every rebuild: the contacts renumbered some 50 times, their springs carried.
  DemEngine sorted = Bed(1, 0, 400, 1), unsorted = Bed(1, 0, 400, 0);
  sorted.Step(3000);
  unsorted.Step(3000);
  const EngineState &a = sorted.state(), &b = unsorted.state();
  ASSERT_GT(a.rebuilds, 40);
  EXPECT_TRUE(b.order.empty());
  ASSERT_EQ(a.order.size(), 400u);
  std::vector<std::int32_t> ids(a.order);
  std::sort(ids.begin(), ids.end());
  for (std::size_t k = 0; k < ids.size(); ++k) ASSERT_EQ(ids[k], static_cast<std::int32_t>(k));
  std::size_t moved = 0;  // the step's order is not the particles' (the bed was renumbered)
  for (std::size_t k = 0; k < a.order.size(); ++k) moved += a.order[k] != static_cast<std::int32_t>(k);
  EXPECT_GT(moved, 100u);
  // Particle i is particle i in both states: positions, velocities and absorbed heat agree.
  double worst_x = 0.0, worst_v = 0.0, worst_q = 0.0, scale_q = 0.0;
  for (std::size_t i = 0; i < 400; ++i) {
    worst_x = std::max(worst_x, Norm(a.x[i] - b.x[i]));
    worst_v = std::max(worst_v, Norm(a.v[i] - b.v[i]));
    worst_q = std::max(worst_q, std::abs(a.dissipated_J[i] - b.dissipated_J[i]));
    scale_q = std::max(scale_q, std::abs(b.dissipated_J[i]));
  }
  EXPECT_LT(worst_x, 1e-9);
  EXPECT_LT(worst_v, 1e-6);
  ASSERT_GT(scale_q, 0.0);
  EXPECT_LT(worst_q, 1e-6 * scale_q);
  // The same contacts with the same springs, on the same particle.
  const auto pa = PairsByParticle(a), pb = PairsByParticle(b);
  ASSERT_EQ(pa.size(), pb.size());
  double spring = 0.0, worst_ft = 0.0;
  for (const auto& [key, ft] : pb) {
    ASSERT_EQ(pa.count(key), 1u) << key.first << " " << key.second;
    spring = std::max(spring, Norm(ft));
    worst_ft = std::max(worst_ft, Norm(pa.at(key) - ft));
  }
  ASSERT_GT(spring, 0.0);
  EXPECT_LT(worst_ft, 1e-6 * spring);
  for (int k = 0; k < kMechanisms * kPartners; ++k)
    EXPECT_NEAR(a.dissipated_total_J[k], b.dissipated_total_J[k], 1e-9 * (1e-12 + std::abs(b.dissipated_total_J[k])));
  // Two threads, each on its region of the sorted bed, agree with one thread on the unsorted bed.
  DemEngine two = Bed(2, 0, 400, 1);
  ASSERT_EQ(two.threads_used(), 2);
  two.Step(3000);
  double worst_two = 0.0;
  for (std::size_t i = 0; i < 400; ++i) worst_two = std::max(worst_two, Norm(two.state().x[i] - b.x[i]));
  EXPECT_LT(worst_two, 1e-9);
  EXPECT_EQ(PairsByParticle(two.state()).size(), pb.size());
}

TEST(SpatialOrder, AStateWithItsOrderResumesBitForBit) {
  DemEngine run = Bed(2, 0, 400, 3);
  run.Step(500);
  const EngineState midway = run.state();
  ASSERT_FALSE(midway.order.empty());
  DemEngine resumed = Bed(2, 0, 400, 3);
  resumed.SetState(midway);
  run.Step(500);
  resumed.Step(500);
  const EngineState &a = run.state(), &b = resumed.state();
  EXPECT_EQ(a.order, b.order);
  EXPECT_EQ(std::memcmp(a.x.data(), b.x.data(), a.x.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(a.w.data(), b.w.data(), a.w.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(a.dissipated_total_J, b.dissipated_total_J);
  EXPECT_EQ(a.pair_i, b.pair_i);
}

TEST(SpatialOrder, AnOrderThatIsNotAPermutationIsRefused) {
  DemEngine run = Bed(1, 0, 50, 1);
  run.Step(200);
  EngineState damaged = run.state();
  ASSERT_EQ(damaged.order.size(), 50u);
  damaged.order[0] = damaged.order[1];
  DemEngine other = Bed(1, 0, 50, 1);
  try {
    other.SetState(damaged);
    FAIL() << "a repeated entry was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a permutation of the 50 particles"), std::string::npos) << e.what();
  }
  damaged.order.pop_back();
  EXPECT_THROW(other.SetState(damaged), InputError);
}

}  // namespace
}  // namespace drumlab::solver
