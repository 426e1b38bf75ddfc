// The general DEM engine under DemSimulation: spheres, analytic and mesh walls that rotate
// together about the z axis, the contact law of paper eqs. 4-5 and the energy bookkeeping.
// Tests (Chung & Ooi benchmarks) use it directly; DemSimulation builds the drum from the config.
//
// Integration is velocity Verlet for translation and rotation (spheres: no gyroscopic term). The
// damping and friction kernels see a second-order estimate of the end-of-step velocity
// (v_{n+1/2} + dt/2 a_n) instead of the lagged half-step velocity, which keeps the dissipated
// energy consistent with the kinetic energy change to O(dt^2).
#ifndef DRUMLAB_SOLVER_SRC_ENGINE_H_
#define DRUMLAB_SOLVER_SRC_ENGINE_H_

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "drumlab/core/errors.h"
#include "drumlab/solver/config.h"
#include "drumlab/solver/stl.h"
#include "drumlab/solver/thermal_frame.h"
#include "drumlab/solver/vec3.h"

namespace drumlab::solver {

struct EngineOptions {
  double time_step_s = 1e-5;
  Vec3 gravity_m_s2{0.0, -9.81, 0.0};
  int threads = 1;  // at most: see min_particles_per_thread
  // A step runs on one thread per this many particles at most (issue 26; dem_thread_team.cpp);
  // 0 runs on every requested thread.
  int min_particles_per_thread = 25;
  // Contact sub-models by registry name (drumlab/solver/contact_models.h); resolved once by the
  // constructor, which throws UsageError on an unknown name.
  std::string normal = "hertz";             // Hertz
  std::string damping = "thornton";        // Thornton 2013 gamma(e), or "tsuji"
  std::string rolling = "constant_torque";  // Ai 2011 model A, or "none"
  bool wall_rotation_in_rolling = true;     // false: the wall's spin is ignored (Kratos)
  std::string rolling_lever_arm = "min_radius";  // min(R_i, R_j) (Kratos), or "effective_radius"
  std::string friction = "stick_slip";      // or "velocity_decay" (Kratos FRICTION_DECAY law)
  // The models' own parameters by [contact] key (ContactConfig::model_parameters); checked by the
  // constructor, which throws UsageError on an unknown key or a value out of range.
  ContactModelParameters model_parameters = DefaultContactModelParameters();
  std::string partition = "equal";          // heat share 0.5, or "conductivity" k_i/(k_i + k_j)
  double skin_m = 0.0008;
  // The step renumbers the particles by neighbour cell at every this many neighbour rebuilds
  // (dem_spatial_order.cpp; about every 1,000 steps in the paper's drum, as LAMMPS sorts its
  // atoms; a sort costs about one rebuild); 0 never.
  int sort_every_rebuilds = 10;
  double max_overlap_ratio = 0.05;          // blow-up: particle-particle overlap above this fraction of R
  double max_wall_overlap_ratio = 0.05;     // blow-up: particle-wall overlap above this fraction of R
  PairCoefficients particle_particle;
  PairCoefficients particle_wall;
  std::vector<Material> materials;          // indexed by particle and wall material ids
  std::vector<std::string> material_names;  // same order, for messages
  // Containment (blow-up check): particles must stay within radius + R of the z axis and
  // within [z_min - R, z_max + R]. Off when radius <= 0.
  double contain_radius_m = 0.0;
  double contain_z_min_m = 0.0;
  double contain_z_max_m = 0.0;
  int checkpoint_every_steps = 2000;  // in-memory copy of the last good state
};

struct WallSpec {
  enum class Kind { kPlane, kCylinder, kMesh };
  Kind kind = Kind::kPlane;
  std::string name;
  int material = 0;
  Vec3 point;          // plane: a point on it (wall frame)
  Vec3 normal{0, 1, 0};  // plane: unit normal towards the particles (wall frame)
  double radius_m = 0.0;  // cylinder about the z axis, particles inside
  TriangleMesh mesh;      // mesh: triangles in the wall frame
};

// Why a step failed its checks.
enum class BlowUpCause {
  kNotFinite,  // a position, velocity or angular velocity is NaN or infinite
  kLeftDrum,   // a particle is outside the containment volume
  kOverlap,    // an overlap above max_overlap_ratio or max_wall_overlap_ratio of the radius
};
// "nan", "left_drum", "overlap" (for logs and files).
inline const char* BlowUpCauseName(BlowUpCause cause) {
  switch (cause) {
    case BlowUpCause::kNotFinite:
      return "nan";
    case BlowUpCause::kLeftDrum:
      return "left_drum";
    case BlowUpCause::kOverlap:
      break;
  }
  return "overlap";
}

// A blow-up: the message names the step, the particle and the cause.
class BlowUpError : public SimulationFailure {
 public:
  BlowUpError(const std::string& message, std::int64_t step, int particle, BlowUpCause cause)
      : SimulationFailure(message), step_(step), particle_(particle), cause_(cause) {}
  std::int64_t step() const { return step_; }
  int particle() const { return particle_; }
  BlowUpCause cause() const { return cause_; }

 private:
  std::int64_t step_;
  int particle_;
  BlowUpCause cause_;
};

// Per-contact history: Mindlin tangential elastic force (in the current tangent plane), the
// overlap of the last step and the stick/slip state.
struct ContactHistory {
  Vec3 tangential_force_N;
  double overlap_m = 0.0;  // 0 when not in contact
  double tangential_energy_J = 0.0;  // |F_t|^2 / (2 K_t) stored in the spring
  std::uint8_t sliding = 0;
};

// Everything that evolves: copyable (checkpoints) and written whole to restart files.
struct EngineState {
  std::int64_t step = 0;
  double time_s = 0.0;       // step * dt since the last ResetClock
  double wall_angle_rad = 0.0;
  double wall_omega_rad_s = 0.0;
  // particles (structure of arrays)
  std::vector<Vec3> x, v, w, f, t;
  std::vector<double> radius, mass, inertia;
  std::vector<int> material;
  std::vector<double> dissipated_J;  // absorbed heat since the last ledger reset
  // neighbour list: pairs (i < j) sorted, with history, and the positions at the last build
  std::vector<std::int32_t> pair_i, pair_j;
  std::vector<ContactHistory> pair_history;
  std::vector<Vec3> x_ref, x_ref_wall;  // lab frame and wall frame at the last build
  std::int64_t rebuilds = 0;
  // wall contacts: kWallSlots per particle, key = wall * 2^24 + triangle (-1 free)
  std::vector<std::int64_t> wall_key;
  std::vector<ContactHistory> wall_history;
  std::vector<std::int32_t> mesh_candidates_offset, mesh_candidates;  // per particle: wall*2^24+tri
  // The order the step holds the particles in (LAMMPS atom sort): entry k is the particle at the
  // step's index k; empty = index order. Every array above is in particle order; the pair list
  // keeps the step's sequence (sorted by the step's indices), its entries are particle indices.
  std::vector<std::int32_t> order;
  // energy since the last ledger reset
  double input_work_J = 0.0;
  double initial_mechanical_J = 0.0;
  std::array<double, kMechanisms * kPartners> dissipated_total_J{};
  // frame accumulators since the last TakeFrame
  std::array<std::vector<double>, kMechanisms * kPartners> heat_J;
  std::array<double, kMechanisms> wall_share_J{};
  double frame_start_time_s = 0.0;
  double max_overlap_ratio = 0.0;       // largest particle-particle overlap / R since the ledger reset
  double max_wall_overlap_ratio = 0.0;  // largest particle-wall overlap / R since the ledger reset
};

inline constexpr int kWallSlots = 8;

// Wall-clock time spent by the master thread in each phase of Step.
struct EngineTimings {
  double neighbour_s = 0.0;   // cell list, Verlet list, history carry-over, mesh candidates
  double pair_s = 0.0;        // particle-particle contacts
  double particle_s = 0.0;    // reduction, wall contacts, second half kick, checks
  double integrate_s = 0.0;   // first half kick and drift
  double total_s = 0.0;
};

class DemEngine {
 public:
  explicit DemEngine(EngineOptions options);
  ~DemEngine();
  DemEngine(DemEngine&&) noexcept;
  DemEngine& operator=(DemEngine&&) noexcept;

  int AddParticle(Vec3 position, double radius_m, int material, Vec3 velocity = {}, Vec3 angular_velocity = {});
  int AddWall(WallSpec wall);
  // Wall rotation about +z through the origin (all walls together, the drum).
  void SetWallAngularVelocity(double omega_rad_s);

  // Advances n steps; throws BlowUpError (the state is then the failing one; last_good_state()
  // holds the last checkpoint that passed every check).
  void Step(std::int64_t n);

  const EngineOptions& options() const;
  const EngineState& state() const;
  EngineState& mutable_state();  // tests and restart; call InvalidateNeighbours() after moving particles
  void InvalidateNeighbours();
  const EngineState& last_good_state() const;
  void SetState(EngineState state);  // from a restart file
  std::size_t particle_count() const;
  const std::vector<WallSpec>& walls() const;

  // Energy: kinetic (translation + rotation), potential (-m g.x), elastic (springs).
  double KineticEnergy() const;
  double PotentialEnergy() const;
  double ElasticEnergy() const;
  // Starts the energy ledger, the frame accumulators and the per-particle dissipation now.
  void ResetLedger();
  // Moves the clock: time and step restart at 0 (wall angle kept).
  void ResetClock();

  // Force each wall exerts on the particles now, elastic part only (Hertz normal force at the
  // current overlap plus the stored Mindlin tangential spring): exact for a bed at rest, where the
  // dashpots carry nothing. Indexed like walls().
  std::vector<Vec3> ElasticWallForces() const;
  // Contacts present now (i, j or -1 - wall, overlap, elastic normal force).
  std::vector<ContactSample> Contacts() const;
  // Number of particle and ring/plane/mesh contacts of each particle, excluding walls listed in
  // `ignore_walls` (for "in flight").
  std::vector<int> ContactCounts(const std::vector<int>& ignore_walls) const;
  // Fills the heat part of a frame from the accumulators (absorbed, wall share, interval) and the
  // contacts and speeds, then clears the accumulators.
  void TakeFrame(ContactFrame* frame);

  // Critical steps: Rayleigh of the smallest particle and Hertz at `speed` for the softest pair.
  double RayleighStep() const;
  const EngineTimings& timings() const;
  // The threads a step of the current particles runs on (options().threads at most).
  int threads_used() const;
  // How the last Step shared its work (in the step's particle order, state().order): thread t
  // moved the particles [particle_start[t], particle_start[t + 1]) and computed the pairs
  // [pair_start[t], pair_start[t + 1]) of the list; of its particles, shared[shared_start[t] ..
  // shared_start[t + 1]) were partners of lower threads' pairs too.
  struct StepSplit {
    std::vector<std::size_t> particle_start, pair_start, shared_start;
    std::vector<std::int32_t> shared;
  };
  // The work by which a step is split (about 0.1 ns each on the project's machine): a particle's
  // phases A and C, a listed pair, and a pair touching at the list's build on top of that.
  struct StepWork {
    static constexpr double kParticle = 750.0, kListedPair = 25.0, kTouchingPair = 555.0;
  };
  StepSplit step_split() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_SRC_ENGINE_H_
