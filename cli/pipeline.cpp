#include "pipeline.h"

#include <cmath>
#include <memory>

#include <spdlog/spdlog.h>

#include "commands.h"
#include "drumlab/calibration/emulator_calibration.h"
#include "drumlab/calibration/mpi_farm.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/folder_lock.h"
#include "drumlab/core/record.h"
#include "drumlab/core/run_info.h"
#include "drumlab/thermography/frame.h"
#include "drumlab/thermography/readers.h"

namespace drumlab::cli {

namespace {
// The inputs beside the results, written before the run: the job after its --set overrides and
// the effective drum config the model was built from (after --drum-set).
void WriteInputs(const std::filesystem::path& out_dir, const calibration::Job& job,
                 const solver::SimulationConfig& drum) {
  WriteFileAtomically(out_dir / "job.toml", job.effective_toml);
  WriteFileAtomically(out_dir / "drum.toml", solver::ToToml(drum));
}
}  // namespace

void CalibrateJob(const CalibrateJobOptions& options, const calibration::Job& job, CalibrateJobSummary* out) {
  using namespace calibration;
  *out = CalibrateJobSummary{};
  JobModel jm = MakeJobModel(job.drum_config, options.drum_overrides, options.store, options.mode,
                             options.threads_per_run);
  const Problem problem = MakeProblem(job, jm.model.get(), jm.base.effects);
  Options calibrate = OptionsFromJob(job, options.out_dir);
  std::unique_ptr<MpiFarm> farm;
  if (LaunchedUnderMpi()) {
    if (!MpiAvailable()) throw UsageError("launched under MPI but this drumlab was built without DRUMLAB_WITH_MPI");
    farm = std::make_unique<MpiFarm>();
    if (farm->rank() > 0) {
      farm->Serve(problem);
      out->mpi_worker = true;
      return;
    }
    spdlog::info("MPI: rank 0 drives the job, {} worker ranks run the evaluations", farm->size() - 1);
    calibrate.runner = farm.get();
  }
  const FolderLock lock(options.out_dir);  // by the rank that writes only
  const FolderLog log(options.out_dir);
  WriteInputs(options.out_dir, job, jm.base);
  if (job.spec.emulator.enabled) {
    EmulatorOptions emulator = EmulatorOptionsFromJob(job, options.store, options.out_dir);
    emulator.runner = farm.get();
    emulator.pending_particle_steps = [&jm](const MechanicalParameters& theta, const Condition& condition) {
      return jm.model->PendingParticleSteps(theta, condition);
    };
    EmulatorRun run;
    CalibrateWithEmulator(emulator, calibrate, job, jm.model.get(), jm.base.effects, &run);
    WriteJsonAtomically(options.out_dir / "emulator.json", EmulatorRunJson(run));
    out->summary = std::move(run.summary);
  } else {
    Calibrate(calibrate, problem, &out->summary);
  }
  if (farm) farm->StopWorkers();
  WriteResults(options.out_dir, problem, out->summary);
  out->file = out->summary.ToFile(problem);
  out->theta = job.Theta(out->summary.best_x);
}

namespace {

// The emissivity the camera conversion used for the bed: frame folders are imported with the
// files' own object parameters (no override), so it is the first frame's stated emissivity; NaN
// when the job reads no frames. `source` names the file.
double CameraEmissivity(const calibration::Job& job, std::string* source) {
  for (const auto& [name, spec] : job.spec.experiments) {
    if (spec.frames.empty()) continue;
    const std::filesystem::path repeat = job.path.parent_path() / spec.frames / "repeat_1";
    if (!std::filesystem::is_directory(repeat)) continue;
    const thermography::Recording recording = thermography::Recording::Open({repeat});
    if (recording.size() == 0) continue;
    thermography::Frame frame;
    recording.Read(0, &frame);
    if (!frame.camera) continue;
    *source = "the emissivity the camera conversion used for the bed (" + recording.file(0).string() + ")";
    return frame.camera->object.emissivity;
  }
  return std::nan("");
}

}  // namespace

void DiagnoseJob(const DiagnoseJobOptions& options, const calibration::Job& job, DiagnoseJobSummary* out) {
  using namespace calibration;
  *out = DiagnoseJobSummary{};
  JobModel jm = MakeJobModel(job.drum_config, options.drum_overrides, options.store, options.mode,
                              options.threads_per_run);
  const FolderLock lock(options.out_dir);
  const FolderLog log(options.out_dir);
  WriteInputs(options.out_dir, job, jm.base);
  diagnosis::DiagnosisProblem problem;
  problem.data = job.data;
  problem.theta = job.Theta(options.x.empty() ? job.Start() : options.x);
  problem.baseline = jm.base.effects;
  problem.model = jm.model.get();
  problem.lambda_lower = job.spec.lambda.lower;
  problem.lambda_upper = job.spec.lambda.upper;
  // One surface, one emissivity: radiation's emissivity has the camera's as its prior unless the
  // job states one.
  {
    std::string source = "diagnosis.emissivity of the job";
    const double emissivity = std::isfinite(job.spec.diagnosis.emissivity) ? job.spec.diagnosis.emissivity
                                                                          : CameraEmissivity(job, &source);
    if (std::isfinite(emissivity))
      problem.priors = diagnosis::CameraEmissivityPriors(emissivity, job.spec.diagnosis.emissivity_std, source);
  }
  // A new speed or fill is simulated only where its drum windows are stored (no DEM run here).
  problem.can_evaluate = [&jm, theta = problem.theta](const calibration::Condition& c) {
    for (int k = 0; k < jm.model->Packings(); ++k) {
      solver::SimulationConfig config = SolverForwardModel::ConfigFor(jm.model->base(), theta, c);
      config.particles.seed += static_cast<std::uint64_t>(k);
      config.particles.packings = 1;
      if (!std::filesystem::exists(jm.source->StorePath(config))) return false;
    }
    return true;
  };
  diagnosis::DiagnosisFile& file = out->file;
  diagnosis::Diagnose(diagnosis::DiagnosisOptionsFromJob(job), problem, &file.summary);
  file.curves = diagnosis::BeforeAfterCurves(problem, file.summary);
  file.mechanics = problem.theta.values;
  file.model = jm.model->Describe();
  file.metadata = CurrentRunInfo();
  record::WriteJsonFile(options.out_dir / "diagnosis.json", file);
  WriteFileAtomically(options.out_dir / "diagnosis.md", file.summary.ToMarkdown());
  nlohmann::json s;
  s["verdict"] = file.summary.verdict;
  s["verdict_reason"] = file.summary.verdict_reason;
  s["evaluations"] = file.summary.evaluations;
  s["wall_s"] = file.summary.wall_s;
  s["diagnosis"] = "diagnosis.json";
  s["metadata"] = RunMetadata();
  WriteJsonAtomically(options.out_dir / "summary.json", s);
}

void Simulate(const solver::RunOptions& options, solver::RunSummary* summary) {
  // Before the lock and the log write into the folder: a refused resume leaves it as it was.
  if (options.resume) solver::CheckResume(options);
  const FolderLock lock(options.out_dir);
  const FolderLog log(options.out_dir, /*flush_every_line=*/true);
  solver::Run(options, summary);
}

void Report(const reports::ReportOptions& options, reports::ReportSummary* summary) {
  std::filesystem::path out = std::filesystem::absolute(options.out_dir.empty() ? options.job_dir / "report"
                                                                                : options.out_dir);
  if (!out.has_filename()) out = out.parent_path();
  const FolderLock lock(out, out.parent_path() / ("." + out.filename().string() + ".lock"));
  reports::WriteReport(options, summary);
}

}  // namespace drumlab::cli
