// drumlab diagnose JOB --out DIR [--calibration CAL_DIR] [--set k=v]... [--mode lumped|replay]
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "drumlab/calibration/job.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/folder_lock.h"
#include "drumlab/core/run_info.h"
#include "drumlab/diagnosis/diagnose.h"

namespace drumlab::cli {

namespace {

struct DiagnoseArgs {
  std::string job;
  std::vector<std::string> overrides;
  std::vector<std::string> drum_overrides;
  std::string out_dir;
  std::string calibration_dir;
  std::string store_dir;
  std::string mode = "lumped";
};

// The report's before/after figure: each condition's measured curve with the baseline model and
// the verdict's model, each at its own fitted shared λ (no verdict: the baseline only).
nlohmann::json BeforeAfterCurves(const diagnosis::DiagnosisProblem& problem,
                                 const diagnosis::DiagnosisSummary& summary) {
  using namespace calibration;
  using namespace diagnosis;
  const CandidateResult* winner = nullptr;
  for (const CandidateResult& c : summary.ranking) {
    if (c.effect == summary.verdict) winner = &c;
  }
  solver::EffectsConfig best = problem.baseline;
  if (winner != nullptr) {
    for (const FittedEffectParameter& p : winner->params) SetEffectParameter(best, p.key, p.value);
  }
  nlohmann::json curves = nlohmann::json::object();
  for (const ConditionData& d : problem.data) {
    nlohmann::json c = {{"time_s", d.condition.time_s},
                        {"measured_K", d.rise_K},
                        {"std_K", d.curve.std_K},
                        {"baseline_K", problem.model->Evaluate(problem.theta, d.condition, problem.baseline)
                                           .RiseAt(summary.baseline.lambda)}};
    if (winner != nullptr) {
      c["best_K"] = problem.model->Evaluate(problem.theta, d.condition, best).RiseAt(winner->lambda);
      c["best_effect"] = winner->effect;
    }
    curves[d.condition.name] = c;
  }
  return curves;
}

int RunDiagnose(const DiagnoseArgs& args) {
  using namespace calibration;
  using namespace diagnosis;
  if (args.out_dir.empty()) throw UsageError("diagnose: --out DIR is required");
  const Job job = LoadJob(args.job, args.overrides);
  const std::filesystem::path store = args.store_dir.empty() ? job.path.parent_path() / "mechanics" : std::filesystem::path(args.store_dir);
  JobModel jm = MakeJobModel(job.drum_config, args.drum_overrides, store, args.mode, 1);
  const FolderLock lock(args.out_dir);
  const FolderLog log(args.out_dir);
  // Mechanics: the calibrated best point, else the job's start values (the drum config's own
  // coefficients when the job fits none).
  std::vector<double> x = job.Start();
  if (!args.calibration_dir.empty()) {
    const auto path = std::filesystem::path(args.calibration_dir) / "summary.json";
    const nlohmann::json cal = nlohmann::json::parse(ReadFile(path));
    for (std::size_t i = 0; i < job.parameters.size(); ++i) {
      const auto& best = cal.at("best");
      if (!best.contains(job.parameters[i].name)) {
        throw InputError(path.string() + ": `best` has no " + job.parameters[i].name);
      }
      x[i] = best[job.parameters[i].name].get<double>();
    }
  }
  DiagnosisProblem problem;
  problem.data = job.data;
  problem.theta = job.Theta(x);
  problem.baseline = jm.base.effects;
  problem.model = jm.model.get();
  problem.lambda_lower = job.spec.lambda.lower;
  problem.lambda_upper = job.spec.lambda.upper;
  DiagnosisSummary summary;
  Diagnose(DiagnosisOptionsFromJob(job), problem, &summary);
  const std::filesystem::path out = args.out_dir;
  nlohmann::json j = summary.ToJson();
  j["curves"] = BeforeAfterCurves(problem, summary);
  j["mechanics"] = problem.theta.values;
  j["model"] = jm.model->Describe();
  j["metadata"] = RunMetadata();
  WriteJsonAtomically(out / "diagnosis.json", j);
  WriteFileAtomically(out / "diagnosis.md", summary.ToMarkdown());
  nlohmann::json s;
  s["verdict"] = summary.verdict;
  s["verdict_reason"] = summary.verdict_reason;
  s["evaluations"] = summary.evaluations;
  s["wall_s"] = summary.wall_s;
  s["diagnosis"] = "diagnosis.json";
  s["metadata"] = RunMetadata();
  WriteJsonAtomically(out / "summary.json", s);
  std::cout << summary.ToMarkdown() << "\nresults in " << out.string() << "\n";
  return 0;
}

}  // namespace

void AddDiagnose(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("diagnose", "diagnose the remaining sim-to-real gap");
  auto args = std::make_shared<DiagnoseArgs>();
  app->add_option("job", args->job, "calibration job (TOML)")->required()->check(CLI::ExistingFile);
  app->add_option("--set", args->overrides, "override a job key")->take_all();
  app->add_option("--drum-set", args->drum_overrides, "override a key of the job's drum config")->take_all();
  app->add_option("--out", args->out_dir, "output directory (diagnosis.json, diagnosis.md, summary.json)");
  app->add_option("--calibration", args->calibration_dir, "output of `drumlab calibrate` (its best mechanics)")
      ->check(CLI::ExistingDirectory);
  app->add_option("--store", args->store_dir, "stored mechanics (default: mechanics/ beside the job)");
  app->add_option("--mode", args->mode, "thermal evaluation: lumped (default) or replay")
      ->check(CLI::IsMember({"replay", "lumped"}));
  app->callback([&action, args] { action = [args] { return RunDiagnose(*args); }; });
}

}  // namespace drumlab::cli
