// drumlab reproduce [--data DIR] [--out DIR]: the main job. On a dataset folder (by default the
// embedded synthetic one in data/embedded) it imports the camera recordings of every condition,
// calibrates λ against the measured curves, diagnoses the remaining gap and writes the report,
// chaining the same subcommands a user would run by hand:
//   import (through the job's frame folders) -> calibrate -> diagnose -> simulate (the calibrated
//   model of each condition, replayed on its stored window) -> report.
#include <chrono>
#include <iostream>
#include <map>
#include <memory>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/calibration/job.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/config.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/folder_lock.h"
#include "drumlab/core/run_info.h"
#include "drumlab/h5/experiments.h"
#include "drumlab/solver/config.h"

namespace drumlab::cli {

namespace {

struct ReproduceArgs {
  std::string data_dir = std::string(DRUMLAB_SOURCE_DIR) + "/data/embedded";
  std::string out_dir = "out/reproduce";
};

// `--set` overrides that give the drum config the calibrated contact coefficients θ, with the
// static friction raised where the forward model raises it (never below the dynamic one).
std::vector<std::string> MechanicsOverrides(const solver::SimulationConfig& drum,
                                            const calibration::MechanicalParameters& theta) {
  const calibration::Condition any{"", drum.drum.rpm, drum.particles.count, {}};
  const solver::SimulationConfig fitted = calibration::SolverForwardModel::ConfigFor(drum, theta, any);
  std::vector<std::string> sets;
  for (const auto& [key, value] : theta.values) sets.push_back(fmt::format("{}={}", key, value));
  using Pair = solver::PairCoefficients solver::ContactConfig::*;
  const std::pair<const char*, Pair> pairs[] = {{"particle_particle", &solver::ContactConfig::particle_particle},
                                                {"particle_wall", &solver::ContactConfig::particle_wall}};
  for (const auto& [name, pair] : pairs) {
    const double raised = (fitted.contact.*pair).static_friction;
    if (raised != (drum.contact.*pair).static_friction)
      sets.push_back(fmt::format("contact.{}.static_friction={}", name, raised));
  }
  return sets;
}

int RunReproduce(const ReproduceArgs& args) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const std::filesystem::path data = args.data_dir;
  const std::filesystem::path out = std::filesystem::absolute(args.out_dir);
  const std::filesystem::path job_path = data / "job.toml";
  if (!std::filesystem::exists(job_path)) {
    throw UsageError(fmt::format("{}: no job.toml; a dataset folder holds job.toml, its drum config, frames/ and "
                                 "mechanics/ (regenerate the embedded one with scripts/make-embedded-data)",
                                 data.string()));
  }
  // Its steps write into subfolders, each under its own lock.
  const FolderLock lock(out);
  const FolderLog log(out);
  nlohmann::json steps = nlohmann::json::array();
  auto step = [&](const std::string& name, const std::vector<std::string>& argv) {
    const auto t0 = Clock::now();
    spdlog::info("reproduce: {} ...", name);
    const int rc = RunSubcommand(argv);
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    steps.push_back({{"step", name}, {"wall_s", wall}, {"exit_code", rc}});
    spdlog::info("reproduce: {} done in {:.1f} s", name, wall);
    if (rc != 0) throw RuntimeFailure(fmt::format("reproduce: step `{}` failed with exit code {}", name, rc));
  };

  // 1. Import: loading the job reads every frame folder through the thermography pipeline; the
  //    measured curves go to out/curves.csv and out/curves.h5 (with the repeats) for the report and
  //    for users.
  const auto t_import = Clock::now();
  spdlog::info("reproduce: import ...");
  const calibration::Job job = calibration::LoadJob(job_path);
  {
    std::vector<ExperimentCurve> curves;
    for (const calibration::ConditionData& d : job.data) curves.push_back(d.curve);
    WriteCurvesCsv(out / "curves.csv", curves);
    h5::WriteAtomically(out / "curves.h5", [&](h5::File& f) { h5::WriteExperiments(f, curves); });
    const double wall = std::chrono::duration<double>(Clock::now() - t_import).count();
    steps.push_back({{"step", "import"}, {"wall_s", wall}, {"exit_code", 0}, {"conditions", curves.size()}});
    spdlog::info("reproduce: import of {} conditions done in {:.1f} s", curves.size(), wall);
  }
  const std::string store = (data / "mechanics").string();
  step("calibrate", {"calibrate", job_path.string(), "--out", (out / "calibration").string(), "--store", store});
  step("diagnose", {"diagnose", job_path.string(), "--out", (out / "diagnosis").string(), "--calibration",
                    (out / "calibration").string(), "--store", store});
  // 4. The calibrated model per condition on its stored window (no new DEM run): the simulated
  //    curves of the report's Fig. 3. The fullest bed is also run through the DEM once (about a
  //    minute), because the particle picture (Fig. 4) and the heat per mechanism over time (Fig. 5)
  //    need the particles themselves, which a stored window does not keep.
  {
    const nlohmann::json cal = nlohmann::json::parse(ReadFile(out / "calibration" / "summary.json"));
    // The calibrated mechanics θ, as the calibration's forward model saw it.
    std::vector<double> best_x;
    for (const calibration::FittedParameter& p : job.parameters) best_x.push_back(cal.at("best").at(p.name).get<double>());
    const calibration::MechanicalParameters theta = job.Theta(best_x);
    // The store's window of each condition at that θ (the store may hold windows of every point the
    // calibration tried), from the metadata files, read once.
    std::map<std::string, std::filesystem::path> windows;
    for (const auto& entry : std::filesystem::directory_iterator(store)) {
      if (entry.path().extension() != ".json") continue;
      const nlohmann::json meta = nlohmann::json::parse(ReadFile(entry.path()));
      if (meta.value("theta", nlohmann::json::object()).get<std::map<std::string, double>>() != theta.values) continue;
      windows.emplace(meta.value("condition", ""), std::filesystem::path(entry.path()).replace_extension(".h5"));
    }
    const config::Document drum_doc = config::Document::FromFile(job.drum_config);
    const solver::SimulationConfig drum = solver::LoadSimulationConfig(drum_doc, {"calibration", "diagnosis"});
    std::string fullest;
    int most = 0;
    for (const calibration::ConditionData& d : job.data) {
      if (d.curve.particles > most) {
        most = d.curve.particles;
        fullest = d.curve.condition;
      }
    }
    for (const calibration::ConditionData& d : job.data) {
      const std::string& name = d.curve.condition;
      const double lambda = cal.at("lambda").at(name).get<double>();
      std::vector<std::string> argv = {"simulate", job.drum_config.string(), "--set",
                                       fmt::format("drum.rpm={}", d.curve.rpm), "--set",
                                       fmt::format("particles.count={}", d.curve.particles), "--set",
                                       fmt::format("thermal.lambda={}", lambda), "--out",
                                       (out / "simulations" / name).string()};
      for (const std::string& set : MechanicsOverrides(drum, theta)) argv.insert(argv.end(), {"--set", set});
      if (name == fullest) {
        step("simulate " + name + " (DEM)", argv);
        continue;
      }
      const auto found = windows.find(name);
      if (found == windows.end() || !std::filesystem::exists(found->second)) {
        spdlog::warn("reproduce: no stored window for {} at the calibrated mechanics ({}) in {}; the report shows no "
                     "simulation of it",
                     name, theta.ToString(), store);
        continue;
      }
      argv.insert(argv.end(), {"--window", found->second.string()});
      step("simulate " + name, argv);
    }
  }
  step("report", {"report", out.string()});

  nlohmann::json summary;
  summary["dataset"] = std::filesystem::absolute(data).string();
  summary["job"] = std::filesystem::absolute(job_path).string();
  summary["steps"] = steps;
  summary["wall_time_s"] = std::chrono::duration<double>(Clock::now() - start).count();
  summary["report"] = (out / "report" / "index.html").string();
  summary["metadata"] = RunMetadata();
  WriteJsonAtomically(out / "summary.json", summary);
  std::cout << "report: " << (out / "report" / "index.html").string() << "\n";
  return 0;
}

}  // namespace

void AddReproduce(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand(
      "reproduce", "the main job: import, calibrate, diagnose and report on a dataset (default: the embedded one)");
  auto args = std::make_shared<ReproduceArgs>();
  app->add_option("--data", args->data_dir, "dataset folder with job.toml (default: data/embedded of the source tree)")
      ->check(CLI::ExistingDirectory);
  app->add_option("--out", args->out_dir, "output directory (default: out/reproduce)");
  app->callback([&action, args] { action = [args] { return RunReproduce(*args); }; });
}

}  // namespace drumlab::cli
