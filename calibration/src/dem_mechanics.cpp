// Stored mechanics from real drum runs: the DEM is run once per (θ, condition) up to developed
// flow, a window of contact frames is recorded (solver/thermal.h WindowRecorder), and the window
// is kept on disk so that every later thermal evaluation — any λ, any effect — replays it.
#include <algorithm>
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/solver/dem.h"
#include "hash.h"

namespace drumlab::calibration {

DemMechanicsSource::DemMechanicsSource(std::filesystem::path store_dir, int threads_per_run)
    : store_dir_(std::move(store_dir)), threads_per_run_(std::max(1, threads_per_run)) {}

std::string DemMechanicsSource::Describe() const {
  return "DEM runs, windows stored in " + store_dir_.string();
}

std::filesystem::path DemMechanicsSource::StorePath(const solver::SimulationConfig& config) const {
  // Everything that changes the mechanics or the window: the effective config without the
  // thermal and effects sections, which the stored window does not depend on (except the
  // window timing, hashed explicitly).
  solver::SimulationConfig c = config;
  c.thermal = solver::ThermalConfig{};
  c.effects = solver::EffectsConfig{};
  c.run.threads = 1;
  Fnv1a h;
  h.Add(solver::ToToml(c));
  h.Add(config.thermal.window_start_s);
  h.Add(config.thermal.window_length_s);
  h.Add(config.thermal.sample_interval_s);
  h.Add(config.thermal.replay_step_s);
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
    out.lumped = solver::LumpedModelFromWindow(*window, config.thermal);
    out.window = std::move(window);
    return out;
  }
  spdlog::info("drum run for {} ({}): {}", condition.name, theta.ToString(), path.filename().string());
  solver::DemSimulation sim(config);
  sim.FillAndSettle();
  sim.Advance(config.thermal.window_start_s);
  const double sample = config.thermal.sample_interval_s;
  const int per_block = std::max(1, static_cast<int>(std::lround(config.thermal.replay_step_s / sample)));
  solver::WindowRecorder recorder(sim.Geometry(), per_block, sample);
  sim.SetFrameSink([&recorder](const solver::ContactFrame& f) { recorder.Add(f); }, sample);
  sim.Advance(config.thermal.window_length_s);
  auto window = std::make_shared<solver::ThermalWindow>(recorder.Finish());
  const solver::MechanicsSummary summary = sim.Summary();
  out.observables["dynamic_angle_deg"] = summary.dynamic_angle_of_repose_deg;
  out.observables["fraction_in_flight"] = summary.fraction_in_flight;
  out.lumped = solver::LumpedModelFromWindow(*window, config.thermal);
  std::filesystem::create_directories(store_dir_);
  solver::WriteThermalWindow(path, *window);
  nlohmann::json j;
  j["condition"] = condition.name;
  j["theta"] = theta.values;
  j["observables"] = out.observables;
  j["mechanics"] = solver::ToJson(summary);
  WriteJsonAtomically(meta, j);
  out.window = std::move(window);
  return out;
}

}  // namespace drumlab::calibration
