#include "drumlab/solver/config.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include <fmt/format.h>

namespace drumlab::solver {

std::map<std::string, Material> SimulationConfig::PaperMaterials() {
  // Particles: section 2.1 of the paper; walls: Table 1 (simulation and real moduli, Poisson's
  // ratio, conductivity). Wall densities and heat capacities are not in the paper; they are typical
  // handbook values and only matter when a wall material is given to a particle.
  std::map<std::string, Material> m;
  m["steel"] = Material{7750.0, 40e6, 200e9, 0.24, 24.9, 460.0};
  m["acrylic"] = Material{1180.0, 0.66e6, 3300e6, 0.37, 0.19, 1470.0};
  m["mesh"] = Material{7900.0, 0.66e6, 3300e6, 0.37, 10.0, 500.0};
  m["wood_sandpaper"] = Material{600.0, 2.0e6, 10000e6, 0.30, 0.20, 1700.0};
  return m;
}

void DrumConfig::Check(config::Problems& p) const {
  if (geometry == "stl") {
    if (stl_files.empty()) p.Add("stl_files", "geometry = \"stl\" needs at least one STL file");
    if (stl_materials.size() != stl_files.size())
      p.Add("stl_materials", fmt::format("needs one material per STL file ({} files, {} materials)", stl_files.size(),
                                         stl_materials.size()));
  }
}

void PairCoefficients::Check(config::Problems& p) const {
  if (dynamic_friction > static_friction)
    p.Add("dynamic_friction", fmt::format("must not exceed static_friction ({} > {})", dynamic_friction, static_friction));
}

void SimulationConfig::Check(config::Problems& p) const {
  auto require_material = [&](const std::string& key, const std::string& name) {
    if (materials.count(name) == 0) {
      std::string known;
      for (const auto& [n, m] : materials) known += (known.empty() ? "" : ", ") + n;
      p.Add(key, fmt::format("unknown material \"{}\" (known: {})", name, known));
    }
  };
  // The contact laws are tabulated per pair of materials: their count squared is what a run holds.
  constexpr std::size_t kMaxMaterials = 256;
  if (materials.size() > kMaxMaterials)
    p.Add("materials", fmt::format("{} materials, more than the {} a config may define (kMaxMaterials in "
                                   "solver/src/config.cpp)",
                                   materials.size(), kMaxMaterials));
  require_material("particles.material", particles.material);
  require_material("drum.ring.material", drum.ring.material);
  require_material("drum.back_wall.material", drum.back_wall.material);
  require_material("drum.front_wall.material", drum.front_wall.material);
  for (std::size_t i = 0; i < drum.stl_materials.size(); ++i)
    require_material("drum.stl_materials", drum.stl_materials[i]);

  const double d_max = particles.diameter_m + 2.0 * particles.diameter_spread_m;
  if (d_max >= drum.depth_m)
    p.Add("particles.diameter_m", fmt::format("particles up to {} m do not fit in a drum {} m deep", d_max, drum.depth_m));
  if (particles.size_distribution != "monodisperse" && particles.diameter_spread_m >= 0.5 * particles.diameter_m)
    p.Add("particles.diameter_spread_m", "spread must be below half the mean diameter");
  // A quick capacity bound; the filling itself reports a precise overfill.
  const double drum_volume = std::numbers::pi * 0.25 * drum.inner_diameter_m * drum.inner_diameter_m * drum.depth_m;
  const double solid = particles.count * std::numbers::pi / 6.0 * std::pow(particles.diameter_m, 3);
  if (solid > 0.55 * drum_volume)
    p.Add("particles.count", fmt::format("{} particles fill {:.0f} % of the drum volume as solid; a random packing "
                                         "holds at most about 55 %", particles.count, 100.0 * solid / drum_volume));
  if (thermal.sample_interval_s > thermal.window_length_s)
    p.Add("thermal.sample_interval_s", "must not exceed thermal.window_length_s");

  // Bounds that keep a run finite in time and memory. They sit far above the paper's case (1800 s,
  // a 4 s window after 4 s, a drum 39 particle diameters across); a study that needs more changes
  // the constant here.
  constexpr double kMaxDurationS = 1e6;       // 11.6 days of drum time
  constexpr double kMaxDemSeconds = 600.0;    // DEM time before and in the recorded window
  constexpr double kMaxDrumToParticle = 1000.0;  // memory of the fill and the grids grows with its square
  constexpr double kMaxDriftKPerH = 100.0;    // a room that warms faster is no experiment
  if (run.duration_s > kMaxDurationS)
    p.Add("run.duration_s", fmt::format("{} s is more than the {:g} s (11.6 days) a run may last (the bound is "
                                        "kMaxDurationS in solver/src/config.cpp)",
                                        run.duration_s, kMaxDurationS));
  if (thermal.window_start_s > kMaxDemSeconds)
    p.Add("thermal.window_start_s", fmt::format("{} s of DEM before the window is more than the {:g} s allowed (the "
                                                "bound is kMaxDemSeconds in solver/src/config.cpp)",
                                                thermal.window_start_s, kMaxDemSeconds));
  if (thermal.window_length_s > kMaxDemSeconds)
    p.Add("thermal.window_length_s", fmt::format("a {} s window of DEM is more than the {:g} s allowed; replay and "
                                                 "lumped modes repeat a short window (the bound is kMaxDemSeconds in "
                                                 "solver/src/config.cpp)",
                                                 thermal.window_length_s, kMaxDemSeconds));
  if (drum.inner_diameter_m > kMaxDrumToParticle * particles.diameter_m)
    p.Add("drum.inner_diameter_m",
          fmt::format("a drum of {} m is {:.0f} particle diameters across, more than the {:g} allowed (the bound is "
                      "kMaxDrumToParticle in solver/src/config.cpp)",
                      drum.inner_diameter_m, drum.inner_diameter_m / particles.diameter_m, kMaxDrumToParticle));
  // The mesh front is the wall named front_wall: an STL drum names its walls by file, so without a
  // front_wall.stl the loss would find no wall and be zero without a word.
  if (effects.mesh_front.enabled && drum.geometry == "stl" &&
      std::none_of(drum.stl_files.begin(), drum.stl_files.end(),
                   [](const std::string& f) { return IsMeshFrontWall(std::filesystem::path(f).filename().string()); })) {
    std::string files;
    for (const auto& f : drum.stl_files) files += (files.empty() ? "" : ", ") + f;
    p.Add("effects.mesh_front.enabled",
          fmt::format("the loss goes through the mesh wall, which an STL drum gives as a file named front_wall.stl; "
                      "drum.stl_files has none ({})",
                      files));
  }
  if (std::abs(effects.ambient_drift.K_per_h) > kMaxDriftKPerH)
    p.Add("effects.ambient_drift.K_per_h", fmt::format("must be within [-{0:g}, {0:g}] K/h, got {1}", kMaxDriftKPerH,
                                                       effects.ambient_drift.K_per_h));
  // What the run will do, counted before it starts, so that a tiny step or interval is refused
  // instead of running (or writing rows) for ever. Counted only on lengths within the bounds
  // above, so that a too-long run is reported once, by its own key.
  const bool lengths_bounded = run.duration_s <= kMaxDurationS && thermal.window_start_s <= kMaxDemSeconds &&
                               thermal.window_length_s <= kMaxDemSeconds;
  constexpr double kMaxParticleSteps = 1e12;  // about a day at drumlab's 1e7 particle-steps per second
  constexpr double kMaxThermalSteps = 1e9;
  constexpr double kMaxRows = 1e7;            // rows of a stored curve or table
  constexpr double kMaxSnapshots = 1e5;
  const double dem_s = run.settle_max_s + (thermal.mode == "direct" ? run.duration_s
                                                                    : thermal.window_start_s + thermal.window_length_s);
  const double particle_steps = particles.count * dem_s / run.time_step_s;
  if (lengths_bounded && particle_steps > kMaxParticleSteps)
    p.Add("run.time_step_s",
          fmt::format("{} particles over {:g} s of DEM (settling, then {}) at a step of {} s are {:.3g} particle-steps, "
                      "more than the {:g} (about a day of wall time) a run may take (the bound is kMaxParticleSteps "
                      "in solver/src/config.cpp)",
                      particles.count, dem_s, thermal.mode == "direct" ? "the whole run" : "the recorded window",
                      run.time_step_s, particle_steps, kMaxParticleSteps));
  if (lengths_bounded && thermal.mode != "direct" && run.duration_s / thermal.replay_step_s > kMaxThermalSteps)
    p.Add("thermal.replay_step_s", fmt::format("{} s at a thermal step of {} s are {:.3g} steps, more than the {:g} "
                                               "allowed (kMaxThermalSteps in solver/src/config.cpp)",
                                               run.duration_s, thermal.replay_step_s,
                                               run.duration_s / thermal.replay_step_s, kMaxThermalSteps));
  if (lengths_bounded && run.duration_s / thermal.output_interval_s > kMaxRows)
    p.Add("thermal.output_interval_s", fmt::format("{} s every {} s are {:.3g} rows of the temperature curve, more "
                                                   "than the {:g} allowed (kMaxRows in solver/src/config.cpp)",
                                                   run.duration_s, thermal.output_interval_s,
                                                   run.duration_s / thermal.output_interval_s, kMaxRows));
  if (lengths_bounded && output.timeseries_interval_s > 0 && dem_s / output.timeseries_interval_s > kMaxRows)
    p.Add("output.timeseries_interval_s",
          fmt::format("{:g} s of DEM every {} s are {:.3g} rows of the time series, more than the {:g} allowed "
                      "(kMaxRows in solver/src/config.cpp)",
                      dem_s, output.timeseries_interval_s, dem_s / output.timeseries_interval_s, kMaxRows));
  if (lengths_bounded && output.snapshot_interval_s > 0 && dem_s / output.snapshot_interval_s > kMaxSnapshots)
    p.Add("output.snapshot_interval_s",
          fmt::format("{:g} s of DEM every {} s are {:.3g} particle snapshots, more than the {:g} allowed "
                      "(kMaxSnapshots in solver/src/config.cpp)",
                      dem_s, output.snapshot_interval_s, dem_s / output.snapshot_interval_s, kMaxSnapshots));
  // Each restart rewrites one file, so the count bounds the time spent writing, not the disk.
  constexpr double kMaxRestarts = 1e5;
  if (lengths_bounded && run.restart_every_s > 0 && dem_s / run.restart_every_s > kMaxRestarts)
    p.Add("run.restart_every_s",
          fmt::format("{:g} s of DEM every {} s are {:.3g} restart files, more than the {:g} allowed "
                      "(kMaxRestarts in solver/src/config.cpp)",
                      dem_s, run.restart_every_s, dem_s / run.restart_every_s, kMaxRestarts));
  // A window keeps a bed frame at the contact sample nearest each camera time: the samples must
  // come at least as often as the camera's frames, and the frames' positions fit in memory.
  if (thermal.camera_frame_rate_hz * thermal.sample_interval_s > 1.0)
    p.Add("thermal.camera_frame_rate_hz",
          fmt::format("a bed frame every {:.4g} s is more often than the contact samples every {} s "
                      "(thermal.sample_interval_s); lower the rate or the interval",
                      1.0 / thermal.camera_frame_rate_hz, thermal.sample_interval_s));
  const double bed_values = std::floor(thermal.window_length_s * thermal.camera_frame_rate_hz) * particles.count;
  if (lengths_bounded && thermal.mode != "direct" && bed_values > ThermalConfig::kMaxBedFrameValues)
    p.Add("thermal.camera_frame_rate_hz",
          fmt::format("{:g} s of window at {} Hz for {} particles are {:.3g} particle positions to keep, more than "
                      "the {:g} allowed (ThermalConfig::kMaxBedFrameValues in solver/include/drumlab/solver/config.h)",
                      thermal.window_length_s, thermal.camera_frame_rate_hz, particles.count, bed_values,
                      ThermalConfig::kMaxBedFrameValues));
  if (thermal.sample_interval_s < run.time_step_s)
    p.Add("thermal.sample_interval_s", fmt::format("must be at least one time step ({} s)", run.time_step_s));
}

SimulationConfig LoadSimulationConfig(const config::Document& doc, const std::vector<std::string>& extra_sections) {
  SimulationConfig cfg;
  config::Loader loader(doc);
  for (const std::string& s : extra_sections) loader.Ignore(s);
  loader.Section("", cfg).Finish();
  cfg.base_dir = doc.base_dir().string();
  return cfg;
}

std::string ToToml(const SimulationConfig& config) {
  SimulationConfig copy = config;
  return config::ToToml(copy);
}

}  // namespace drumlab::solver
