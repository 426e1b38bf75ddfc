// The calibration problem and the driver's options from a job (calibrate.h).
#include "drumlab/calibration/calibrate.h"

#include "drumlab/core/config.h"
#include "hash.h"

namespace drumlab::calibration {

Problem MakeProblem(const Job& job, ForwardModel* model, const solver::EffectsConfig& effects) {
  Problem p;
  p.data = job.data;
  p.parameters = job.parameters;
  p.lambda.mode = ParseLambdaMode(job.spec.lambda.mode);
  p.lambda.fixed_value = job.spec.lambda.value;
  p.lambda.lower = job.spec.lambda.lower;
  p.lambda.upper = job.spec.lambda.upper;
  p.observable_weight = job.spec.targets.observable_weight;
  p.curves_inform_mechanics = job.spec.targets.curves_inform_mechanics;
  p.effects = effects;
  p.model = model;
  // The evaluation log is reused only by the same job on the same model: its data, parameters and
  // targets (the job's own fingerprint), the model's identity (drum config after --drum-set, mode,
  // store) and the model's effects.
  auto hash_of = [](const std::string& s) {
    Fnv1a h;
    h.Add(s);
    return h.value();
  };
  solver::EffectsConfig fx = effects;
  p.fingerprint_parts = {{"job data, parameters and targets", job.fingerprint},
                         {"model (drum config after overrides, thermal mode, mechanics store)",
                          hash_of(model != nullptr ? model->Identity() : std::string())},
                         {"model effects", hash_of(config::ToToml(fx, "effects"))}};
  Fnv1a all;
  for (const auto& [name, value] : p.fingerprint_parts) {
    all.Add(name);
    all.Add(static_cast<std::int64_t>(value));
  }
  p.fingerprint = all.value();
  return p;
}

Options OptionsFromJob(const Job& job, const std::filesystem::path& out_dir) {
  Options o;
  const AlgorithmSpec& a = job.spec.algorithm;
  o.algorithm = a.name;
  o.local_algorithm = a.local;
  o.screen_points = a.screen_points;
  o.local_starts = a.local_starts;
  o.max_evaluations = a.max_evaluations;
  o.xtol_rel = a.xtol_rel;
  o.ftol_rel = a.ftol_rel;
  o.initial_step = a.initial_step;
  o.seed = a.seed;
  o.threads = a.threads;
  o.uncertainty = job.spec.uncertainty.enabled;
  o.uncertainty_step = job.spec.uncertainty.relative_step;
  if (!out_dir.empty()) o.log_path = out_dir / "evaluations.jsonl";
  return o;
}

}  // namespace drumlab::calibration
