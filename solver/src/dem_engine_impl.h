// The DEM engine's internals (not a public header): the state of DemEngine::Impl and the
// declarations of its parts, each defined in the file of its job (see dem_engine.cpp).
#ifndef DRUMLAB_SOLVER_SRC_DEM_ENGINE_IMPL_H_
#define DRUMLAB_SOLVER_SRC_DEM_ENGINE_IMPL_H_

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "contact/registry.h"
#include "contact_law.h"
#include "dem_internal.h"
#include "dem_thread_team.h"
#include "drumlab/core/errors.h"
#include "engine.h"

namespace drumlab::solver {
namespace internal {

inline constexpr std::int64_t kKeyShift = 24;  // key = wall << 24 | triangle
// 1 - 1e-12: fl(a / b) > m implies a > kRatioGuard * fl(m * b) (two roundings of 2^-53 each).
inline constexpr double kRatioGuard = 1.0 - 1e-12;
// True when `order` holds each of 0..n-1 once; then (*inverse)[order[k]] = k (checked as it is
// built, one pass).
bool InvertPermutation(const std::vector<std::int32_t>& order, std::size_t n, std::vector<std::int32_t>* inverse);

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

struct MeshHit {
  std::int64_t key;
  Vec3 q;
  double d2;
  bool face;
};
inline constexpr int kMaxMeshHits = 32;

// Per-thread scratch for the wall loop, allocated once: arrays of Vec3-holding structs on the
// stack would be zeroed for every particle and step.
struct WallScratch {
  WallHit hits[kWallSlots];
  ContactHistory new_hist[kWallSlots];
  MeshHit mesh[kMaxMeshHits];
};

}  // namespace internal

struct DemEngine::Impl {
  using ContactConst = contact::ContactConst;
  using MeshHit = internal::MeshHit;
  using PairAccumulator = internal::PairAccumulator;
  using ThreadForces = internal::ThreadForces;
  using ThreadScalars = internal::ThreadScalars;
  using WallHit = internal::WallHit;
  using WallScratch = internal::WallScratch;
  using YieldingBarrier = internal::YieldingBarrier;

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
  using StepPhase = void (Impl::*)(StepThread&, std::int64_t step);
  StepPhase walls_kick_checks[2] = {nullptr, nullptr};  // [has_mesh]
  StepPhase walls_phase = nullptr;                        // the one of this Step call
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
  // The step's work split (SplitStepWork): thread t owns the particles [part_start[t],
  // part_start[t + 1]) in every phase and their pairs (those whose first particle is one of them)
  // [pair_start[t], pair_start[t + 1]). Its particles that are also partners of lower threads'
  // pairs, shared_index[shared_start[t] .. shared_start[t + 1]) in index order (shared[i] = 1), it
  // gathers after those threads' pair phase.
  std::vector<std::size_t> part_start, pair_start, shared_start;
  std::vector<std::int32_t> shared_index;
  std::vector<std::uint8_t> shared;
  std::vector<double> work_prefix;  // scratch of SplitStepWork

  // ---- dem_model.cpp: contact model and pair constants -----------------------------------------
  explicit Impl(EngineOptions o);
  ContactConst MakeConst(const Material& a, const Material& b, const PairCoefficients& pc, bool wall) const;
  void BuildPairConstants();
  // Energy stored in a contact's springs (normal model plus the Mindlin spring).
  double SpringEnergy(const ContactConst& c, double r_eff, const ContactHistory& h) const;
  void ResolveContactModel();

  std::size_t n() const { return s.x.size(); }

  // ---- dem_thread_team.cpp: threads per step and their buffers -----------------------------------
  int ThreadsFor(std::size_t np) const;
  void EnsureBuffers();
  void SplitStepWork(int threads);

  // ---- dem_neighbours.cpp: mesh grid, cell list, Verlet list (inline: used in the file only) -----
  void BuildMeshGrid();
  int CellIndex(double offset, int count) const {
    const int c = static_cast<int>(std::floor(offset / grid.cell));
    return std::clamp(c, 0, count - 1);
  }
  const std::array<Vec3, 3>& Triangle(std::int64_t key) const {
    return walls[key >> internal::kKeyShift].mesh.triangles[key & ((std::int64_t{1} << internal::kKeyShift) - 1)];
  }
  void BuildMeshCandidates(double angle);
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
    std::vector<std::int32_t> cell_of;      // cell of particle i
    std::vector<std::int32_t> cell_start;   // cells + 1: cell c holds sorted entries [start[c], start[c + 1])
    std::vector<std::int32_t> fill;         // the counting sort's cursor per cell
    std::vector<std::int32_t> sorted_index;  // particles by cell
    std::vector<Vec3> sorted_x;             // their positions
    std::vector<double> sorted_r;           // their radii
    std::vector<std::vector<std::int32_t>> part_i, part_j, mine;  // per thread
    std::vector<std::size_t> offset;                               // per thread, into the new list
    std::vector<std::size_t> start;  // thread t searches the partners of i in [start[t], start[t + 1])
    std::vector<std::int32_t> occupancy;  // pairs of particle i in the last list
    std::vector<std::int32_t> new_i, new_j;
    std::vector<ContactHistory> new_h;
  } nb;
  void BuildNeighbours(double angle);
  void BuildNeighbours(int tid, int threads, YieldingBarrier* barrier, double angle);
  void PlaceInCells();
  inline void BinParticles(int threads);
  // The pairs (i, j > i) of particles i in [i0, i1), sorted.
  inline void FindPairs(std::size_t i0, std::size_t i1, std::vector<std::int32_t>& out_i,
                        std::vector<std::int32_t>& out_j, std::vector<std::int32_t>& mine) const;
  inline void CarryHistory(const std::vector<std::int32_t>& pi, const std::vector<std::int32_t>& pj,
                           std::size_t offset);

  // ---- dem_walls.h: wall contacts (inline) ---------------------------------------------------------
  inline void PrepareWalls(double angle, WallFrame& wf) const;
  template <bool kMesh>
  inline int FindWallHits(std::size_t i, const WallFrame& wf, WallHit* hits, int capacity,
                          MeshHit* mesh_scratch) const;
  inline int FindWallHits(std::size_t i, const WallFrame& wf, WallHit* hits, int capacity,
                          MeshHit* mesh_scratch) const;
  template <class Model, bool kMesh>
  inline void WallContacts(const Model& law, StepThread& th, ThreadScalars& sc, std::size_t i, Vec3& f, Vec3& t,
                           double& dissipated);

  // ---- dem_step.cpp: the step's phases ----------------------------------------------------------
  // Those declared inline are defined and used in their file only: inline as they were inside the
  // class before the split, so the compiler inlines the step's phases as it did (callgrind: 11 %
  // more instructions per step without).
  // What one thread of Step carries from phase to phase.
  struct StepThread {
    int tid = 0;
    ThreadForces* buf = nullptr;
    WallFrame* wf = nullptr;
    WallScratch* scratch = nullptr;
    ThreadScalars* sc = nullptr;  // this step's scalars
    YieldingBarrier* barrier = nullptr;
    internal::PhaseMarks* marks = nullptr;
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
  void SelectPhases();
  inline void PrepareUniform();
  inline void PrepareStep(std::int64_t steps);
  inline StepThread ThreadContext(int tid, YieldingBarrier* barrier, internal::PhaseMarks* marks);
  // The scalars of step k on thread tid. A step's are read after the next step's barrier, by
  // which time a thread without a barrier between its steps may have begun the step after: three
  // sets, by k mod 3.
  static constexpr int kScalarSets = 3;
  ThreadScalars& Scalars(std::int64_t k, int tid) {
    return scalars[static_cast<std::size_t>(k % kScalarSets) * cst.threads + tid];
  }
  const ThreadScalars& Scalars(std::int64_t k, int tid) const {
    return scalars[static_cast<std::size_t>(k % kScalarSets) * cst.threads + tid];
  }
  inline void BookStep(std::int64_t k, double angle);
  inline bool StepFailed(std::int64_t k);
  inline void CheckpointIfDue(StepThread& th, std::int64_t k, double prev_angle);
  template <bool kMesh>
  inline void KickDrift(StepThread& th);
  inline void HalfKickAndDrift(StepThread& th, double angle);
  inline void UpdateNeighboursIfMoved(StepThread& th, std::int64_t k, double angle);
  template <class Model, bool kUniform>
  inline void PairForces(StepThread& th);
  template <class Model, bool kMesh>
  inline void WallsKickChecks(StepThread& th, std::int64_t k);
  inline void GatherPairForces(std::size_t i, int buffers_from, int buffers_to, Vec3& f, Vec3& t, double& dissipated);
  inline void SecondHalfKick(std::size_t i, Vec3 f, Vec3 t);
  inline void CheckParticle(ThreadScalars& sc, std::size_t i) const;
  inline void BookLastStep(double angle, double prev_angle);
  inline void FinishTimings();

  // ---- dem_spatial_order.cpp: the step's particle order -------------------------------------------
  // Between Step calls the state is in particle order; inside, in s.order's (when it has one).
  bool in_step_order = false;
  EngineState spare;  // the state in the other order, kept for its capacity
  std::vector<std::int32_t> order_scratch;
  std::vector<std::size_t> pair_sequence;
  std::vector<Vec3> vec_scratch;
  std::vector<double> double_scratch;
  void EnterStepOrder();
  void LeaveStepOrder();
  // A copy of the state in particle order (the checkpoints).
  void CopyInParticleOrder(EngineState& to) const;
  void SortBySpace();

  // ---- dem_blowup.cpp: blow-up diagnostics ------------------------------------------------------
  [[noreturn]] void ThrowBlowUp() const;
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_SRC_DEM_ENGINE_IMPL_H_
