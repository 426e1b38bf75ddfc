// Stored mechanics from real drum runs: the DEM is run once per (θ, condition) up to developed
// flow, a window of contact frames is recorded (solver/thermal.h WindowRecorder), and the window
// is kept on disk so that every later thermal evaluation — any λ, any effect — replays it.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/solver/dem.h"
#include "hash.h"
#include "internal.h"

namespace drumlab::calibration {

namespace {

// Mean of an observable's series over the window and its standard error. Samples are correlated
// over an avalanche or a cataract, so the plain s/sqrt(n) is optimistic; blocking (Flyvbjerg &
// Petersen, J. Chem. Phys. 91 (1989) 461): average pairs of consecutive samples repeatedly and take
// the largest standard error of the block means over the levels that keep at least 4 blocks.
// The drive's work per second on the bed over the window. A store written before drumlab recorded
// it has only the whole run's work since the drum started: its mean includes lifting the bed at
// the start, so it overstates the steady drive power a little (the energy bound stays a bound).
double StoredDrivePower(const nlohmann::json& meta) {
  if (meta.contains("drive_power_W")) return meta["drive_power_W"].get<double>();
  const nlohmann::json* m = meta.contains("mechanics") ? &meta["mechanics"] : nullptr;
  if (m && m->contains("energy") && m->contains("simulated_time_s") && (*m)["simulated_time_s"].get<double>() > 0.0)
    return (*m)["energy"].value("input_work_J", 0.0) / (*m)["simulated_time_s"].get<double>();
  return std::numeric_limits<double>::quiet_NaN();
}

std::pair<double, double> WindowMeanAndError(std::vector<double> x) {
  if (x.empty()) return {0.0, 0.0};
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  double error = 0.0;
  while (x.size() >= 4) {
    double ss = 0.0;
    for (double v : x) ss += (v - mean) * (v - mean);
    const double n = static_cast<double>(x.size());
    error = std::max(error, std::sqrt(ss / (n - 1.0) / n));
    std::vector<double> half(x.size() / 2);
    for (std::size_t k = 0; k < half.size(); ++k) half[k] = 0.5 * (x[2 * k] + x[2 * k + 1]);
    x = std::move(half);
  }
  return {mean, error};
}

// The config with its thermal and effects sections at their defaults: what the stored mechanics
// depend on (the hash of a packing or a window).
solver::SimulationConfig MechanicsOnly(solver::SimulationConfig c) {
  c.thermal = solver::ThermalConfig{};
  c.effects = solver::EffectsConfig{};
  return c;
}

}  // namespace

DemMechanicsSource::DemMechanicsSource(std::filesystem::path store_dir, int threads_per_run)
    : store_dir_(std::move(store_dir)), threads_per_run_(std::max(1, threads_per_run)) {}

DemMechanicsSource::DemMechanicsSource(std::filesystem::path store_dir, int threads_per_run,
                                       solver::SimulationConfig packing)
    : store_dir_(std::move(store_dir)),
      threads_per_run_(std::max(1, threads_per_run)),
      have_packing_(true),
      packing_(std::move(packing)) {}

std::filesystem::path DemMechanicsSource::SettledPacking(const solver::SimulationConfig& config) {
  solver::SimulationConfig c = MechanicsOnly(packing_);
  c.particles.count = config.particles.count;
  c.particles.seed = config.particles.seed;  // the packing of an ensemble
  c.particles.packings = 1;
  c.drum.rpm = 0.0;  // the drum is still while the bed settles
  c.run.threads = threads_per_run_;
  c.run.time_step_s = config.run.time_step_s;
  Fnv1a h;
  h.Add(solver::ToToml(c));
  std::ostringstream name;
  name << "settled_" << std::hex << h.value() << ".h5";
  const std::filesystem::path path = store_dir_ / name.str();
  std::lock_guard<std::mutex> lock(packing_mutex_);  // one settling per packing, others wait
  if (!std::filesystem::exists(path)) {
    spdlog::info("settling the packing of {} particles once: {}", c.particles.count, path.filename().string());
    solver::DemSimulation sim(c);
    sim.FillAndSettle();
    std::filesystem::create_directories(store_dir_);
    const std::filesystem::path tmp = path.string() + ".tmp";
    sim.SaveRestart(tmp);
    std::filesystem::rename(tmp, path);
  }
  return path;
}

std::string DemMechanicsSource::Describe() const {
  return "DEM runs, windows stored in " + store_dir_.string();
}

std::filesystem::path DemMechanicsSource::StorePath(const solver::SimulationConfig& config) const {
  // Everything that changes the mechanics or the window: the effective config without the
  // thermal and effects sections, which the stored window does not depend on (except the
  // window timing, hashed explicitly).
  solver::SimulationConfig c = MechanicsOnly(config);
  c.run.threads = 1;
  c.particles.packings = 1;  // one window is one packing (its seed is hashed)
  Fnv1a h;
  h.Add(solver::ToToml(c));
  h.Add(config.thermal.window_start_s);
  h.Add(config.thermal.window_length_s);
  h.Add(config.thermal.sample_interval_s);
  h.Add(config.thermal.replay_step_s);
  if (have_packing_) {  // the packing's coefficients shape the bed every θ starts from
    solver::SimulationConfig p = packing_;
    p.thermal = solver::ThermalConfig{};
    p.effects = solver::EffectsConfig{};
    p.run.threads = 1;
    p.particles.seed = config.particles.seed;  // the settled bed is the asked packing's
    p.particles.packings = 1;
    h.Add(solver::ToToml(p));
  }
  std::ostringstream name;
  name << "mechanics_" << std::hex << h.value() << ".h5";
  return store_dir_ / name.str();
}

StoredMechanics DemMechanicsSource::Get(const solver::SimulationConfig& config_in, const MechanicalParameters& theta,
                                        const Condition& condition) {
  solver::SimulationConfig config = config_in;
  config.run.threads = threads_per_run_;
  const std::filesystem::path path = StorePath(config);
  std::filesystem::path meta = path;
  meta.replace_extension(".json");
  StoredMechanics out;
  if (std::filesystem::exists(path) && std::filesystem::exists(meta)) {
    auto window = std::make_shared<solver::ThermalWindow>(solver::ReadThermalWindow(path));
    const nlohmann::json j = nlohmann::json::parse(ReadFile(meta));
    out.observables = j.at("observables").get<std::map<std::string, double>>();
    out.observable_std = j.value("observable_std", std::map<std::string, double>{});
    out.lumped = solver::LumpedModelFromWindow(*window, config.thermal);
    out.drive_power_W = StoredDrivePower(j);
    out.window = std::move(window);
    return out;
  }
  spdlog::info("drum run for {} ({}): {}", condition.name, theta.ToString(), path.filename().string());
  solver::DemSimulation sim =
      have_packing_                     ? solver::DemSimulation::FromRestart(config, SettledPacking(config))
      : !config.run.restart_from.empty() ? solver::DemSimulation::FromRestart(config, config.run.restart_from)
                                         : solver::DemSimulation(config);
  if (!have_packing_ && config.run.restart_from.empty()) sim.FillAndSettle();
  sim.Advance(config.thermal.window_start_s);
  const double sample = config.thermal.sample_interval_s;
  const int per_block = std::max(1, static_cast<int>(std::lround(config.thermal.replay_step_s / sample)));
  solver::WindowRecorder recorder(sim.Geometry(), per_block, sample);
  // The flow observables are sampled with the contact frames, so they describe the same window
  // as the thermal model, with their own sampling error (the measured value is compared with a
  // random realisation: the error enters the objective's variance).
  std::map<std::string, std::vector<double>> series;
  sim.SetFrameSink(
      [&recorder, &series, &sim](const solver::ContactFrame& f) {
        recorder.Add(f);
        const solver::FlowObservables o = sim.Observables();
        for (const FlowObservableField& field : FlowObservableFields()) series[field.name].push_back(o.*field.member);
      },
      sample);
  const double work_before_J = sim.Summary().energy.input_work_J;
  sim.Advance(config.thermal.window_length_s);
  auto window = std::make_shared<solver::ThermalWindow>(recorder.Finish());
  const solver::MechanicsSummary summary = sim.Summary();
  for (const auto& [name, values] : series) {
    const auto [mean, error] = WindowMeanAndError(values);
    out.observables[name] = mean;
    out.observable_std[name] = error;
  }
  out.lumped = solver::LumpedModelFromWindow(*window, config.thermal);
  out.drive_power_W = (summary.energy.input_work_J - work_before_J) / config.thermal.window_length_s;
  std::filesystem::create_directories(store_dir_);
  solver::WriteThermalWindow(path, *window);
  nlohmann::json j;
  j["condition"] = condition.name;
  j["theta"] = theta.values;
  j["observables"] = out.observables;
  j["observable_std"] = out.observable_std;
  j["observable_series"] = series;
  j["observable_sample_interval_s"] = sample;
  j["mechanics"] = solver::ToJson(summary);
  j["drive_power_W"] = out.drive_power_W;
  WriteJsonAtomically(meta, j);
  out.window = std::move(window);
  return out;
}

}  // namespace drumlab::calibration
