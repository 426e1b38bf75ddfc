// solver::Run: mechanics plus the thermal model in the chosen mode, and the result files.
#include "drumlab/solver/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/run_info.h"
#include "drumlab/h5/h5.h"
#include "ensemble.h"
#include "run_restart.h"
#include "thermal_io.h"

namespace drumlab::solver {

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// n such that n * unit == value within 1e-6 relative, or -1.
long long WholeMultiple(double value, double unit) {
  if (!(unit > 0.0) || !(value > 0.0)) return -1;
  const double q = value / unit;
  const long long n = std::llround(q);
  if (n < 1 || std::abs(q - static_cast<double>(n)) > 1e-6 * std::max(1.0, q)) return -1;
  return n;
}

double FrameInterval(const ThermalConfig& t) {
  if (t.mode == "direct" && t.direct_step_s > 0.0) return t.direct_step_s;
  return t.sample_interval_s;
}

nlohmann::json BalanceJson(const HeatBalance& b) {
  nlohmann::json j = {{"generated_absorbed_J", b.generated_absorbed_J},
                      {"generated_wall_J", b.generated_wall_J},
                      {"particles_to_walls_J", b.particles_to_walls_J},
                      {"walls_to_room_J", b.walls_to_room_J},
                      {"particle_energy_change_J", b.particle_energy_change_J},
                      {"wall_energy_change_J", b.wall_energy_change_J},
                      {"residual_J", b.Residual_J()}};
  const std::vector<std::string> keys = EffectLossKeys();
  for (std::size_t k = 0; k < keys.size(); ++k) j[keys[k]] = b.losses_J[k];
  return j;
}

// The loss effects' weights by name ("convection.surface_area_m2", ...).
nlohmann::json LossWeightsJson(const LumpedModel& m) {
  nlohmann::json j = nlohmann::json::object();
  const std::vector<std::string> names = EffectLossWeightNames();
  for (std::size_t f = 0; f < names.size(); ++f) j[names[f]] = m.loss_weights[f];
  return j;
}

nlohmann::json LumpedJson(const LumpedModel& m) {
  return {{"heat_capacity_J_K", m.heat_capacity_J_K},
          {"absorbed_power_W", m.absorbed_power_W},
          {"wall_share_power_W", m.wall_share_power_W},
          {"wall_conductance_W_K", m.wall_conductance_W_K},
          {"particle_conductance_W_K", m.particle_conductance_W_K},
          {"loss_weights", LossWeightsJson(m)}};
}

void WriteLumped(h5::Group& g, const LumpedModel& m) {
  g.SetAttribute("heat_capacity_J_K", m.heat_capacity_J_K);
  g.SetAttribute("absorbed_power_W", m.absorbed_power_W);
  g.SetAttribute("wall_share_power_W", m.wall_share_power_W);
  g.SetAttribute("wall_conductance_W_K", m.wall_conductance_W_K);
  g.SetAttribute("particle_conductance_W_K", m.particle_conductance_W_K);
  const std::vector<std::string> names = EffectLossWeightNames();
  for (std::size_t f = 0; f < names.size(); ++f) g.SetAttribute(names[f], m.loss_weights[f]);
}

}  // namespace

bool RunOptions::IsValid(std::string* why) const {
  auto fail = [&](std::string reason) {
    if (why) *why = std::move(reason);
    return false;
  };
  const ThermalConfig& t = config.thermal;
  if (resume && out_dir.empty()) return fail("--resume needs the output folder of the run to continue");
  if (resume && !window_from.empty()) return fail("--resume continues new mechanics; a stored window (--window) runs none");
  if (!window_from.empty()) {
    if (!t.enabled) return fail("a stored window (--window) needs thermal.enabled = true");
    if (t.mode == "direct") {
      return fail("thermal.mode = \"direct\" needs new mechanics; a stored window runs in replay or lumped mode");
    }
    return true;
  }
  if (!t.enabled) return true;
  const double dt = config.run.time_step_s;
  const double frame = FrameInterval(t);
  if (frame < dt * (1.0 - 1e-9)) {
    return fail(fmt::format("thermal frame interval {} s is shorter than the time step {} s", frame, dt));
  }
  if (t.mode == "replay" || t.mode == "lumped") {
    if (WholeMultiple(t.replay_step_s, t.sample_interval_s) < 0) {
      return fail(fmt::format("thermal.replay_step_s = {} s must be a whole multiple of thermal.sample_interval_s = {} s",
                              t.replay_step_s, t.sample_interval_s));
    }
    if (WholeMultiple(t.window_length_s, t.replay_step_s) < 0) {
      return fail(fmt::format("thermal.window_length_s = {} s must be a whole multiple of thermal.replay_step_s = {} s",
                              t.window_length_s, t.replay_step_s));
    }
  }
  return true;
}

nlohmann::json HeatJson(const HeatTally& tally, double lambda) {
  nlohmann::json j = nlohmann::json::object();
  for (int m = 0; m < kMechanisms; ++m) {
    nlohmann::json per = nlohmann::json::object();
    for (int p = 0; p < kPartners; ++p) per[kPartnerNames[p]] = lambda * tally.generated_J[m * kPartners + p];
    j[kMechanismNames[m]] = per;
  }
  j["total"] = lambda * tally.Total_J();
  return j;
}

nlohmann::json RunSummary::ToJson() const {
  nlohmann::json j = ran_mechanics ? solver::ToJson(mechanics) : nlohmann::json::object();
  j["thermal_mode"] = thermal_mode;
  j["lambda"] = lambda;
  j["mean_temperature_rise_K"] = mean_temperature_rise_K;
  j["heat_generated_J"] = HeatJson(heat, lambda);
  nlohmann::json t;
  t["enabled"] = thermal_enabled;
  if (thermal_enabled) {
    t["duration_s"] = curve.time_s.empty() ? 0.0 : curve.time_s.back();
    t["measured_rise_K"] = measured_rise_K;
    t["temperature_std_K"] = temperature_std_K;
    t["temperature_min_K"] = temperature_min_K;
    t["temperature_max_K"] = temperature_max_K;
    t["heat_capacity_J_K"] = curve.total_heat_capacity_J_K;
    t["thermal_steps"] = curve.thermal_steps;
    t["heat_balance_J"] = BalanceJson(curve.Balance(lambda));
    // lambda = 1 responses, for calibrating lambda without a new run.
    t["final_rise_source_K"] = curve.mean_rise_source_K.empty() ? 0.0 : curve.mean_rise_source_K.back();
    t["final_rise_ambient_K"] = curve.mean_rise_ambient_K.empty() ? 0.0 : curve.mean_rise_ambient_K.back();
    const HeatTally& shares_from = window_heat.covered_s > 0.0 ? window_heat : heat;
    const auto ms = shares_from.MechanismShares();
    const auto ps = shares_from.PartnerShares();
    for (int m = 0; m < kMechanisms; ++m) t["mechanism_share"][kMechanismNames[m]] = ms[m];
    for (int p = 0; p < kPartners; ++p) t["partner_share"][kPartnerNames[p]] = ps[p];
    if (window_heat.covered_s > 0.0) {
      const double power = window_heat.Total_J() / window_heat.covered_s;
      t["window"] = {{"length_s", window_heat.covered_s},
                     {"generated_power_W", power},
                     {"heat_generated_J", HeatJson(window_heat, lambda)}};
      t["lumped"] = LumpedJson(lumped);
      // Energy conservation bounds the rise: all the dissipated power (walls' share included)
      // kept by the particles, no loss at all, over the whole curve.
      const double duration = curve.time_s.empty() ? 0.0 : curve.time_s.back();
      if (lumped.heat_capacity_J_K > 0.0) {
        const double bound = power * duration / lumped.heat_capacity_J_K;
        t["energy_bound_K"] = {{"duration_s", duration},
                               {"dissipated_power_W", power},
                               {"heat_capacity_J_K", lumped.heat_capacity_J_K},
                               {"lambda_1", bound},
                               {"at_lambda", lambda * bound}};
      }
    }
  }
  if (packings.size() > 1) {
    nlohmann::json e;
    e["packings"] = packings.size();
    std::vector<std::uint64_t> seeds;
    std::vector<std::string> regimes;
    for (const PackingResult& p : packings) {
      seeds.push_back(p.seed);
      regimes.push_back(p.regime);
    }
    e["seeds"] = seeds;
    e["regime"] = regimes;
    e["folders"] = nlohmann::json::array();
    for (std::size_t k = 0; k < packings.size(); ++k) e["folders"].push_back(fmt::format("packing_{}", k));
    auto spread = [&](const char* name, double PackingResult::*m) {
      std::vector<double> v;
      for (const PackingResult& p : packings) v.push_back(p.*m);
      const internal::MeanStd ms = internal::MeanAndStd(v);
      e[name] = {{"mean", ms.mean}, {"std", ms.std}, {"values", v}};
    };
    spread("centre_of_mass_angle_deg", &PackingResult::centre_of_mass_angle_deg);
    spread("dynamic_angle_of_repose_deg", &PackingResult::dynamic_angle_of_repose_deg);
    spread("end_wall_weight_share", &PackingResult::end_wall_weight_share);
    spread("generated_power_W", &PackingResult::generated_power_W);
    spread("mean_temperature_rise_K", &PackingResult::mean_temperature_rise_K);
    j["ensemble"] = e;
  }
  t["mechanics_wall_s"] = mechanics_wall_s;
  t["thermal_wall_s"] = thermal_wall_s;
  j["thermal"] = t;
  j["total_wall_s"] = total_wall_s;
  return j;
}

std::string RunSummary::BriefReport() const {
  std::string s;
  if (ran_mechanics) {
    s += fmt::format("mechanics: {} particles, {:.3f} s drum time, {} steps, {:.1f} s wall ({:.3g} particle-steps/s)\n",
                     mechanics.particles, mechanics.simulated_time_s, mechanics.steps, mechanics.wall_time_s,
                     mechanics.particle_steps_per_s);
  }
  if (thermal_enabled) {
    s += fmt::format("thermal ({}): lambda {:.3f}, mean rise {:.4f} K after {:.0f} s (std {:.4f} K), heat {:.4g} J, "
                     "{:.2f} s wall\n",
                     thermal_mode, lambda, mean_temperature_rise_K, curve.time_s.empty() ? 0.0 : curve.time_s.back(),
                     temperature_std_K, lambda * heat.Total_J(), thermal_wall_s);
  }
  return s;
}

namespace {

PackingResult ResultOf(const RunSummary& s, std::uint64_t seed) {
  PackingResult p;
  p.seed = seed;
  p.regime = s.mechanics.regime;
  p.centre_of_mass_angle_deg = s.mechanics.centre_of_mass_angle_deg;
  p.dynamic_angle_of_repose_deg = s.mechanics.dynamic_angle_of_repose_deg;
  p.end_wall_weight_share = s.mechanics.settled_packing.end_wall_weight_share;
  const HeatTally& h = s.window_heat.covered_s > 0.0 ? s.window_heat : s.heat;
  p.generated_power_W = h.covered_s > 0.0 ? h.Total_J() / h.covered_s : 0.0;
  p.mean_temperature_rise_K = s.mean_temperature_rise_K;
  if (s.thermal_enabled && !s.curve.time_s.empty()) p.measured_rise_K = s.curve.MeasuredRise(s.lambda);
  return p;
}

void SetFinalTemperatures(RunSummary& out, double lambda) {
  const std::size_t last = out.curve.time_s.size() - 1;
  out.mean_temperature_rise_K = out.curve.MeanRise(last, lambda);
  out.measured_rise_K = out.curve.camera_gain * out.mean_temperature_rise_K;
  out.temperature_std_K = out.curve.StdK(last, lambda);
  const std::vector<double> final_t = out.curve.FinalTemperatures_K(lambda);
  if (!final_t.empty()) {
    out.temperature_min_K = *std::min_element(final_t.begin(), final_t.end());
    out.temperature_max_K = *std::max_element(final_t.begin(), final_t.end());
  } else {
    out.temperature_min_K = out.temperature_max_K = out.curve.initial_temperature_K + out.mean_temperature_rise_K;
  }
}

// results.h5, curve.csv and summary.json of a run (or of an ensemble: `window` null, the curve's
// std_K the spread over packings).
void WriteResults(const RunOptions& options, const RunSummary& out, const ThermalGeometry& geometry,
                  const ThermalWindow* window) {
  const SimulationConfig& cfg = options.config;
  const ThermalConfig& th = cfg.thermal;
  const bool ensemble = out.packings.size() > 1;
  h5::WriteAtomically(options.out_dir / "results.h5", [&](h5::File& file) {
    h5::Group root = file.CreateGroup("thermal");
    root.SetAttribute("mode", out.thermal_mode);
    root.SetAttribute("lambda", th.lambda);
    root.SetAttribute("contact_radius", th.contact_radius);
    root.SetAttribute("radius_correction", th.radius_correction);
    root.SetAttribute("partition", th.partition);
    if (th.enabled && !out.curve.time_s.empty()) {
      h5::Group curve = root.CreateGroup("curve");
      WriteThermalCurve(curve, out.curve, th.lambda);
    }
    h5::Group heat = root.CreateGroup("heat");
    WriteHeatTally(heat, out.heat, th.lambda);
    if (out.window_heat.covered_s > 0.0) {
      h5::Group wheat = root.CreateGroup("window_heat");
      WriteHeatTally(wheat, out.window_heat, th.lambda);
      h5::Group lumped = root.CreateGroup("lumped");
      WriteLumped(lumped, out.lumped);
    }
    if (window != nullptr && options.store_window) {
      h5::Group w = root.CreateGroup("window");
      WriteThermalWindow(w, *window);
    }
    if (ensemble) {
      h5::Group e = root.CreateGroup("ensemble");
      e.SetAttribute("packings", static_cast<double>(out.packings.size()));
      e.SetAttribute("note", "curve, heat, window_heat and lumped are ensemble means; final holds the first packing's "
                             "particles; each packing's full results are in packing_<k>/results.h5");
      std::vector<double> seeds, power;
      for (const PackingResult& p : out.packings) {
        seeds.push_back(static_cast<double>(p.seed));
        power.push_back(p.generated_power_W);
      }
      e.WriteDoubles("seed", seeds, {seeds.size()});
      e.WriteDoubles("generated_power_W", power, {power.size()}, "W");
      if (!out.packings[0].measured_rise_K.empty()) {
        const std::size_t n = out.packings[0].measured_rise_K.size();
        std::vector<double> rises;
        for (const PackingResult& p : out.packings) rises.insert(rises.end(), p.measured_rise_K.begin(), p.measured_rise_K.end());
        e.WriteDoubles("measured_rise_K", rises, {out.packings.size(), n}, "K");
      }
    }
    // The paper's Fig. 4: final particle temperatures over their positions.
    h5::Group fin = root.CreateGroup("final");
    const std::size_t n = geometry.radius_m.size();
    fin.WriteDoubles("radius_m", geometry.radius_m, {n}, "m");
    if (out.final_position_m.size() == n && n > 0) {
      std::vector<double> pos(3 * n);
      for (std::size_t i = 0; i < n; ++i) {
        pos[3 * i] = out.final_position_m[i].x;
        pos[3 * i + 1] = out.final_position_m[i].y;
        pos[3 * i + 2] = out.final_position_m[i].z;
      }
      fin.WriteDoubles("position_m", pos, {n, 3}, "m");
      fin.SetAttribute("position_time_s", out.final_position_time_s);
    }
    if (!out.curve.final_rise_source_K.empty()) {
      fin.WriteDoubles("temperature_K", out.curve.FinalTemperatures_K(th.lambda), {n}, "K");
    }
  });
  if (th.enabled && !out.curve.time_s.empty()) {
    ExperimentCurve c;
    const int particles = static_cast<int>(geometry.radius_m.size());
    c.condition = ConditionName(cfg.drum.rpm, particles);
    c.rpm = cfg.drum.rpm;
    c.particles = particles;
    c.time_s = out.curve.time_s;
    c.temperature_rise_K = out.curve.MeasuredRise(th.lambda);
    c.std_K.assign(c.time_s.size(), 0.0);  // one simulated run: no spread over repeats
    c.repeats = 1;
    if (ensemble) {  // the spread over packings, each packing a repeat of the simulation
      c.repeats = static_cast<int>(out.packings.size());
      for (std::size_t k = 0; k < c.time_s.size(); ++k) {
        std::vector<double> v;
        for (const PackingResult& p : out.packings) v.push_back(k < p.measured_rise_K.size() ? p.measured_rise_K[k] : 0.0);
        c.std_K[k] = internal::MeanAndStd(v).std;
      }
    }
    WriteCurvesCsv(options.out_dir / "curve.csv", {c});
  }
  nlohmann::json j = out.ToJson();
  j["config"] = ToToml(cfg);
  j["config_file"] = "config.toml";
  j["version"] = Version();
  j["run_info"] = RunMetadata();
  WriteJsonAtomically(options.out_dir / "summary.json", j);
}

// The /restart group of OUT/restart.h5 (layout in docs/data-layout.md, "Restarts").
void WriteRunRestart(h5::Group& r, const SimulationConfig& cfg, const RunSummary& out, const DemSimulation& sim,
                     std::int64_t end_step, double record_from_s, const DirectThermal* direct,
                     const WindowRecorder* recorder) {
  r.SetAttribute("format", internal::kRunRestartFormat);
  r.SetAttribute("drumlab_version", Version());
  r.SetAttribute("threads", static_cast<std::int64_t>(cfg.run.threads));
  r.SetAttribute("config", ToToml(cfg));
  r.SetAttribute("thermal_mode", out.thermal_mode);
  r.SetAttribute("drum_time_s", sim.drum_time_s());
  r.SetAttribute("end_step", end_step);
  r.SetAttribute("record_from_s", record_from_s);
  h5::Group g = r.CreateGroup("simulation");
  sim.SaveRunState(g);
  g = r.CreateGroup("heat");
  out.heat.SaveState(g);
  if (direct != nullptr) {
    g = r.CreateGroup("direct");
    direct->SaveState(g);
  }
  if (recorder != nullptr) {
    g = r.CreateGroup("recorder");
    recorder->SaveState(g);
  }
}

void RunEnsemble(const RunOptions& options, RunSummary* summary) {
  const auto t_begin = Clock::now();
  const SimulationConfig& cfg = options.config;
  const int k_max = cfg.particles.packings;
  if (!cfg.run.restart_from.empty()) {
    throw UsageError(fmt::format("run.restart_from holds one packing; it needs particles.packings = 1, got {}", k_max));
  }
  if (cfg.run.restart_every_s > 0.0 || options.resume) {
    throw UsageError(fmt::format("run.restart_every_s and --resume continue one drum; they need particles.packings = "
                                 "1, got {}",
                                 k_max));
  }
  const bool write = !options.out_dir.empty();
  if (write) {
    std::filesystem::create_directories(options.out_dir);
    WriteFileAtomically(options.out_dir / "config.toml", ToToml(cfg));
  }
  std::vector<RunSummary> runs(static_cast<std::size_t>(k_max));
  // A drum too small for a second thread to pay runs its packings side by side, one per thread;
  // each packing's result is the one it has alone (ensemble.h).
  const int side = internal::PackingsSideBySide(cfg);
  if (side > 1) spdlog::info("{} packings of {} particles: {} side by side, one thread each", k_max, cfg.particles.count, side);
  internal::RunSideBySide(k_max, side, [&](int k) {
    RunOptions o = options;
    o.config.particles.seed = cfg.particles.seed + static_cast<std::uint64_t>(k);
    o.config.particles.packings = 1;
    if (side > 1) o.config.run.threads = 1;
    if (write) o.out_dir = options.out_dir / fmt::format("packing_{}", k);
    spdlog::info("packing {} of {} (particles.seed = {})", k + 1, k_max, o.config.particles.seed);
    Run(o, &runs[static_cast<std::size_t>(k)]);
  });
  std::vector<const ThermalCurve*> curves;
  std::vector<const HeatTally*> heats, windows;
  std::vector<const LumpedModel*> lumped;
  std::vector<const MechanicsSummary*> mech;
  for (const RunSummary& r : runs) {
    curves.push_back(&r.curve);
    heats.push_back(&r.heat);
    windows.push_back(&r.window_heat);
    lumped.push_back(&r.lumped);
    mech.push_back(&r.mechanics);
  }
  RunSummary& out = *summary;
  out = runs[0];
  out.out_dir = options.out_dir;
  out.mechanics = internal::MeanMechanics(mech);
  out.heat = internal::MeanTally(heats);
  if (runs[0].window_heat.covered_s > 0.0) {
    out.window_heat = internal::MeanTally(windows);
    out.lumped = internal::MeanLumped(lumped);
  }
  out.packings.clear();
  out.mechanics_wall_s = out.thermal_wall_s = 0.0;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    out.packings.push_back(runs[k].packings.at(0));
    out.mechanics_wall_s += runs[k].mechanics_wall_s;
    out.thermal_wall_s += runs[k].thermal_wall_s;
  }
  if (out.thermal_enabled && !runs[0].curve.time_s.empty()) {
    out.curve = internal::MeanCurve(curves);
    SetFinalTemperatures(out, cfg.thermal.lambda);
  }
  out.total_wall_s = Seconds(t_begin, Clock::now());
  if (write) WriteResults(options, out, out.geometry, nullptr);
}

}  // namespace

void CheckResume(const RunOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw UsageError(why);
  internal::OpenRunRestart(options.out_dir, options.config);
}

void Run(const RunOptions& options, RunSummary* summary) {
  if (summary == nullptr) throw UsageError("solver::Run: summary must not be null");
  std::string why;
  if (!options.IsValid(&why)) throw UsageError(why);
  if (options.config.particles.packings > 1 && options.window_from.empty()) {
    RunEnsemble(options, summary);
    return;
  }
  const auto t_begin = Clock::now();
  const SimulationConfig& cfg = options.config;
  const ThermalConfig& th = cfg.thermal;
  RunSummary& out = *summary;
  out = RunSummary{};
  out.lambda = th.lambda;
  out.thermal_enabled = th.enabled;
  out.thermal_mode = th.enabled ? th.mode : "off";
  out.out_dir = options.out_dir;
  const bool write = !options.out_dir.empty();
  const std::filesystem::path restart_path = options.out_dir / internal::kRunRestartFile;
  // Checked before anything in the folder changes.
  std::optional<h5::File> restart_file;
  if (options.resume) restart_file.emplace(internal::OpenRunRestart(options.out_dir, cfg));
  if (write) {
    std::filesystem::create_directories(options.out_dir);
    WriteFileAtomically(options.out_dir / "config.toml", ToToml(cfg));
    internal::RemoveRestartTemporaries(options.out_dir);
    if (!options.resume) std::filesystem::remove(restart_path);
  }

  std::optional<DemSimulation> sim;
  ThermalGeometry& geometry = out.geometry;
  ThermalWindow window;
  bool have_window = false;
  const bool windowed = th.enabled && (th.mode == "replay" || th.mode == "lumped");
  std::optional<DirectThermal> direct;
  double direct_thermal_s = 0.0;  // thermal work inside the frame sink (direct mode)
  if (!options.window_from.empty()) {
    window = ReadThermalWindow(options.window_from);
    geometry = window.geometry;
    have_window = true;
    out.heat = window.Tally();
  } else {
    const auto t_mech = Clock::now();
    // What a restart file holds beyond the simulation: the thermal state of the mode, the window
    // recorder, the heat tally, where the rotation ends and where the window starts. Nothing
    // random is drawn during rotation (the fill is drawn before it, replay's shuffle after it).
    std::optional<h5::Group> restart;
    if (restart_file) {
      restart.emplace(restart_file->OpenGroup("restart"));
      sim.emplace(cfg);
      sim->LoadRunState(restart->OpenGroup("simulation"), write ? options.out_dir : std::filesystem::path());
      spdlog::info("resumed from {} at drum time {} s (step {})", restart_path.string(), sim->drum_time_s(),
                   sim->step());
    } else {
      if (cfg.run.restart_from.empty()) {
        sim.emplace(cfg);
        sim->FillAndSettle();
      } else {
        std::filesystem::path from = cfg.run.restart_from;
        if (from.is_relative() && !cfg.base_dir.empty()) from = std::filesystem::path(cfg.base_dir) / from;
        sim.emplace(DemSimulation::FromRestart(cfg, from));
      }
      if (write) sim->SetOutputDirectory(options.out_dir);
    }
    geometry = sim->Geometry();
    const double frame = FrameInterval(th);
    // Heat series per mechanism at the replay step (or the frame interval when coarser).
    out.heat.interval_s = std::max(frame, std::min(th.replay_step_s, th.output_interval_s));
    const double dem_s = windowed ? th.window_start_s + th.window_length_s : cfg.run.duration_s;
    const std::int64_t end_step = restart ? restart->IntAttribute("end_step")
                                          : sim->step() + std::llround(dem_s / cfg.run.time_step_s);
    const double record_from = restart ? restart->DoubleAttribute("record_from_s") : sim->drum_time_s() + th.window_start_s;
    std::optional<WindowRecorder> recorder;
    if (windowed) {
      recorder.emplace(geometry, static_cast<int>(WholeMultiple(th.replay_step_s, th.sample_interval_s)),
                       th.sample_interval_s, th.camera_frame_rate_hz);
    }
    if (th.enabled && th.mode == "direct") direct.emplace(geometry, th, cfg.effects);
    if (restart) {
      out.heat.LoadState(restart->OpenGroup("heat"));
      if (direct) direct->LoadState(restart->OpenGroup("direct"));
      if (recorder) recorder->LoadState(restart->OpenGroup("recorder"));
    }
    if (write && cfg.run.restart_every_s > 0.0) {
      sim->SetRestartPoint(
          [&] {
            h5::WriteAtomically(restart_path, [&](h5::File& f) {
              h5::Group r = f.CreateGroup("restart");
              WriteRunRestart(r, cfg, out, *sim, end_step, record_from, direct ? &*direct : nullptr,
                              recorder ? &*recorder : nullptr);
            });
          },
          cfg.run.restart_every_s);
    }
    if (!th.enabled) {
      sim->AdvanceToStep(end_step);
    } else if (th.mode == "direct") {
      sim->SetSnapshotField("temperature_K", "K", [&] {
        std::vector<double> t(geometry.radius_m.size());
        for (std::size_t i = 0; i < t.size(); ++i) t[i] = direct->network().Temperature_K(i, th.lambda);
        return t;
      });
      sim->SetFrameSink(
          [&](const ContactFrame& f) {
            const auto t0 = Clock::now();
            direct->Consume(f);
            out.heat.Add(f);
            direct_thermal_s += Seconds(t0, Clock::now());
          },
          frame);
      sim->AdvanceToStep(end_step);
    } else {
      const auto blocks = static_cast<std::size_t>(WholeMultiple(th.window_length_s, th.replay_step_s));
      const double eps = 0.25 * th.sample_interval_s;
      sim->SetFrameSink(
          [&](const ContactFrame& f) {
            out.heat.Add(f);
            // The positions are a view of the state at the frame's step; the recorder copies
            // them only at the camera's frames (its bed frames).
            if (f.time_s - f.interval_s >= record_from - eps && recorder->blocks() < blocks)
              recorder->Add(f, sim->particles().position_m);
          },
          th.sample_interval_s);
      // run.duration_s is the thermal integration's length here, not the DEM's: say so, since a
      // short duration still runs the whole window through the DEM.
      spdlog::info("thermal.mode = {}: the DEM rotates the drum for {:g} s (thermal.window_start_s {:g} + "
                   "thermal.window_length_s {:g}); the {:g} s of run.duration_s are then integrated on that window",
                   th.mode, th.window_start_s + th.window_length_s, th.window_start_s, th.window_length_s,
                   cfg.run.duration_s);
      sim->AdvanceToStep(end_step);
      window = recorder->Finish();
      have_window = true;
    }
    out.mechanics_wall_s = Seconds(t_mech, Clock::now());
    out.ran_mechanics = true;
    out.mechanics = sim->Summary();
    const ParticleView p = sim->particles();
    out.final_position_m.assign(p.position_m.begin(), p.position_m.end());
    out.final_position_time_s = sim->drum_time_s();
  }

  const auto t_thermal = Clock::now();
  if (have_window) {
    out.window_heat = window.Tally();
    out.lumped = LumpedModelFromWindow(window, th);
    spdlog::info("thermal window: {:.2f} s from drum time {:.2f} s, {} blocks of {:.3f} s, {:.0f} contacts per block",
                 window.length_s(), window.window_start_s, window.blocks.size(), window.block_s, window.MeanContacts());
  }
  if (windowed) {
    if (th.mode == "replay") {
      out.curve = IntegrateReplay(window, th, cfg.effects, cfg.run.duration_s, cfg.particles.seed);
    } else {
      const std::vector<double> times = OutputTimes(cfg.run.duration_s, th.output_interval_s);
      out.curve = LumpedCurve(out.lumped, th, cfg.effects, times);
    }
  } else if (direct) {
    out.curve = direct->Finish();
  }
  out.thermal_wall_s = Seconds(t_thermal, Clock::now()) + direct_thermal_s;

  if (th.enabled && !out.curve.time_s.empty()) SetFinalTemperatures(out, th.lambda);
  out.total_wall_s = Seconds(t_begin, Clock::now());
  out.packings = {ResultOf(out, cfg.particles.seed)};
  if (write) WriteResults(options, out, geometry, have_window ? &window : nullptr);
}

}  // namespace drumlab::solver
