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

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/blocking.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/solver/dem.h"
#include "hash.h"
#include "internal.h"

namespace drumlab::calibration {

namespace {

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

// A stored file is found by the hash of its inputs and reused only when it provably belongs to
// them: the inputs themselves (`key`, TOML text) are kept in its JSON and compared on every read.
// The data file and its JSON are looked up together in the store's folders; a new pair goes to
// its writable folder.
std::filesystem::path MetaOf(std::filesystem::path data) { return data.replace_extension(".json"); }

std::filesystem::path StoreFile(const WindowStore& store, const char* prefix, const std::string& key) {
  Fnv1a h;
  h.Add(key);
  const std::filesystem::path name = fmt::format("{}_{:016x}.h5", prefix, h.value());
  return store.FolderHolding({name, MetaOf(name)}) / name;
}

nlohmann::json ReadMeta(const std::filesystem::path& path) {
  try {
    return ParseJson(ReadFile(path), path.string());
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: not a stored window's JSON ({}); remove it and the .h5 beside it", path.string(), e.what()));
  }
}

// Throws when the stored inputs are not `key`: a hash collision or an edited store, never reused.
void ConfirmStoreKey(const std::filesystem::path& meta_path, const nlohmann::json& meta, const std::string& key) {
  const std::string stored = meta.contains("store_key") && meta["store_key"].is_string() ? meta["store_key"].get<std::string>() : "";
  if (stored == key) return;
  std::istringstream a(stored), b(key);
  std::string la, lb;
  int line = 0;
  while (true) {
    ++line;
    const bool more_a = static_cast<bool>(std::getline(a, la)), more_b = static_cast<bool>(std::getline(b, lb));
    if (!more_a) la = "(end)";
    if (!more_b) lb = "(end)";
    if (la != lb || (!more_a && !more_b)) break;
  }
  throw InputError(fmt::format(
      "{}: {}; line {} of the inputs it was made from is `{}`, this run's is `{}`. It is not reused: remove it "
      "(and the .h5 beside it) or give another store",
      meta_path.string(), stored.empty() ? "holds no `store_key` (the inputs it was made from)" : "was made from other inputs",
      line, la, lb));
}

// The config with its thermal and effects sections at their defaults: what a settled packing or
// a window is simulated from.
solver::SimulationConfig MechanicsOnly(solver::SimulationConfig c) {
  c.thermal = solver::ThermalConfig{};
  c.effects = solver::EffectsConfig{};
  return c;
}

struct MechanicalSections {
  solver::SimulationConfig& c;
  template <class V>
  void Visit(V& v) {
    v.Section("drum", c.drum);
    v.Section("particles", c.particles);
    v.Map("materials", c.materials);
    v.Section("contact", c.contact);
    v.Section("run", c.run);
  }
};

// The sections stored mechanics depend on (drum, particles, materials, contact law, run), as TOML.
// The thermal model, the effects and the output are left out, and so are the run's length and log
// interval, and the restart interval's line (it changes no step, and came after the embedded
// store): a key added or changed there does not orphan a store (the embedded data's test,
// Cli.TheEmbeddedJobRunsNoDemWindowAndStoresItsInputs, watches the rest).
std::string MechanicsToml(solver::SimulationConfig c) {
  c.run.threads = 1;  // a store is reused for any thread count
  c.run.duration_s = solver::RunConfig{}.duration_s;
  c.run.log_every_steps = solver::RunConfig{}.log_every_steps;
  c.particles.packings = 1;  // one window or packing is one seed (its seed is in the key)
  MechanicalSections sections{c};
  std::string toml = config::ToToml(sections);
  const std::size_t at = toml.find("\nrestart_every_s = ");
  if (at != std::string::npos) toml.erase(at, toml.find('\n', at + 1) - at);
  return toml;
}

}  // namespace

DemMechanicsSource::DemMechanicsSource(WindowStore store, int threads_per_run)
    : store_(std::move(store)), threads_per_run_(std::max(1, threads_per_run)) {}

DemMechanicsSource::DemMechanicsSource(WindowStore store, int threads_per_run,
                                       solver::SimulationConfig packing)
    : store_(std::move(store)),
      threads_per_run_(std::max(1, threads_per_run)),
      have_packing_(true),
      packing_(std::move(packing)) {}

std::filesystem::path DemMechanicsSource::SettledPacking(const solver::SimulationConfig& config) {
  solver::SimulationConfig c = MechanicsOnly(packing_);
  c.particles.count = config.particles.count;
  c.particles.seed = config.particles.seed;  // the packing of an ensemble
  c.particles.packings = 1;
  c.drum.rpm = 0.0;  // the drum is still while the bed settles
  c.run.time_step_s = config.run.time_step_s;
  // Settling runs on the job's threads per run; the summation order is part of the packing.
  const std::string key = MechanicsToml(c) + fmt::format("\n# settling\nthreads = {}\n", threads_per_run_);
  c.run.threads = threads_per_run_;
  const std::filesystem::path path = StoreFile(store_, "settled", key);
  const std::filesystem::path meta = MetaOf(path);
  std::lock_guard<std::mutex> lock(packing_mutex_);  // one settling per packing, others wait
  if (std::filesystem::exists(path) && std::filesystem::exists(meta)) {
    ConfirmStoreKey(meta, ReadMeta(meta), key);
  } else {
    spdlog::info("settling the packing of {} particles once: {}", c.particles.count, path.filename().string());
    solver::DemSimulation sim(c);
    sim.FillAndSettle();
    std::filesystem::create_directories(store_.dir);
    const std::filesystem::path tmp = path.string() + ".tmp";
    sim.SaveRestart(tmp);
    std::filesystem::rename(tmp, path);
    WriteJsonAtomically(meta, nlohmann::json{{"store_key", key}});
  }
  return path;
}

std::string DemMechanicsSource::Describe() const {
  return "DEM runs, windows stored in " + store_.Describe();
}

std::string DemMechanicsSource::Identity() const {
  // Not the store's folders: a design made in one folder is the same design when the dataset moves
  // (each window's inputs are in its own key, confirmed on reading).
  return "DEM windows (solver store keys)";
}

std::string DemMechanicsSource::StoreKey(const solver::SimulationConfig& config) const {
  // The mechanics the window is simulated from, its timing, and the packing's config, whose
  // coefficients shape the bed every θ starts from.
  std::string key = MechanicsToml(config);
  key += fmt::format("\n# window\nwindow_start_s = {}\nwindow_length_s = {}\nsample_interval_s = {}\nreplay_step_s = {}\n",
                     config.thermal.window_start_s, config.thermal.window_length_s, config.thermal.sample_interval_s,
                     config.thermal.replay_step_s);
  // The bed frames' rate enters the key only when it is not the default: the embedded store was
  // made before windows kept bed frames, and at the default it is still read (its windows then
  // have none, ThermalWindow::bed.frame_rate_hz = 0; the same reason as restart_every_s above).
  if (config.thermal.camera_frame_rate_hz != solver::ThermalConfig{}.camera_frame_rate_hz)
    key += fmt::format("camera_frame_rate_hz = {}\n", config.thermal.camera_frame_rate_hz);
  if (have_packing_) {
    solver::SimulationConfig p = packing_;
    p.particles.seed = config.particles.seed;  // the settled bed is the asked packing's
    key += "\n# packing\n" + MechanicsToml(p);
  }
  return key;
}

std::filesystem::path DemMechanicsSource::StorePath(const solver::SimulationConfig& config) const {
  return StoreFile(store_, "mechanics", StoreKey(config));
}

double DemMechanicsSource::PendingParticleSteps(const solver::SimulationConfig& config) const {
  const std::filesystem::path path = StorePath(config);
  if (std::filesystem::exists(path) && std::filesystem::exists(MetaOf(path))) return 0.0;
  const double drum_s = config.thermal.window_start_s + config.thermal.window_length_s;
  return config.particles.count * drum_s / config.run.time_step_s;
}

StoredMechanics DemMechanicsSource::Get(const solver::SimulationConfig& config_in, const MechanicalParameters& theta,
                                        const Condition& condition) {
  solver::SimulationConfig config = config_in;
  config.run.threads = threads_per_run_;
  const std::string key = StoreKey(config);
  const std::filesystem::path path = StoreFile(store_, "mechanics", key);
  const std::filesystem::path meta = MetaOf(path);
  StoredMechanics out;
  if (std::filesystem::exists(path) && std::filesystem::exists(meta)) {
    const nlohmann::json j = ReadMeta(meta);
    ConfirmStoreKey(meta, j, key);
    auto window = std::make_shared<solver::ThermalWindow>(solver::ReadThermalWindow(path));
    try {
      out.observables = j.at("observables").get<std::map<std::string, double>>();
      out.observable_std = j.value("observable_std", std::map<std::string, double>{});
      out.drive_power_W = StoredDrivePower(j);
    } catch (const nlohmann::json::exception& e) {
      throw InputError(fmt::format("{}: `observables`, `observable_std`: expected maps of numbers, `drive_power_W` a number ({})", meta.string(), e.what()));
    }
    out.lumped = solver::LumpedModelFromWindow(*window, config.thermal);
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
  solver::WindowRecorder recorder(sim.Geometry(), per_block, sample, config.thermal.camera_frame_rate_hz);
  // The flow observables are sampled with the contact frames, so they describe the same window
  // as the thermal model, with their own sampling error (the measured value is compared with a
  // random realisation: the error enters the objective's variance).
  std::map<std::string, std::vector<double>> series;
  sim.SetFrameSink(
      [&recorder, &series, &sim](const solver::ContactFrame& f) {
        recorder.Add(f, sim.particles().position_m);
        const solver::FlowObservables o = sim.Observables();
        for (const FlowObservableField& field : FlowObservableFields()) series[field.name].push_back(o.*field.member);
      },
      sample);
  const double work_before_J = sim.Summary().energy.input_work_J;
  sim.Advance(config.thermal.window_length_s);
  auto window = std::make_shared<solver::ThermalWindow>(recorder.Finish());
  const solver::MechanicsSummary summary = sim.Summary();
  for (const auto& [name, values] : series) {
    // A window's samples are correlated over an avalanche or a cataract: blocked error.
    const BlockedMean blocked = BlockedMeanAndError(values);
    out.observables[name] = blocked.mean;
    out.observable_std[name] = blocked.standard_error;
  }
  out.lumped = solver::LumpedModelFromWindow(*window, config.thermal);
  out.drive_power_W = (summary.energy.input_work_J - work_before_J) / config.thermal.window_length_s;
  std::filesystem::create_directories(store_.dir);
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
  j["store_key"] = key;
  WriteJsonAtomically(meta, j);
  out.window = std::move(window);
  return out;
}

}  // namespace drumlab::calibration
