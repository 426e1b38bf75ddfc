// drumlab reproduce [--data DIR] [--out DIR]: the main job. On a dataset folder (by default the
// embedded synthetic one in data/embedded) it imports the camera recordings of every condition,
// calibrates λ against the measured curves, diagnoses the remaining gap and writes the report,
// calling the same step functions (pipeline.h) the subcommands a user would run by hand call:
//   import (through the job's frame folders; curves.csv, curves.h5, provenance.json) -> calibrate -> diagnose -> simulate (the calibrated
//   model of each condition, replayed on its stored window) -> report.
#include <algorithm>
#include <chrono>
#include <iostream>
#include <memory>
#include <utility>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/calibration/job.h"
#include "drumlab/calibration/mpi_farm.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/folder_lock.h"
#include "drumlab/core/provenance.h"
#include "drumlab/core/record.h"
#include "drumlab/core/run_info.h"
#include "drumlab/h5/experiments.h"
#include "pipeline.h"

namespace drumlab::cli {

namespace {

struct ReproduceArgs {
  std::string data_dir = std::string(DRUMLAB_SOURCE_DIR) + "/data/embedded";
  std::string out_dir = "out/reproduce";
  int threads = 0;
};

// OUT/summary.json: the wall time of every step.
struct ReproduceStep {
  std::string step;
  double wall_s = 0.0;
  template <class V>
  void Visit(V& v) {
    v.Field("step", step);
    v.Field("wall_s", wall_s);
  }
};
struct ReproduceSummary {
  std::string dataset;
  std::string job;
  int conditions = 0;
  std::vector<ReproduceStep> steps;
  double wall_time_s = 0.0;
  std::string report;
  RunInfo metadata;
  template <class V>
  void Visit(V& v) {
    v.Field("dataset", dataset);
    v.Field("job", job);
    v.Field("conditions", conditions);
    v.Field("steps", steps);
    v.Field("wall_time_s", wall_time_s);
    v.Field("report", report);
    v.Field("metadata", metadata);
  }
};

// The provenance of the curves imported from `data`: measured or synthetic as the dataset's own
// provenance.json says (a camera file cannot tell), "unknown" without one.
DataProvenance ImportedProvenance(const std::filesystem::path& data, const calibration::Job& job) {
  DataProvenance p;
  const bool frames = std::any_of(job.spec.experiments.begin(), job.spec.experiments.end(),
                                  [](const auto& e) { return !e.second.frames.empty(); });
  p.form = frames ? DataForm::kCameraFiles : DataForm::kCurves;
  p.source = std::filesystem::absolute(data).string();
  const std::string how = frames ? "imported from the camera recordings of the dataset" : "read from the dataset";
  if (std::filesystem::exists(data / kProvenanceFile)) {
    const auto dataset = record::ReadJsonFile<DataProvenance>(data / kProvenanceFile);
    p.origin = dataset.origin;
    p.description = fmt::format("{} by drumlab reproduce; the dataset: {}", how, dataset.description);
  } else {
    p.origin = DataOrigin::kUnknown;
    p.description = fmt::format("{} by drumlab reproduce; the dataset has no {}, so whether its data are measured "
                                "or synthetic is not recorded",
                                how, kProvenanceFile);
  }
  p.metadata = CurrentRunInfo();
  return p;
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
  // The dataset's store is read, never written: a window it lacks (another thread count's fit,
  // a user's edited drum) is run once and kept in OUT/mechanics, which a later run reads first.
  const calibration::WindowStore store(out / "mechanics", {data / "mechanics"});
  auto calibrate_options = [&] {
    CalibrateJobOptions options;
    options.out_dir = out / "calibration";
    options.store = store;
    options.threads_per_run = std::max(1, args.threads);
    return options;
  };
  // Under mpirun the worker ranks run the calibration's drum evaluations and nothing else: rank 0
  // alone writes the output folder.
  if (calibration::LaunchedUnderMpi() && calibration::LauncherRank() > 0) {
    CalibrateJobSummary served;
    CalibrateJob(calibrate_options(), calibration::LoadJob(job_path), &served);
    return 0;
  }
  // Its steps write into subfolders, each under its own lock.
  const FolderLock lock(out);
  const FolderLog log(out);
  ReproduceSummary summary;
  summary.dataset = std::filesystem::absolute(data).string();
  summary.job = std::filesystem::absolute(job_path).string();
  auto step = [&](const std::string& name, const auto& run) {
    const auto t0 = Clock::now();
    spdlog::info("reproduce: {} ...", name);
    run();
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    summary.steps.push_back({name, wall});
    spdlog::info("reproduce: {} done in {:.1f} s", name, wall);
  };

  // 1. Import: loading the job reads every frame folder through the thermography pipeline; the
  //    measured curves go to out/curves.csv and out/curves.h5 (with the repeats) for the report and
  //    for users.
  calibration::Job job;
  step("import", [&] {
    job = calibration::LoadJob(job_path);
    std::vector<ExperimentCurve> curves;
    for (const calibration::ConditionData& d : job.data) curves.push_back(d.curve);
    WriteCurvesCsv(out / "curves.csv", curves);
    h5::WriteAtomically(out / "curves.h5", [&](h5::File& f) { h5::WriteExperiments(f, curves); });
    record::WriteJsonFile(out / kProvenanceFile, ImportedProvenance(data, job));
    summary.conditions = static_cast<int>(curves.size());
  });
  CalibrateJobSummary calibrated;
  step("calibrate", [&] {
    CalibrateJob(calibrate_options(), job, &calibrated);
    if (calibrated.summary.status == "failed") throw RuntimeFailure("reproduce: the calibration failed");
  });
  step("diagnose", [&] {
    DiagnoseJobOptions options;
    options.out_dir = out / "diagnosis";
    options.store = store;
    options.threads_per_run = std::max(1, args.threads);
    options.x = calibrated.summary.best_x;
    DiagnoseJobSummary diagnosed;
    DiagnoseJob(options, job, &diagnosed);
  });
  // 4. The calibrated model per condition on its stored window (no new DEM run): the simulated
  //    curves of the report's Fig. 3. The fullest bed is also run through the DEM once (about a
  //    minute), because the particle picture (Fig. 4) and the heat per mechanism over time (Fig. 5)
  //    need the particles themselves, which a stored window does not keep.
  {
    // The forward model the calibration used: its drum config, and the store's file of each
    // condition's window at the calibrated θ on the first packing.
    const calibration::JobModel jm = calibration::MakeJobModel(job.drum_config, {}, store, "", 1);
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
      solver::RunOptions options;
      options.config = calibration::SolverForwardModel::ConfigFor(jm.base, calibrated.theta, d.condition);
      // λ is stored under the job's name of the condition, which a job may set apart from the
      // curve's condition (`condition = ...` in an [experiments.NAME] table).
      options.config.thermal.lambda = calibrated.file.lambda.at(d.condition.name);
      if (args.threads > 0) options.config.run.threads = args.threads;
      options.out_dir = ChildPath(out / "simulations", name, "condition");
      solver::RunSummary simulated;
      if (name == fullest) {
        step("simulate " + name + " (DEM)", [&] { Simulate(options, &simulated); });
        continue;
      }
      solver::SimulationConfig first_packing = options.config;
      first_packing.particles.packings = 1;
      options.window_from = jm.source->StorePath(first_packing);
      if (!std::filesystem::exists(options.window_from)) {
        spdlog::warn("reproduce: no stored window for {} at the calibrated mechanics ({}) in {} ({}); the report "
                     "shows no simulation of it",
                     name, calibrated.theta.ToString(), store.Describe(), options.window_from.filename().string());
        continue;
      }
      step("simulate " + name, [&] { Simulate(options, &simulated); });
    }
  }
  step("report", [&] {
    reports::ReportOptions options;
    options.job_dir = out;
    reports::ReportSummary reported;
    Report(options, &reported);
  });

  summary.wall_time_s = std::chrono::duration<double>(Clock::now() - start).count();
  summary.report = (out / "report" / "index.html").string();
  summary.metadata = CurrentRunInfo();
  record::WriteJsonFile(out / "summary.json", summary);
  std::cout << "report: " << summary.report << "\n";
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
  AddThreadsOption(*app, args->threads,
                   "OpenMP threads of every drum run of the job (0 = the drum config's run.threads for the DEM run "
                   "of the fullest bed, 1 for windows not stored yet)");
  app->callback([&action, args] { action = [args] { return RunReproduce(*args); }; });
}

}  // namespace drumlab::cli
