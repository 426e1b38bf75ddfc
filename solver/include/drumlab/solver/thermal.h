// The thermal model of the drum (Rangel et al., CILAMCE 2022, eqs. 3, 6-12) on top of the
// mechanics' ContactFrames (thermal_frame.h), and the long-time integration that turns the
// paper's 1.8e8-step run into minutes.
//
// Heat does not act back on the motion, and every term of the particle energy balance is linear
// in the temperatures and in the source, so the solution is split into two parts that are
// integrated together:
//   T(t; lambda) = T0 + ambient(t) + lambda * source(t)
// `source` is the rise caused by the generated heat at lambda = 1 with every ambient temperature
// at T0; `ambient` is the rise at lambda = 0 caused by ambient temperatures that differ from T0 or
// drift (effects.ambient_drift). Any lambda is then a linear combination: calibrating lambda needs
// no new run (ThermalCurve::MeanRise). The temperature spread is quadratic in lambda and is kept as
// variances and a covariance.
//
// Three integration modes (thermal.mode):
//   direct  - DirectThermal consumes frames as the mechanics produces them;
//   replay  - WindowRecorder stores a window of developed flow as a ThermalWindow (contacts merged
//             per thermal step, exact absorbed energies), IntegrateReplay cycles it over the run;
//   lumped  - LumpedModelFromWindow reduces the window to a bed-level ODE (heat capacity, absorbed
//             power, particle-wall conductance, exposed areas), LumpedCurve solves it exactly.
// The extra effects of the gap diagnosis (EffectsConfig, one registered file each under
// drumlab/solver/effects/) apply to replay and lumped on a stored window, so they need no new
// mechanics.
#ifndef DRUMLAB_SOLVER_THERMAL_H_
#define DRUMLAB_SOLVER_THERMAL_H_

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "drumlab/solver/config.h"
#include "drumlab/solver/effects.h"
#include "drumlab/solver/thermal_frame.h"
#include "drumlab/solver/vec3.h"

namespace drumlab::h5 {
class Group;  // drumlab/h5/h5.h; the restart state below is read and written in thermal_io.cpp
}  // namespace drumlab::h5

namespace drumlab::solver {

namespace effects {
template <class List>
class LossTermsOf;  // solver/src/effects/losses.h
}  // namespace effects

// ---------------------------------------------------------------------------------------------
// Contact conductance (paper eqs. 11-12).

enum class ContactRadiusModel { kGeometric, kHertz };
enum class RadiusCorrection { kZhou, kSameForce, kNone };

// Parses thermal.contact_radius / thermal.radius_correction; throws UsageError on an unknown name.
ContactRadiusModel ParseContactRadiusModel(const std::string& name);
RadiusCorrection ParseRadiusCorrection(const std::string& name);

// Radius of the overlap circle of two spheres whose centres are r1 + r2 - overlap apart (the lens
// of two intersecting spheres; Kratos/DEMLab `ComputeContactRadius`).
double GeometricContactRadius(double r1, double r2, double overlap_m);
// Overlap circle of a sphere cut by a plane: sqrt(2 r delta - delta^2).
double GeometricWallContactRadius(double r, double overlap_m);
// Hertz contact radius a = sqrt(R* delta), R* = r1 r2 / (r1 + r2) (R* = r at a wall).
double HertzContactRadius(double effective_radius_m, double overlap_m);
// Factor on the simulated contact radius: (E*sim/E*real)^0.2 (Zhou et al. 2010, paper eq. 12),
// ^(1/3) for the same force as the real material (quasi-static Hertz), 1 for none.
double RadiusCorrectionFactor(RadiusCorrection correction, double effective_modulus_sim_Pa,
                              double effective_modulus_real_Pa);
// Batchelor & O'Brien (paper eq. 11): h = 4 k1 k2 / (k1 + k2) Rc [W/K]; 0 when both k are 0.
double BatchelorOBrienConductance(double k1_W_mK, double k2_W_mK, double contact_radius_m);

// Conductance of every kind of contact of one geometry, with the per-pair constants (4 k_eff and
// the radius correction) precomputed per material pair.
class ConductanceTable {
 public:
  ConductanceTable(const ThermalGeometry& geometry, ContactRadiusModel radius,
                   RadiusCorrection correction, bool adiabatic_walls = false);
  // Simulated (uncorrected) contact radius of a sample under the chosen radius model [m].
  double SimulatedRadius(const ContactSample& c) const;
  // h [W/K] of a contact sample.
  double Conductance(const ContactSample& c) const { return Factor(c.i, c.j) * SimulatedRadius(c); }
  // 4 k_eff x correction for particle i and partner j (j < 0: wall -1 - j) [W/(K m)].
  double Factor(std::int32_t i, std::int32_t j) const;
  ContactRadiusModel radius_model() const { return radius_; }

 private:
  std::vector<double> radius_m_;  // copies: the table does not depend on the caller's geometry
  std::vector<int> material_;
  ContactRadiusModel radius_;
  int materials_ = 0;
  std::vector<double> pair_factor_;  // [material_i * materials + material_j]
  std::vector<double> wall_factor_;  // [material_i * walls + wall]
  int walls_ = 0;
};

// ---------------------------------------------------------------------------------------------
// The solution, stored as the two linear parts (see the top of this file).

// Cumulative heat flows of one part [J], over the whole integrated time.
struct HeatBalance {
  double generated_absorbed_J = 0.0;  // generated heat absorbed by the particles
  double generated_wall_J = 0.0;      // walls' share of the generation put into the wall node
  double particles_to_walls_J = 0.0;  // conduction particle -> wall
  // Particles -> the reservoir of each loss effect (convection: air, radiation: surroundings,
  // ...), in registry order; keyed by EffectLossKeys() ("particles_to_air_J", ...).
  std::array<double, Effects::kLosses> losses_J{};
  double walls_to_room_J = 0.0;       // wall heating: wall node -> ambient
  double particle_energy_change_J = 0.0;  // sum C_i (T_i(end) - T_i(0))
  double wall_energy_change_J = 0.0;      // C_w (T_w(end) - T_w(0)) with wall heating
  bool wall_node = false;  // wall heating: the walls are part of the system
  // generated - losses - stored change; zero to round-off in every mode.
  double Residual_J() const;
  // The loss under its balance key (an EffectLossKeys() entry); throws UsageError for another.
  double Loss_J(const std::string& balance_key) const;
};

struct ThermalCurve {
  std::string mode;  // "direct", "replay", "lumped"
  double initial_temperature_K = 293.15;
  double camera_gain = 1.0;  // MeasurementGain(effects): effects.camera_gain (1 when off)
  std::vector<double> time_s;
  // Mean particle temperature rise over T0: the ambient part and the source part per unit lambda.
  std::vector<double> mean_rise_ambient_K, mean_rise_source_K;
  // Spread over particles: Var(ambient), Var(source), Cov(ambient, source) [K^2] (0 for lumped).
  std::vector<double> variance_ambient_K2, variance_source_K2, covariance_K2;
  // Wall temperature rise (the wall node with wall heating, else the prescribed wall temperature).
  std::vector<double> wall_rise_ambient_K, wall_rise_source_K;
  // Per-particle rise at the end (empty for lumped).
  std::vector<double> final_rise_ambient_K, final_rise_source_K;
  HeatBalance ambient, source;
  double total_heat_capacity_J_K = 0.0;
  int thermal_steps = 0;  // integration steps, including stability sub-steps

  double MeanRise(std::size_t k, double lambda) const {
    return mean_rise_ambient_K[k] + lambda * mean_rise_source_K[k];
  }
  std::vector<double> MeanRise(double lambda) const;
  // The camera's view of the rise: camera_gain x true rise (synthetic recordings only).
  std::vector<double> MeasuredRise(double lambda) const;
  double StdK(std::size_t k, double lambda) const;
  std::vector<double> WallRise(double lambda) const;
  std::vector<double> FinalTemperatures_K(double lambda) const;
  // Heat balance of the solution at lambda (a linear combination of the two parts).
  HeatBalance Balance(double lambda) const;
};

// ---------------------------------------------------------------------------------------------
// The particle network: explicit integration of eq. 3 for all particles (and the wall node with
// wall heating), both parts at once. Forward Euler, sub-stepped so that dt <= 1 / max_i(D_i),
// D_i = (sum of the conductances at i + ambient conductances) / C_i: this keeps every update a
// convex combination of temperatures (no overshoot; Gershgorin bounds the spectrum by 2 max D_i,
// so it is also inside the stability limit 2/lambda_max). Heat flows are antisymmetric, so the
// total energy is conserved to round-off whatever the step.

// Conductances held over one thermal step: link k joins particle i[k] with particle j[k], or with
// wall -1 - j[k] when j[k] < 0.
struct ThermalLinks {
  std::vector<std::int32_t> i, j;
  std::vector<double> conductance_W_K;
  void clear() { i.clear(); j.clear(); conductance_W_K.clear(); }
  std::size_t size() const { return i.size(); }
};

class ThermalNetwork {
 public:
  ThermalNetwork(const ThermalGeometry& geometry, const ThermalConfig& thermal,
                 const EffectsConfig& effects);

  // Advances by dt with `links` held constant. `absorbed_J` is the heat each particle absorbs at
  // lambda = 1 during the step (spread uniformly over it), `wall_generated_J` the walls' share
  // (used only with wall heating). `sqrt_speed` is the mean of sqrt(|v|) of each particle over the
  // step (may be empty unless a loss that is on needs it: Ranz-Marshall convection). A particle
  // with a link to a wall is in contact with it for the whole step (the loss effects' exposure).
  void Step(const ThermalLinks& links, std::span<const double> absorbed_J, double wall_generated_J,
            std::span<const double> sqrt_speed, double dt_s);

  // Overrides the initial temperatures (ambient part; tests, restarts).
  void SetInitialTemperatures(std::span<const double> temperature_K);
  // Relabels particles: particle i takes the state of particle from[i]. Only between particles of
  // equal heat capacity (replay mixing), so every energy stays exact.
  void Permute(std::span<const std::int32_t> from);

  double time_s() const { return time_s_; }
  std::size_t particles() const { return capacity_.size(); }
  double MeanRise(double lambda) const;
  double heat_capacity_J_K() const { return total_capacity_; }
  // Particle temperature at lambda [K].
  double Temperature_K(std::size_t i, double lambda) const;
  // Appends the current state as one row of `curve`.
  void Record(ThermalCurve& curve) const;
  // Fills the final per-particle rises and the heat balances of `curve`.
  void Finish(ThermalCurve& curve) const;
  int steps() const { return steps_; }
  // What evolves (both parts, the clock, the step count) for a restart file; the rest follows
  // from the constructor's arguments. LoadState throws InputError on a state of another size.
  void SaveState(h5::Group& group) const;
  void LoadState(const h5::Group& group);

 private:
  struct Part {
    std::vector<double> rise;  // particle rises over T0
    std::vector<double> initial;
    double wall_rise = 0.0;  // wall node (wall heating)
    double wall_initial = 0.0;
    HeatBalance balance;
  };
  static constexpr std::size_t kLosses = Effects::kLosses;
  // The drift of every ambient temperature at time t [K].
  double DriftAt(double t) const { return drift_K_s_ * t; }

  std::vector<double> radius_m_;
  ThermalConfig thermal_;
  // The effects, resolved once: the wall node, the ambient drift, the camera gain, the loss
  // effects' coefficients (per weight), reservoirs (over T0) and the exposure weights.
  WallNodeParams wall_node_;
  double drift_K_s_ = 0.0;
  double camera_gain_ = 1.0;
  bool needs_speed_ = false;
  std::vector<double> loss_coefficients_;
  std::array<double, kLosses> reservoir_rise_K_{};
  std::size_t walls_ = 0;
  std::vector<double> capacity_;      // m c_p [J/K]
  double total_capacity_ = 0.0;
  double time_s_ = 0.0;
  int steps_ = 0;
  Part ambient_, source_;
  // Scratch, reused: fluxes, the diagonal, the loss conductances [i * kLosses + k], the wall
  // contacts of the step [i * walls + w], one particle's weights.
  std::vector<double> flux_a_, flux_s_, diag_, loss_W_K_, contact_, weights_;
  std::shared_ptr<const effects::LossTermsOf<Effects>> losses_;
};

// ---------------------------------------------------------------------------------------------
// Direct mode: frames as produced by the mechanics.

class DirectThermal {
 public:
  DirectThermal(const ThermalGeometry& geometry, const ThermalConfig& thermal,
                const EffectsConfig& effects);
  // Applies one frame as a thermal step of frame.interval_s (sub-cycled when needed).
  void Consume(const ContactFrame& frame);
  // Initial temperatures other than thermal.initial_temperature_K (tests, restarts).
  void SetInitialTemperatures(std::span<const double> temperature_K) { network_.SetInitialTemperatures(temperature_K); }
  // Records the final state and the heat balances.
  ThermalCurve Finish();
  const ThermalNetwork& network() const { return network_; }
  // The network, the curve so far and the next output time (restart files).
  void SaveState(h5::Group& group) const;
  void LoadState(const h5::Group& group);

 private:
  ConductanceTable table_;
  ThermalNetwork network_;
  ThermalConfig thermal_;
  ThermalCurve curve_;
  double next_output_s_ = 0.0;
  ThermalLinks links_;
  std::vector<double> absorbed_, sqrt_speed_;
};

// ---------------------------------------------------------------------------------------------
// Heat generated per mechanism and partner (Fig. 5), independent of the thermal network.

struct HeatTally {
  // generated_J[HeatIndex(m, p)] at lambda = 1: absorbed by the particles, plus the walls' share
  // for p = particle_wall. Cumulative since the tally started.
  std::array<double, kMechanisms * kPartners> generated_J{};
  std::array<double, kMechanisms * kPartners> absorbed_J{};
  std::array<double, kMechanisms> wall_share_J{};
  double covered_s = 0.0;
  // Time series of the increments, one row per `interval_s` (0 = none).
  double interval_s = 0.0;
  std::vector<double> series_time_s;
  std::vector<std::array<double, kMechanisms * kPartners>> series_generated_J;

  void Add(const ContactFrame& frame);
  double Total_J() const;
  // Share of each mechanism in the total (Fig. 5), and of each partner kind.
  std::array<double, kMechanisms> MechanismShares() const;
  std::array<double, kPartners> PartnerShares() const;
  // Every field, the pending series row included (restart files).
  void SaveState(h5::Group& group) const;
  void LoadState(const h5::Group& group);

 private:
  std::array<double, kMechanisms * kPartners> pending_{};
  double pending_s_ = 0.0;
};

// ---------------------------------------------------------------------------------------------
// Replay: the stored window of developed flow.

// The bed as the camera sees it through the window: every particle's centre at the camera's
// frame rate (thermal.camera_frame_rate_hz). Camera frame k is taken at the contact sample
// nearest window_start_s + (k + 1) / frame_rate_hz (the first one camera period into the window,
// the last at or before its end); time_s[k] is that sample's drum time.
struct BedFrames {
  double frame_rate_hz = 0.0;  // 0: none kept (a window recorded without them, or from before them)
  std::vector<double> time_s;  // drum time of each frame
  // Per frame, per particle (particle index as in the window's geometry): x, y in the drum's
  // cross-section, seen from the front (the camera's side, +z): drum axis at the origin, x right,
  // y up [m]; `axial_m` the distance from the back wall along the axis (z) [m].
  std::vector<float> position_m;  // [frame][particle][x, y]
  std::vector<float> axial_m;     // [frame][particle]
  std::size_t frames() const { return time_s.size(); }
  // Frame k's x, y pairs (2 x particles floats) and its axial positions.
  std::span<const float> Positions(std::size_t k) const;
  std::span<const float> Axial(std::size_t k) const;
};

struct ThermalWindow {
  double window_start_s = 0.0;     // drum time at the start of the window
  double block_s = 0.0;            // thermal step = frames_per_block x sample interval
  double sample_interval_s = 0.0;
  int frames_per_block = 0;
  ThermalGeometry geometry;
  // One block per thermal step. Contacts are merged over the block's frames: a pair's radius is
  // the mean over all frames of the block (0 where absent), so the block conductance is the exact
  // time average of the sampled conductances.
  struct Block {
    std::vector<std::int32_t> i, j;
    std::vector<float> rc_geometric_m, rc_hertz_m;
    std::array<std::vector<double>, kMechanisms * kPartners> absorbed_J;  // summed over the block
    std::array<double, kMechanisms> wall_share_J{};
    std::vector<float> mean_speed_m_s, mean_sqrt_speed;  // over the block's frames
    double covered_s = 0.0;  // sum of the frames' intervals
  };
  std::vector<Block> blocks;
  BedFrames bed;  // within the complete blocks

  std::size_t particles() const { return geometry.radius_m.size(); }
  double length_s() const;
  // Generated heat over the window at lambda = 1, per mechanism x partner.
  HeatTally Tally() const;
  // Mean number of contacts per block (diagnostics).
  double MeanContacts() const;
};

// Accumulates frames into blocks of `frames_per_block` frames, and keeps bed frames at
// `camera_frame_rate_hz` (0 = none; at most one per sample, UsageError otherwise).
class WindowRecorder {
 public:
  WindowRecorder(const ThermalGeometry& geometry, int frames_per_block, double sample_interval_s,
                 double camera_frame_rate_hz = 0.0);
  // `position_m`: every particle's position at the frame's time (drum frame: DemSimulation::
  // particles().position_m), needed with bed frames; copied only at the samples nearest the
  // camera times. Throws RuntimeFailure when a bed frame is due and no positions are given, or
  // when the bed frames would exceed ThermalConfig::kMaxBedFrameValues.
  void Add(const ContactFrame& frame, std::span<const Vec3> position_m = {});
  std::size_t blocks() const { return window_.blocks.size(); }
  // Completes the window; an incomplete last block is dropped (its frames are reported).
  ThermalWindow Finish();
  // The blocks so far and the open block's sums (restart files).
  void SaveState(h5::Group& group) const;
  void LoadState(const h5::Group& group);

 private:
  void CloseBlock();
  ThermalWindow window_;
  int frames_in_block_ = 0;
  struct Entry {
    std::uint64_t key;
    float rc_geometric, rc_hertz;
  };
  std::vector<Entry> entries_;
  std::vector<double> speed_sum_, sqrt_sum_;
  std::array<std::vector<double>, kMechanisms * kPartners> absorbed_sum_;
  std::array<double, kMechanisms> wall_share_sum_{};
  double covered_s_ = 0.0;
};

// Precomputed conductances of every block under one thermal config (for repeated replays).
struct ReplayModel {
  double block_s = 0.0;
  std::vector<ThermalLinks> links;             // per block
  std::vector<std::vector<double>> absorbed_J; // per block, per particle, all mechanisms
  std::vector<double> wall_share_J;            // per block
  std::vector<std::vector<double>> sqrt_speed; // per block, per particle
};
ReplayModel BuildReplayModel(const ThermalWindow& window, const ThermalConfig& thermal);

// Integrates the network over duration_s by cycling the window; the thermal step is the window's
// block length. Output every thermal.output_interval_s. With thermal.replay_shuffle, particles of
// equal radius, mass and material are relabelled at random (seeded by `seed`) at the start of
// every cycle after the first: the window's heating pattern then falls on different particles
// each cycle, as mixing would have it, instead of heating the same ones 450 times.
// `at_row`, when given, sees the network at every row of the curve (each particle's temperature:
// ThermalNetwork::Temperature_K; particle i is the window's particle i, shuffled or not).
using ReplayRowObserver = std::function<void(const ThermalNetwork&)>;
ThermalCurve IntegrateReplay(const ThermalWindow& window, const ThermalConfig& thermal,
                             const EffectsConfig& effects, double duration_s,
                             std::uint64_t seed = 20221121);
ThermalCurve IntegrateReplay(const ThermalWindow& window, const ReplayModel& model,
                             const ThermalConfig& thermal, const EffectsConfig& effects,
                             double duration_s, std::uint64_t seed = 20221121,
                             const ReplayRowObserver& at_row = {});

// ---------------------------------------------------------------------------------------------
// Lumped: the bed as one temperature (and the walls as a second with wall heating):
//   C dT/dt   = lambda P - G (T - Tw) - Gc (T - Ta(t)) - Gr (T - Ts(t))
//   Cw dTw/dt = G (T - Tw) + lambda Pw - Gwa (Tw - Troom(t))        (wall heating; else Tw(t) fixed)
// solved exactly (matrix exponential of the affine system), so a curve costs microseconds.

struct LumpedModel {
  double heat_capacity_J_K = 0.0;     // C = sum m c_p
  double absorbed_power_W = 0.0;      // P at lambda = 1 (window mean)
  double wall_share_power_W = 0.0;    // Pw at lambda = 1
  double wall_conductance_W_K = 0.0;  // G = window mean of the summed particle-wall conductances
  double particle_conductance_W_K = 0.0;  // window mean of the summed particle-particle ones (info)
  // The loss effects' weights summed over the bed, each particle at its window-mean exposure
  // (EffectLossWeightNames(): convection.surface_area_m2 = sum 4 pi r^2, the Ranz-Marshall sums
  // sum A_i / d_i [m] and sum A_i <sqrt|v_i|> / sqrt(d_i) [m^1.5 s^-0.5], ...).
  std::array<double, Effects::kLossWeights> loss_weights{};

  // The named weight ("convection.surface_area_m2"); throws UsageError for another name.
  double& LossWeight(const std::string& name) { return loss_weights[LossWeightIndex(name)]; }
  double LossWeight(const std::string& name) const { return loss_weights[LossWeightIndex(name)]; }
  static std::size_t LossWeightIndex(const std::string& name);
  // The bed's conductance of every loss effect under `effects` [W/K], in registry order.
  std::array<double, Effects::kLosses> LossConductances_W_K(const EffectsConfig& effects) const;
};

LumpedModel LumpedModelFromWindow(const ThermalWindow& window, const ThermalConfig& thermal);

// The lumped solution at `times_s` (ascending, >= 0), both linear parts.
ThermalCurve LumpedCurve(const LumpedModel& model, const ThermalConfig& thermal,
                         const EffectsConfig& effects, std::span<const double> times_s);
// The fast path for calibration: measured mean rise (camera gain applied) at lambda [K].
std::vector<double> LumpedMeasuredRise(const LumpedModel& model, const ThermalConfig& thermal,
                                       const EffectsConfig& effects, double lambda,
                                       std::span<const double> times_s);

// Output times 0, dt, 2 dt, ..., duration (the last one included even off the grid).
std::vector<double> OutputTimes(double duration_s, double interval_s);

// ---------------------------------------------------------------------------------------------
// Stored windows on disk (HDF5 group /thermal_window; layout in docs/thermal.md).
void WriteThermalWindow(const std::filesystem::path& path, const ThermalWindow& window);
// Throws InputError naming the file and the object when the file is not a valid window.
ThermalWindow ReadThermalWindow(const std::filesystem::path& path);

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_THERMAL_H_
