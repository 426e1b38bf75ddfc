// The mechanical half of the drum model (paper section 2.2, eqs. 1, 2, 4, 5): spheres in a drum
// that rotates about the z axis, Hertz-Mindlin contacts with Thornton 2013 damping, Coulomb
// friction with stick/slip state, Ai 2011 model A rolling resistance.
//
// Drum frame: axis along +z, the back wall at z = 0, the front wall at z = depth, the ring of
// radius D/2 around the origin; gravity along -y (tilted by drum.axis_tilt_deg about x). Positive
// rpm is counter-clockwise seen from the front (+z). Drum time 0 is the start of rotation.
//
// Usage:
//   DemSimulation sim(config);          // validates dt, filling; throws UsageError with numbers
//   sim.FillAndSettle();                // or DemSimulation::FromRestart(config, "settled.h5")
//   sim.SetFrameSink(sink, config.thermal.sample_interval_s);
//   sim.Advance(4.0);                   // 4 s of drum time (may be called repeatedly)
//   nlohmann::json j = ToJson(sim.Summary());
#ifndef DRUMLAB_SOLVER_DEM_H_
#define DRUMLAB_SOLVER_DEM_H_

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/solver/config.h"
#include "drumlab/solver/thermal_frame.h"
#include "drumlab/solver/vec3.h"

namespace drumlab::h5 {
class Group;  // drumlab/h5/h5.h (restart state)
}  // namespace drumlab::h5

namespace drumlab::solver {

// Read-only view of the particles (structure of arrays, index = particle id, stable for a run).
struct ParticleView {
  std::span<const Vec3> position_m;
  std::span<const Vec3> velocity_m_s;
  std::span<const Vec3> angular_velocity_rad_s;
  std::span<const double> radius_m;
  std::span<const double> mass_kg;
  std::span<const int> material;          // index into ThermalGeometry::materials
  std::span<const double> dissipated_J;   // heat absorbed since rotation start (lambda = 1, after partition)
  std::size_t size() const { return radius_m.size(); }
};

// Energy since the start of rotation (drum time 0). Dissipation indexed by HeatIndex(m, p) and
// counted once per contact (the whole dissipated energy, before any partition).
struct EnergyLedger {
  double input_work_J = 0.0;       // integral of wall torque x drum angular velocity
  double kinetic_J = 0.0;          // translational + rotational, now
  double potential_J = 0.0;        // -sum m g.x, now
  double elastic_J = 0.0;          // energy stored in the normal and tangential springs, now
  double initial_mechanical_J = 0.0;  // kinetic + potential + elastic at drum time 0
  std::array<double, kMechanisms * kPartners> dissipated_J{};
  double Dissipated() const;
  // |W_in - (E_now - E_0) - D| / max(W_in, D); 0 when nothing happened.
  double BalanceRelativeError() const;
};

struct FlowObservables {
  double time_s = 0.0;
  double dynamic_angle_of_repose_deg = 0.0;  // slope of the free surface, fitted in the central band
  Vec3 centre_of_mass_m;                      // of the bed, drum frame origin
  double centre_of_mass_angle_deg = 0.0;      // angle of the COM from the downward vertical
  double fraction_in_flight = 0.0;            // no particle contact and no ring contact
  double fraction_free = 0.0;                 // no contact at all (discs included): free flight
  double froude_number = 0.0;                 // omega^2 R / g
  double surface_curvature_deg = 0.0;         // upper-half minus lower-half surface angle
  std::string regime;                          // slipping ... centrifuging (see observables.h)
};

struct TimingBreakdown {
  double neighbour_s = 0.0;
  double forces_s = 0.0;       // particle-particle and wall contacts (incl. the second half kick)
  double pair_forces_s = 0.0;  // the particle-particle part of forces_s
  double integrate_s = 0.0;    // first half kick and drift
  double output_s = 0.0;  // frames, snapshots, time series, log
  double total_s = 0.0;
};

// What one wall carries of the bed now (elastic contact forces; exact at rest).
struct WallLoad {
  std::string wall;         // "ring", "back_wall", "front_wall" or the STL solid's name
  Vec3 force_N;             // force of the wall on the particles
  double weight_share = 0;  // force_N along -g over the bed's weight: the shares of a bed at rest sum to 1
};

// Packing of a settled bed: how far it is from the flat two-layer bed of a lattice fill.
struct PackingStatistics {
  double solid_fraction_of_drum = 0.0;  // particle volume / drum volume
  double off_plane_share = 0.0;         // particles farther than 1e-3 d from both planes z = r and z = depth - r
  double end_wall_weight_share = 0.0;   // share of the bed's weight carried by the flat end walls
  std::vector<WallLoad> walls;
};

// What summary.json needs (issue 3 item 9).
struct MechanicsSummary {
  int particles = 0;
  std::int64_t steps = 0;            // rotation steps since drum time 0
  double simulated_time_s = 0.0;     // drum time
  double settle_time_s = 0.0;        // time spent settling before rotation
  double wall_time_s = 0.0;          // of the rotation steps
  int threads = 1;
  double particle_steps_per_s = 0.0;
  double energy_balance_relative_error = 0.0;
  EnergyLedger energy;
  // Time averages over the samples of the time series (all of them, or the last half when the
  // run is long enough to drop the transient).
  double dynamic_angle_of_repose_deg = 0.0;
  double centre_of_mass_angle_deg = 0.0;
  double surface_curvature_deg = 0.0;
  double fraction_in_flight = 0.0;
  double froude_number = 0.0;
  std::string regime;
  double critical_time_step_s = 0.0;  // min(Rayleigh, Hertz)
  double time_step_s = 0.0;
  double mean_contacts_per_particle = 0.0;
  double max_overlap_ratio = 0.0;       // largest particle-particle overlap / radius seen
  double max_wall_overlap_ratio = 0.0;  // largest particle-wall overlap / radius seen
  std::int64_t neighbour_rebuilds = 0;
  // The bed at rest before rotation (FillAndSettle in this process; absent after a restart).
  bool have_settled_packing = false;
  PackingStatistics settled_packing;
  TimingBreakdown timing;
};
nlohmann::json ToJson(const MechanicsSummary& summary);
nlohmann::json ToJson(const EnergyLedger& ledger);

// Critical time steps of a configuration (smallest particle, softest pair).
struct TimeStepLimits {
  double rayleigh_s = 0.0;
  double hertz_s = 0.0;  // 2 sqrt(m*/K_n) at the overlap of an impact at the reference speed
  double reference_speed_m_s = 0.0;
  double critical_s() const { return rayleigh_s < hertz_s ? rayleigh_s : hertz_s; }
};
TimeStepLimits ComputeTimeStepLimits(const SimulationConfig& config);

nlohmann::json ToJson(const PackingStatistics& packing);

class DemSimulation {
 public:
  using FrameSink = std::function<void(const ContactFrame&)>;

  // Validates the time step (refused above run.max_critical_fraction of the critical step) and
  // the filling (refused when the drum cannot hold the particles); throws UsageError with the
  // numbers. Loads STL walls (InputError on bad files).
  explicit DemSimulation(const SimulationConfig& config);
  ~DemSimulation();
  DemSimulation(DemSimulation&&) noexcept;
  DemSimulation& operator=(DemSimulation&&) noexcept;

  // Deterministic fill (particles.fill: random insertion in the drum volume, or the lattice,
  // seeded by particles.seed) and settling with the drum still, until the kinetic energy falls
  // below run.settle_kinetic_energy_J or run.settle_max_s passes. Resets drum time to 0.
  void FillAndSettle();

  // Rotates the drum for `drum_time_s` more (step count = round(t / dt)). On a blow-up (NaN,
  // overlap > 5 % R, a particle outside the drum) writes the last good state to
  // `<output dir>/last_good_state.h5` (when an output directory is set) and throws
  // RuntimeFailure naming the step, the particle and the cause.
  void Advance(double drum_time_s);
  // The same up to rotation step `step` (a resumed run ends where the uninterrupted one does).
  void AdvanceToStep(std::int64_t step);

  // Every `interval_s` of drum time (rounded to whole steps) `sink` gets a ContactFrame: contacts
  // present at the end of the interval and the heat absorbed during it. Frames start at the
  // current time (after LoadRunState: the frame in progress at the restart goes on). The sink must
  // not call back into the simulation.
  void SetFrameSink(FrameSink sink, double interval_s);
  // Inside Advance, every `interval_s` of drum time (whole steps, at multiples of the step count)
  // after that step's frame, time-series row, snapshot and log line, `write` is called: the run
  // writes its restart file there. Pausing there changes no step, so results do not depend on it.
  void SetRestartPoint(std::function<void()> write, double interval_s);

  // Output directory: time-series table (timeseries.csv), snapshots (snapshots.h5 + .xdmf) at
  // output.snapshot_interval_s, and the last good state on failure. Empty = no files. Starts a new
  // timeseries.csv (an earlier run's in the folder is replaced).
  void SetOutputDirectory(const std::filesystem::path& dir);
  // Extra per-particle array stored with every snapshot (e.g. temperature); called just before a
  // snapshot is written with the particle count, must return `count` values.
  void SetSnapshotField(std::string name, std::string unit,
                        std::function<std::vector<double>()> provider);
  // Writes a snapshot now (also done automatically at the configured interval).
  void WriteSnapshot();

  // Static data for the thermal model.
  ThermalGeometry Geometry() const;
  ParticleView particles() const;
  EnergyLedger energy() const;
  FlowObservables Observables() const;
  PackingStatistics Packing() const;
  MechanicsSummary Summary() const;
  double drum_time_s() const;
  double drum_angle_rad() const;
  std::int64_t step() const;  // rotation steps since drum time 0
  const SimulationConfig& config() const;

  // Complete state (particles, contact history, neighbour list, drum angle, step, time, energy
  // ledger, frame accumulators): a run continued from the file repeats the original bit for bit
  // with the same thread count.
  void SaveRestart(const std::filesystem::path& path) const;
  static DemSimulation FromRestart(const SimulationConfig& config, const std::filesystem::path& path);
  // The SaveRestart state plus what a whole run accumulates (the time-series samples behind
  // Summary(), contact counts, the settled packing) and the output writers' counters (bytes of
  // timeseries.csv, snapshots written), for a run's restart file (solver::Run).
  void SaveRunState(h5::Group& group) const;
  // Continues a simulation constructed from the same config from SaveRunState, its outputs in
  // out_dir (empty = no files; instead of SetOutputDirectory): timeseries.csv and snapshots.h5 are
  // cut back to what they held at the restart, so the rows and snapshots after it are written once.
  void LoadRunState(const h5::Group& group, const std::filesystem::path& out_dir);

  struct Impl;

 private:
  explicit DemSimulation(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_DEM_H_
