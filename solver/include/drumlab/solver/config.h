// Configuration of a drum run: geometry, materials, contact law, run control, thermal model and
// the extra heat-transfer effects used by the gap diagnosis. SI units, temperatures in kelvin.
// Defaults are the paper's case (Rangel et al., CILAMCE 2022, section 2.2 and Table 1).
#ifndef DRUMLAB_SOLVER_CONFIG_H_
#define DRUMLAB_SOLVER_CONFIG_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "drumlab/core/config.h"
#include "drumlab/solver/contact_models.h"
#include "drumlab/solver/effects/registry.h"

namespace drumlab::solver {

// The longest interval or step a config may give [s]: its count in time steps must stay an integer
// (1e6 s is also the longest run, kMaxDurationS in config.cpp).
inline constexpr double kMaxInterval = 1e6;

struct Material {
  double density_kg_m3 = 7750.0;
  double youngs_modulus_Pa = 40e6;         // value used in the simulation (softened)
  double youngs_modulus_real_Pa = 200e9;   // physical value, for the contact-radius correction
  double poisson_ratio = 0.24;
  double conductivity_W_mK = 24.9;
  double heat_capacity_J_kgK = 460.0;

  template <class V>
  void Visit(V& v) {
    // Physical ranges, wide enough for any solid (aerogel to osmium, rubber to diamond): values
    // outside them only blow the integration up or give non-finite heat, long after the start.
    v.Field("density_kg_m3", density_kg_m3, "density [kg/m3]", config::InRange(1.0, 1e5));
    v.Field("youngs_modulus_Pa", youngs_modulus_Pa, "Young's modulus in the simulation [Pa]",
            config::InRange(1e3, 1e13));
    v.Field("youngs_modulus_real_Pa", youngs_modulus_real_Pa, "physical Young's modulus [Pa]",
            config::InRange(1e3, 1e13));
    // ν = −1 makes the contact modulus E/(1 − ν²) infinite.
    v.Field("poisson_ratio", poisson_ratio, "Poisson's ratio [-]", config::InRange(-0.99, 0.5));
    v.Field("conductivity_W_mK", conductivity_W_mK, "thermal conductivity [W/(m K)]",
            config::InRange(1e-4, 1e4));
    v.Field("heat_capacity_J_kgK", heat_capacity_J_kgK, "specific heat capacity [J/(kg K)]",
            config::InRange(1.0, 1e5));
  }
};

struct WallConfig {
  std::string material;
  template <class V>
  void Visit(V& v) {
    v.Field("material", material, "name of an entry of [materials]");
  }
};

struct DrumConfig {
  double inner_diameter_m = 0.25;
  double depth_m = 0.0127;
  double rpm = 55.0;                     // drum speed [rev/min], positive = counter-clockwise seen from the front
  double axis_tilt_deg = 0.0;            // 0 = horizontal axis (the paper)
  std::string geometry = "analytic";     // "analytic" (cylinder + two discs) or "stl"
  std::vector<std::string> stl_files;    // one wall per file, relative to the config file
  std::vector<std::string> stl_materials;  // material of each STL wall
  double stl_scale = 1.0;                // multiplies STL coordinates (e.g. 1e-3 for mm files)
  WallConfig ring{"wood_sandpaper"};
  WallConfig back_wall{"acrylic"};
  WallConfig front_wall{"mesh"};

  template <class V>
  void Visit(V& v) {
    v.Field("inner_diameter_m", inner_diameter_m, "inner diameter of the ring [m]", config::Positive());
    v.Field("depth_m", depth_m, "distance between the back and front walls [m]", config::Positive());
    v.Field("rpm", rpm, "rotation speed [rev/min]", config::InRange(-600.0, 600.0));
    v.Field("axis_tilt_deg", axis_tilt_deg, "tilt of the rotation axis from horizontal [deg]",
            config::InRange(-90.0, 90.0));
    v.Field("geometry", geometry, "wall representation", config::OneOf({"analytic", "stl"}));
    v.Field("stl_files", stl_files, "STL wall files (ASCII or binary), drum frame, axis along z");
    v.Field("stl_materials", stl_materials, "material of each STL file");
    v.Field("stl_scale", stl_scale, "scale applied to STL coordinates", config::Positive());
    v.Section("ring", ring);
    v.Section("back_wall", back_wall);
    v.Section("front_wall", front_wall);
  }
  void Check(config::Problems& p) const;
};

struct ParticlesConfig {
  int count = 800;
  double diameter_m = 0.00635;
  std::string size_distribution = "monodisperse";  // "monodisperse", "uniform", "normal"
  double diameter_spread_m = 0.0;  // half width (uniform) or standard deviation (normal)
  std::string material = "steel";
  std::uint64_t seed = 20221121;   // filling is deterministic for a seed
  // "random": random sequential insertion in the whole drum volume, no overlaps (LIGGGHTS
  // insert/pack), particles at rest, then a pour under gravity. "lattice": two flat hexagonal
  // layers against the end walls (z conserved in an analytic drum, end walls unloaded: a 2-D bed,
  // kept only to compare with runs pinned to planes).
  std::string fill = "random";
  int fill_attempts = 1000;        // random fill: tries per particle before it is refused
  // Packing ensemble: K beds filled with seeds seed, seed + 1, ..., seed + K - 1. In a drum two
  // grains deep the flow depends on the packing, so a condition's result is the ensemble mean
  // with the spread over packings as model uncertainty.
  int packings = 1;

  template <class V>
  void Visit(V& v) {
    v.Field("count", count, "number of particles", config::InRange(1, 1e7));
    v.Field("diameter_m", diameter_m, "mean particle diameter [m]", config::Positive());
    v.Field("size_distribution", size_distribution, "diameter distribution",
            config::OneOf({"monodisperse", "uniform", "normal"}));
    v.Field("diameter_spread_m", diameter_spread_m, "half width or std of the diameter [m]",
            config::NonNegative());
    v.Field("material", material, "name of an entry of [materials]");
    v.Field("seed", seed, "random seed of the filling (packing k of an ensemble uses seed + k)");
    v.Field("fill", fill, "how the drum is filled", config::OneOf({"random", "lattice"}));
    v.Field("fill_attempts", fill_attempts, "random fill: insertion tries per particle", config::InRange(1, 1e6));
    v.Field("packings", packings, "packings (seeds) per condition: the ensemble size", config::InRange(1, 64));
  }
};

// Coefficients of one kind of pair (Coulomb friction, rolling resistance, restitution).
struct PairCoefficients {
  double static_friction = 0.8;
  double dynamic_friction = 0.5;
  double rolling_friction = 0.03;  // mu_r of Ai et al. 2011 model A (lever arm = mu_r R)
  double restitution = 0.6;

  template <class V>
  void Visit(V& v) {
    v.Field("static_friction", static_friction, "Coulomb coefficient to break sticking", config::InRange(0.0, 10.0));
    v.Field("dynamic_friction", dynamic_friction, "Coulomb coefficient while sliding", config::InRange(0.0, 10.0));
    // A rolling torque of μ_r·R·F: beyond μ_r = 1 the lever arm exceeds the radius.
    v.Field("rolling_friction", rolling_friction, "rolling resistance coefficient", config::InRange(0.0, 1.0));
    v.Field("restitution", restitution, "normal coefficient of restitution", config::InRange(0.0, 1.0));
  }
  void Check(config::Problems& p) const;
};

// The contact law: one sub-model of each kind by registry name (docs/contact-models.md).
struct ContactConfig {
  std::string normal = "hertz";      // normal elastic model; also sets the critical time step
  std::string damping = "thornton";  // Thornton et al. 2013 gamma(e), or "tsuji"
  std::string rolling = "constant_torque";  // Ai et al. 2011 model A
  bool wall_rotation_in_rolling = true;  // false reproduces Kratos, which ignores the wall's spin
  std::string rolling_lever_arm = "min_radius";  // Kratos min(R_i, R_j); "effective_radius" R* (LIGGGHTS)
  // "stick_slip": mu_s breaks sticking, mu_k while sliding (per-contact state); "velocity_decay":
  // mu decays from mu_s to mu_k with the slip speed as in Kratos' Coulomb laws.
  std::string friction = "stick_slip";
  // The models' own parameters (e.g. velocity_decay's friction_decay_s_m), declared by each model
  // and visited after its kind's key.
  ContactModelParameters model_parameters = DefaultContactModelParameters();
  PairCoefficients particle_particle;
  PairCoefficients particle_wall;

  template <class V>
  void Visit(V& v) {
    v.Field("normal", normal, "normal elastic model", config::OneOf(ContactModelNames(ContactModelKind::kNormal)));
    VisitContactModelParameters(v, ContactModelKind::kNormal, model_parameters);
    v.Field("damping", damping, "normal/tangential damping model",
            config::OneOf(ContactModelNames(ContactModelKind::kDamping)));
    VisitContactModelParameters(v, ContactModelKind::kDamping, model_parameters);
    v.Field("rolling", rolling, "rolling resistance model",
            config::OneOf(ContactModelNames(ContactModelKind::kRolling)));
    VisitContactModelParameters(v, ContactModelKind::kRolling, model_parameters);
    v.Field("wall_rotation_in_rolling", wall_rotation_in_rolling,
            "use the wall's angular velocity in the relative rolling velocity");
    v.Field("rolling_lever_arm", rolling_lever_arm, "lever arm of the rolling torque",
            config::OneOf(ContactModelNames(ContactModelKind::kRollingLeverArm)));
    VisitContactModelParameters(v, ContactModelKind::kRollingLeverArm, model_parameters);
    v.Field("friction", friction, "Coulomb friction law",
            config::OneOf(ContactModelNames(ContactModelKind::kFriction)));
    VisitContactModelParameters(v, ContactModelKind::kFriction, model_parameters);
    v.Section("particle_particle", particle_particle);
    v.Section("particle_wall", particle_wall);
  }
};

struct RunConfig {
  double duration_s = 1800.0;  // drum time after the bed has settled
  double time_step_s = 1e-5;
  int threads = 2;
  double max_critical_fraction = 0.35;  // refuse dt above this fraction of the Rayleigh/Hertz step
  double settle_max_s = 3.0;            // settling stops at rest or after this much time
  double settle_kinetic_energy_J = 1e-7;  // "at rest" threshold on the bed's kinetic energy
  double neighbour_skin_m = 0.0008;     // Verlet skin
  int log_every_steps = 20000;
  std::string restart_from;             // HDF5 restart file to continue from ("" = fill and settle)
  double restart_every_s = 0.0;         // OUT/restart.h5 every this much drum time (0 = none)
  // Blow-up limits on overlap / R. With the paper's softened moduli the 55 rpm drum reaches 7.7 %
  // between particles and 28 % at the 0.66-2 MPa walls (measured), so 5 % would stop it.
  double max_overlap_ratio = 0.15;      // blow-up: a particle-particle overlap above this fraction of R
  double max_wall_overlap_ratio = 0.5;  // blow-up: a particle-wall overlap above this fraction of R

  template <class V>
  void Visit(V& v) {
    v.Field("duration_s", duration_s, "drum time to simulate after settling [s]", config::NonNegative());
    v.Field("time_step_s", time_step_s, "mechanical time step [s]", config::InRange(1e-12, 1.0));
    v.Field("threads", threads, "OpenMP threads", config::InRange(1, config::kMaxThreads));
    v.Field("max_critical_fraction", max_critical_fraction,
            "largest allowed dt as a fraction of the Rayleigh/Hertz critical step", config::InRange(1e-6, 1.0));
    v.Field("settle_max_s", settle_max_s, "longest settling time [s]", config::InRange(1e-3, 600.0));
    v.Field("settle_kinetic_energy_J", settle_kinetic_energy_J, "kinetic energy at rest [J]",
            config::Positive());
    v.Field("neighbour_skin_m", neighbour_skin_m, "Verlet skin of the neighbour list [m]", config::Positive());
    v.Field("log_every_steps", log_every_steps, "steps between log-table rows", config::InRange(1, 1e12));
    v.Field("restart_from", restart_from, "HDF5 restart file to continue from");
    v.Field("restart_every_s", restart_every_s,
            "drum time between restart files (OUT/restart.h5, for simulate --resume), 0 = none [s]",
            config::InRange(0.0, kMaxInterval));
    v.Field("max_overlap_ratio", max_overlap_ratio,
            "blow-up when a particle-particle overlap exceeds this fraction of R", config::InRange(1e-6, 1.0));
    v.Field("max_wall_overlap_ratio", max_wall_overlap_ratio,
            "blow-up when a particle-wall overlap exceeds this fraction of R", config::InRange(1e-6, 1.0));
  }
};

struct ThermalConfig {
  // Bound on the particle positions a window's bed frames hold (frames x particles, 12 bytes
  // each): 4e7 is 480 MB, far above the paper's 4 s at 30 Hz of 800 particles (96e3).
  static constexpr double kMaxBedFrameValues = 4e7;
  bool enabled = true;
  double lambda = 1.0;  // heat conversion coefficient of eq. 7 (paper: 0.30 at 15 rpm, 0.19 at 55 rpm)
  std::string mode = "replay";  // "direct", "replay", "lumped"
  double initial_temperature_K = 293.15;
  double wall_temperature_K = 293.15;
  std::string contact_radius = "geometric";  // overlap circle (Kratos) or "hertz" sqrt(R* delta)
  std::string radius_correction = "zhou";    // eq. 12 exponent 0.2; "same_force" 1/3; "none"
  std::string partition = "equal";           // eq. 6 share 0.5, or "conductivity" k_i/(k_i+k_j)
  double direct_step_s = 0.0;    // thermal step of direct mode; 0 = automatic (checked stable)
  double window_start_s = 4.0;   // developed-flow time before the recorded window starts [s]
  double window_length_s = 4.0;  // recorded window [s]
  double sample_interval_s = 0.002;  // interval between recorded contact samples [s]
  double replay_step_s = 0.1;    // thermal step of replay and lumped modes [s]
  // Rate of the bed frames a recorded window keeps (ThermalWindow::bed, the bed as the camera
  // sees it). 30 Hz: the paper's camera is a FLIR A700-EST (section 2.1, which gives no rate);
  // the A700 streams full frames at 30 Hz (FLIR's A400/A500/A700 datasheet, unverified here), the
  // rate of the 30 Hz FLIR sample file (thermography-notes.md §2) and of the synthetic camera
  // (thermography::SceneOptions::frame_rate_hz). 0 = no bed frames.
  double camera_frame_rate_hz = 30.0;
  double output_interval_s = 10.0;  // interval of the stored temperature curve [s]
  bool adiabatic_walls = false;  // no particle-wall conduction (energy-balance checks)
  // Replay: relabel identical particles at random at each new cycle of the window, so a particle
  // that happened to be heated in the window is not heated again every cycle (mixing).
  bool replay_shuffle = true;

  template <class V>
  void Visit(V& v) {
    v.Field("enabled", enabled, "solve the thermal model");
    v.Field("lambda", lambda, "heat conversion coefficient of dissipated power", config::InRange(0.0, 1.0));
    v.Field("mode", mode, "long-time integration", config::OneOf({"direct", "replay", "lumped"}));
    v.Field("initial_temperature_K", initial_temperature_K, "initial temperature [K]", config::Positive());
    v.Field("wall_temperature_K", wall_temperature_K, "fixed wall temperature [K]", config::Positive());
    v.Field("contact_radius", contact_radius, "simulated contact radius",
            config::OneOf({"geometric", "hertz"}));
    v.Field("radius_correction", radius_correction, "softened-modulus correction of the contact radius",
            config::OneOf({"zhou", "same_force", "none"}));
    v.Field("partition", partition, "share of generated heat per partner",
            config::OneOf({"equal", "conductivity"}));
    // Intervals and steps are at most kMaxInterval: their counts in time steps must stay integers.
    v.Field("direct_step_s", direct_step_s, "thermal step in direct mode, 0 = automatic [s]",
            config::InRange(0.0, kMaxInterval));
    v.Field("window_start_s", window_start_s, "start of the recorded window after settling [s]",
            config::NonNegative());
    v.Field("window_length_s", window_length_s, "length of the recorded window [s]", config::Positive());
    v.Field("sample_interval_s", sample_interval_s, "interval of recorded contact samples [s]",
            config::InRange(1e-12, kMaxInterval));
    v.Field("replay_step_s", replay_step_s, "thermal step of replay/lumped integration [s]",
            config::InRange(1e-12, kMaxInterval));
    v.Field("camera_frame_rate_hz", camera_frame_rate_hz,
            "rate of the bed frames (particle positions as the camera sees them) a window keeps, 0 = none [Hz]",
            config::InRange(0.0, 1000.0));
    v.Field("output_interval_s", output_interval_s, "interval of the stored temperature curve [s]",
            config::InRange(1e-12, kMaxInterval));
    v.Field("adiabatic_walls", adiabatic_walls, "no particle-wall conduction (energy-balance checks)");
    v.Field("replay_shuffle", replay_shuffle,
            "replay: relabel identical particles at random at each cycle of the window (mixing)");
  }
};

// Extra heat-transfer effects for the gap diagnosis, each off by default: one section per effect
// of the registry (drumlab/solver/effects/registry.h), which names them and gives each its keys.
struct EffectsConfig : Effects::Slots {
  template <class V>
  void Visit(V& v) {
    Effects::ForEach([&]<class E>() { v.Section(E::kName, E::Of(*this)); });
  }
};

struct OutputConfig {
  double snapshot_interval_s = 0.0;     // HDF5 particle snapshots; 0 = only the final state
  double timeseries_interval_s = 0.01;  // energy/observable table
  template <class V>
  void Visit(V& v) {
    v.Field("snapshot_interval_s", snapshot_interval_s, "interval of particle snapshots, 0 = final only [s]",
            config::InRange(0.0, kMaxInterval));
    v.Field("timeseries_interval_s", timeseries_interval_s, "interval of the time-series table [s]",
            config::InRange(1e-12, kMaxInterval));
  }
};

// Everything a drum run reads. The materials map starts with the paper's four materials.
struct SimulationConfig {
  DrumConfig drum;
  ParticlesConfig particles;
  std::map<std::string, Material> materials = PaperMaterials();
  ContactConfig contact;
  RunConfig run;
  ThermalConfig thermal;
  EffectsConfig effects;
  OutputConfig output;
  std::string base_dir;  // directory of the config file, for relative paths (not a key)

  template <class V>
  void Visit(V& v) {
    v.Section("drum", drum);
    v.Section("particles", particles);
    v.Map("materials", materials);
    v.Section("contact", contact);
    v.Section("run", run);
    v.Section("thermal", thermal);
    v.Section("effects", effects);
    v.Section("output", output);
  }
  void Check(config::Problems& p) const;

  const Material& ParticleMaterial() const { return materials.at(particles.material); }
  static std::map<std::string, Material> PaperMaterials();
};

// Reads a simulation config; `extra_sections` are top-level tables owned by other components
// (e.g. "calibration") that are not errors here. Throws config::ConfigError with every problem.
SimulationConfig LoadSimulationConfig(const config::Document& doc,
                                      const std::vector<std::string>& extra_sections = {});

// The effective configuration as TOML (written beside every result).
std::string ToToml(const SimulationConfig& config);

}  // namespace drumlab::solver

#endif  // DRUMLAB_SOLVER_CONFIG_H_
