#include "drumlab/calibration/emulator_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "drumlab/calibration/design.h"
#include "drumlab/calibration/ensemble_sampler.h"
#include "drumlab/calibration/residual.h"
#include "drumlab/calibration/statistics.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/progress.h"
#include "hash.h"
#include "internal.h"

namespace drumlab::calibration {

namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// One stored design response: the inner model's identity, the condition and θ, bit for bit.
std::filesystem::path PointFile(const WindowStore& store, const std::string& identity,
                                const Condition& c, const MechanicalParameters& theta, int packing = 0) {
  Fnv1a h;
  h.Add(identity);
  h.Add(c.name);
  h.Add(c.rpm);
  h.Add(static_cast<std::int64_t>(c.particles));
  h.Add(c.time_s);
  // What the camera sees of the model's bed changes the response (flow observables, ROI share).
  h.Add(c.camera ? c.camera->ToString() : std::string("no camera"));
  h.Add(static_cast<std::int64_t>(theta.Hash()));
  if (packing != 0) h.Add(static_cast<std::int64_t>(packing));
  const std::filesystem::path name = std::filesystem::path("design") / fmt::format("point_{:016x}.json", h.value());
  return store.FolderHolding({name}) / name;
}

// A stored response is reused only when it was written for the same inputs (the hash names the
// file; the stored identity, condition and θ confirm it). A point whose simulation failed for its
// inputs (SimulationFailure: a blow-up) is stored with its error and not run again: `error` is
// set and `out` left alone.
bool ReadPoint(const std::filesystem::path& file, const std::string& identity, const Condition& c,
               const MechanicalParameters& theta, ConditionResponse* out, std::string* error, int packing = 0) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return false;
  const nlohmann::json j = ParseJson(ReadFile(file, kMaxReadFileBytes, "design point"), file.string());
  try {
    if (j.at("identity").get<std::string>() != identity || j.at("condition").get<std::string>() != c.name ||
        j.at("theta").get<std::map<std::string, double>>() != theta.values || j.value("packing", 0) != packing) {
      throw InputError(fmt::format("{}: this design point belongs to other inputs (model, condition, θ or packing "
                                   "differ); "
                                   "use another store", file.string()));
    }
    if (j.contains("error")) {
      *error = j.at("error").get<std::string>();
      if (error->empty()) throw InputError(fmt::format("{}: `error`: expected the failed run's message", file.string()));
    } else {
      *out = ResponseFromJson(j.at("response"), c);
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(fmt::format("{}: `identity`, `condition`, `theta`, `response` or `error`: {}", file.string(),
                                 e.what()));
  }
  return true;
}

// The conditions as the design evaluates them: without the curves' ROI (CameraView::curve_roi),
// so that a design's responses are the bed's rise and serve any ROI of the same camera view
// (EmulatedModel takes the ROI's share from its reference point, evaluated with the ROI).
std::vector<ConditionData> DesignData(const std::vector<ConditionData>& data) {
  std::vector<ConditionData> out = data;
  for (ConditionData& d : out)
    if (d.condition.camera) d.condition.camera->curve_roi.reset();
  return out;
}

// `r` null: the point's simulation failed for its inputs with `error`.
void WritePoint(const std::filesystem::path& file, const std::string& identity, const Condition& c,
                const MechanicalParameters& theta, const ConditionResponse* r, const std::string& error = {},
                int packing = 0) {
  std::filesystem::create_directories(file.parent_path());
  nlohmann::json j;
  j["identity"] = identity;
  j["condition"] = c.name;
  j["theta"] = theta.values;
  if (packing != 0) j["packing"] = packing;
  if (r != nullptr) j["response"] = ResponseToJson(*r);
  else j["error"] = error;
  WriteJsonAtomically(file, j);
}

}  // namespace

std::string EmulatorOptions::Validate() const {
  if (design_points < 4) return fmt::format("emulator.design_points = {}: at least 4 points per condition", design_points);
  if (refine_points < 0 || max_refinements < 0) return "emulator.refine_points and max_refinements must not be negative";
  if (min_refinements < 0 || min_refinements > max_refinements)
    return fmt::format("emulator.min_refinements = {}: between 0 and max_refinements ({})", min_refinements,
                       max_refinements);
  if (!(refine_fraction > 0.0 && refine_fraction <= 0.5)) return "emulator.refine_fraction must lie in (0, 0.5]";
  if (!(confirm_z > 0.0)) return "emulator.confirm_z must be positive";
  if (walkers != 0 && (walkers < 4 || walkers % 2 != 0)) return "emulator.walkers: 0 (automatic) or an even number >= 4";
  if (steps < 10 || burn_in < 0 || burn_in >= steps) return "emulator.steps >= 10 and 0 <= burn_in < steps";
  if (beds < 1) return "emulator.beds must be at least 1";
  if (threads < 1) return "emulator threads must be at least 1";
  return {};
}

std::vector<std::vector<double>> DesignPoints(const EmulatorOptions& options, const std::vector<FittedParameter>& p,
                                              int round, const std::vector<double>& centre) {
  const ParameterBox box = BoxOf(p);
  if (round == 0) return SobolDesign(box, options.design_points, options.seed).points;
  // Each refinement its own shift, so its points fall between those of the rounds before.
  return RefinementDesign(box, centre, 2.0 * options.refine_fraction, options.refine_points,
                          options.seed + static_cast<std::uint64_t>(round))
      .points;
}

void EvaluateDesign(const EmulatorOptions& options, const std::vector<ConditionData>& job_data,
                    const std::vector<FittedParameter>& parameters, ForwardModel* inner,
                    const solver::EffectsConfig& effects, const std::vector<std::vector<double>>& points,
                    std::vector<ConditionDesign>* designs) {
  const std::vector<ConditionData> data = DesignData(job_data);
  if (designs->size() != data.size()) {
    designs->assign(data.size(), {});
    for (std::size_t c = 0; c < data.size(); ++c) (*designs)[c].condition = data[c].condition;
  }
  const std::string identity = inner->Identity();
  struct Task {
    std::size_t point, condition;
    MechanicalParameters theta;
    std::filesystem::path file;
  };
  std::vector<Task> tasks;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const MechanicalParameters theta = ThetaOf(parameters, points[k]);
    for (std::size_t c = 0; c < data.size(); ++c) {
      tasks.push_back({k, c, theta, PointFile(options.store, identity, data[c].condition, theta)});
    }
  }
  std::vector<std::optional<ConditionResponse>> result(tasks.size());
  std::vector<std::string> error(tasks.size());
  std::vector<std::size_t> todo;
  double pending = 0.0;
  for (std::size_t t = 0; t < tasks.size(); ++t) {
    ConditionResponse r;
    if (ReadPoint(tasks[t].file, identity, data[tasks[t].condition].condition, tasks[t].theta, &r, &error[t])) {
      if (error[t].empty()) result[t] = std::move(r);
      continue;
    }
    todo.push_back(t);
    if (options.pending_particle_steps) {
      pending += options.pending_particle_steps(tasks[t].theta, data[tasks[t].condition].condition);
    }
  }
  const int threads = std::max(1, std::min<int>(options.threads, static_cast<int>(todo.size())));
  // Side by side: the threads, or the worker ranks of an MPI farm.
  const int slots = options.runner != nullptr ? std::max(1, options.runner->Slots()) : threads;
  if (!todo.empty()) {
    if (options.pending_particle_steps) {
      spdlog::info("emulator design: {} of {} windows stored; {} to run, {:.3g} DEM particle-steps, about {:.1f} min "
                   "on {} {} at {:.2g} particle-steps/s each",
                   tasks.size() - todo.size(), tasks.size(), todo.size(), pending,
                   pending / (options.particle_steps_per_s * slots) / 60.0, slots,
                   options.runner != nullptr ? "MPI worker slot(s)" : "thread(s)", options.particle_steps_per_s);
    } else {
      spdlog::info("emulator design: {} of {} points stored; {} to evaluate", tasks.size() - todo.size(), tasks.size(),
                   todo.size());
    }
  }
  Progress progress("emulator design", static_cast<double>(todo.size()));
  std::mutex mutex;
  std::size_t done = 0;
  auto finish = [&](std::size_t t, ConditionResponse r) {
    WritePoint(tasks[t].file, identity, data[tasks[t].condition].condition, tasks[t].theta, &r);
    std::lock_guard<std::mutex> lock(mutex);
    result[t] = std::move(r);
    progress.Update(static_cast<double>(++done));
  };
  if (options.runner != nullptr && !todo.empty()) {
    // MPI: the points' conditions farmed over the ranks, each (point, condition) on its own, as
    // the threads below do: a blow-up is stored as that task's result and never run again.
    Problem farmed;
    farmed.data = data;
    farmed.parameters = parameters;
    farmed.effects = effects;
    farmed.model = inner;
    farmed.lambda.mode = LambdaMode::kShared;
    // todo is in point order: consecutive tasks of one point form one farmed point.
    std::vector<std::vector<double>> xs;
    std::vector<int> farmed_index(points.size(), -1);
    for (std::size_t t : todo) {
      if (farmed_index[tasks[t].point] >= 0) continue;
      farmed_index[tasks[t].point] = static_cast<int>(xs.size());
      xs.push_back(points[tasks[t].point]);
    }
    const std::vector<std::vector<TaskOutcome>> outcomes = options.runner->RunTasks(farmed, xs);
    for (std::size_t t : todo) {
      const auto k = static_cast<std::size_t>(farmed_index[tasks[t].point]);
      const TaskOutcome* o =
          k < outcomes.size() && tasks[t].condition < outcomes[k].size() ? &outcomes[k][tasks[t].condition] : nullptr;
      if (o == nullptr) {
        error[t] = "not evaluated";
      } else if (o->ok) {
        finish(t, o->response);
      } else {
        error[t] = o->error;
        if (o->simulation_failure) {
          WritePoint(tasks[t].file, identity, data[tasks[t].condition].condition, tasks[t].theta, nullptr, error[t]);
        }
      }
    }
  } else {
    const int n = static_cast<int>(todo.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) if (threads > 1)
    for (int q = 0; q < n; ++q) {
      const std::size_t t = todo[static_cast<std::size_t>(q)];
      try {
        ConditionResponse r = inner->Evaluate(tasks[t].theta, data[tasks[t].condition].condition, effects);
        const std::string why = r.Validate(data[tasks[t].condition].condition);
        if (!why.empty()) throw RuntimeFailure(why);
        finish(t, std::move(r));
      } catch (const SimulationFailure& e) {
        error[t] = e.what();
        WritePoint(tasks[t].file, identity, data[tasks[t].condition].condition, tasks[t].theta, nullptr, error[t]);
      } catch (const std::exception& e) {
        error[t] = e.what();
      }
    }
  }
  progress.Finish();
  for (std::size_t t = 0; t < tasks.size(); ++t) {
    if (result[t]) {
      ConditionDesign& d = (*designs)[tasks[t].condition];
      d.x.push_back(points[tasks[t].point]);
      d.responses.push_back(std::move(*result[t]));
    } else {
      spdlog::warn("emulator design: point {} ({}) on {} failed and is left out: {}", tasks[t].point,
                   tasks[t].theta.ToString(), data[tasks[t].condition].condition.name, error[t]);
    }
  }
}

void EvaluateBeds(const EmulatorOptions& options, const std::vector<ConditionData>& job_data,
                  const std::vector<FittedParameter>& parameters, ForwardModel* inner,
                  const solver::EffectsConfig& effects, std::vector<ConditionDesign>* designs) {
  if (options.beds < 2 || !inner->HasSamplingError() || inner->Packings() > 1) return;
  const std::vector<ConditionData> data = DesignData(job_data);
  const std::string identity = inner->Identity();
  struct Task {
    std::size_t condition;
    int packing;
    MechanicalParameters theta;
    std::filesystem::path file;
  };
  std::vector<Task> tasks;
  for (std::size_t c = 0; c < designs->size() && c < data.size(); ++c) {
    ConditionDesign& d = (*designs)[c];
    d.bed_x.clear();
    d.beds.clear();
    if (d.x.empty()) continue;
    const std::size_t k = ReferencePoint(parameters, d.x);
    d.bed_x = d.x[k];
    d.beds.push_back(d.responses[k]);
    const MechanicalParameters theta = ThetaOf(parameters, d.bed_x);
    for (int b = 1; b < options.beds; ++b) {
      tasks.push_back({c, b, theta, PointFile(options.store, identity, data[c].condition, theta, b)});
    }
  }
  std::vector<std::optional<ConditionResponse>> result(tasks.size());
  std::vector<std::string> error(tasks.size());
  std::vector<std::size_t> todo;
  for (std::size_t t = 0; t < tasks.size(); ++t) {
    ConditionResponse r;
    const Task& task = tasks[t];
    if (ReadPoint(task.file, identity, data[task.condition].condition, task.theta, &r, &error[t], task.packing)) {
      if (error[t].empty()) result[t] = std::move(r);
      continue;
    }
    todo.push_back(t);
  }
  if (!todo.empty()) {
    spdlog::info("emulator beds: the reference point on {} more packing(s) per condition, {} windows to run",
                 options.beds - 1, todo.size());
  }
  Progress progress("emulator beds", static_cast<double>(todo.size()));
  std::mutex mutex;
  std::size_t done = 0;
  const int threads = std::max(1, std::min<int>(options.threads, static_cast<int>(todo.size())));
  const int n = static_cast<int>(todo.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) if (threads > 1)
  for (int q = 0; q < n; ++q) {
    const std::size_t t = todo[static_cast<std::size_t>(q)];
    const Task& task = tasks[t];
    const Condition& condition = data[task.condition].condition;
    try {
      ConditionResponse r = inner->EvaluateOnePacking(task.theta, condition, effects, task.packing);
      if (const std::string why = r.Validate(condition); !why.empty()) throw RuntimeFailure(why);
      WritePoint(task.file, identity, condition, task.theta, &r, {}, task.packing);
      std::lock_guard<std::mutex> lock(mutex);
      result[t] = std::move(r);
      progress.Update(static_cast<double>(++done));
    } catch (const SimulationFailure& e) {
      error[t] = e.what();
      WritePoint(task.file, identity, condition, task.theta, nullptr, error[t], task.packing);
    } catch (const std::exception& e) {
      error[t] = e.what();
    }
  }
  progress.Finish();
  for (std::size_t t = 0; t < tasks.size(); ++t) {
    if (result[t]) {
      (*designs)[tasks[t].condition].beds.push_back(std::move(*result[t]));
    } else {
      spdlog::warn("emulator beds: packing {} of {} failed and is left out: {}", tasks[t].packing,
                   data[tasks[t].condition].condition.name, error[t]);
    }
  }
}

Posterior SamplePosterior(const EmulatorOptions& options, const Problem& unheld, const std::vector<double>& start_x,
                          const std::vector<double>& start_lambda) {
  // The model's error of the heat source (the emulator's, the window's, the beds') held at the
  // start point for every θ, as Calibrate holds it: without it λ's posterior would be the
  // measurement's alone.
  Problem problem = unheld;
  if (problem.model->HasSamplingError() && start_x.size() == problem.parameters.size()) {
    const std::string failed =
        HoldModelVarianceAt(&problem, start_x, options.threads, std::numeric_limits<double>::infinity());
    if (!failed.empty()) throw RuntimeFailure("posterior: the model at its start point failed: " + failed);
  }
  const std::size_t d = problem.parameters.size();
  const std::size_t nc = problem.data.size();
  // λ as the objective has it: one shared, one per condition, or fixed (then not sampled).
  const LambdaMode mode = problem.lambda.mode;
  const std::size_t nl = mode == LambdaMode::kFixed ? 0 : (mode == LambdaMode::kShared ? 1 : nc);
  Posterior post;
  for (const auto& p : problem.parameters) post.names.push_back(p.name);
  if (nl == 1) post.names.push_back("lambda");
  for (std::size_t c = 0; c < nl && nl > 1; ++c) post.names.push_back("lambda_" + problem.data[c].condition.name);
  const std::size_t dim = d + nl;
  post.map = start_x;
  for (std::size_t c = 0; c < nl; ++c) post.map.push_back(start_lambda[c]);

  auto log_probability = [&](std::span<const double> v) -> double {
    for (std::size_t i = 0; i < d; ++i) {
      if (!(v[i] >= problem.parameters[i].lower && v[i] <= problem.parameters[i].upper)) {
        return -std::numeric_limits<double>::infinity();
      }
    }
    for (std::size_t c = 0; c < nl; ++c) {
      if (!(v[d + c] >= problem.lambda.lower && v[d + c] <= problem.lambda.upper)) {
        return -std::numeric_limits<double>::infinity();
      }
    }
    const MechanicalParameters theta = problem.Theta(std::vector<double>(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(d)));
    double chi2 = 0.0;
    std::vector<ConditionResponse> responses(nc);
    for (std::size_t c = 0; c < nc; ++c) {
      responses[c] = problem.model->Evaluate(theta, problem.data[c].condition, problem.effects);
      const ConditionResponse& r = responses[c];
      const double lambda = nl == 0 ? problem.lambda.fixed_value : v[d + (nl == 1 ? 0 : c)];
      for (double z : Whiten(problem.data[c], RiseResidual(problem.data[c], r, lambda))) chi2 += z * z;
      for (const Observable& o : problem.data[c].observables) {
        const double z = ObservableResidual(o, r, problem.data[c].condition.name);
        chi2 += problem.observable_weight * z * z;
      }
    }
    // The cut (TargetsSpec::curves_inform_mechanics): the curves' χ² less its minimum over λ at
    // this θ is λ's conditional likelihood and carries no information on θ, which the flow
    // observables alone give.
    if (!problem.curves_inform_mechanics && nl > 0) {
      chi2 -= ProjectLambda(problem.data, responses, problem.lambda, problem.observable_weight).chi2_temperature;
    }
    return -0.5 * chi2;
  };

  EnsembleOptions so;
  so.walkers = options.walkers != 0 ? options.walkers : static_cast<int>(std::max<std::size_t>(16, 4 * dim));
  so.steps = options.steps;
  so.burn_in = options.burn_in;
  so.seed = options.seed;
  // Walkers start in a small ball around the optimum, inside the box (Goodman & Weare 2010 §5).
  so.centre = post.map;
  so.scale.resize(dim);
  for (std::size_t i = 0; i < d; ++i) so.scale[i] = 0.02 * (problem.parameters[i].upper - problem.parameters[i].lower);
  for (std::size_t c = 0; c < nl; ++c) so.scale[d + c] = 0.02 * (problem.lambda.upper - problem.lambda.lower);
  // Thinned for the corner plot: about 2000 samples kept.
  so.thin = std::max(1, (so.steps - so.burn_in) * so.walkers / 2000);
  const EnsembleResult s = SampleEnsemble(log_probability, so);
  post.mean = s.mean;
  post.std = s.std;
  post.covariance = s.covariance;
  for (const auto& q : s.quantiles) post.quantiles.emplace_back(q.begin(), q.end());
  post.acceptance = s.acceptance_fraction;
  post.autocorrelation_steps = s.autocorrelation_time;
  post.walkers = so.walkers;
  post.steps = so.steps;
  post.burn_in = so.burn_in;
  post.warning = s.warning;
  post.chain = s.samples;
  post.log_probability = s.log_probability;
  return post;
}

namespace {

// The confirmation run: the inner model at x against the emulator's prediction, output by output.
Confirmation Confirm(const EmulatorOptions& options, const std::vector<ConditionData>& data,
                     const std::vector<FittedParameter>& parameters, ForwardModel* inner, const EmulatedModel& emulated,
                     const solver::EffectsConfig& effects, const std::vector<double>& x,
                     std::vector<ConditionDesign>* designs) {
  Confirmation out;
  out.x = x;
  EvaluateDesign(options, data, parameters, inner, effects, {x}, designs);
  for (std::size_t c = 0; c < data.size(); ++c) {
    const ConditionDesign& d = (*designs)[c];
    if (d.x.empty() || d.x.back() != x) {
      out.rows.push_back({data[c].condition.name, "(run failed)", NAN, NAN, NAN, NAN,
                          std::numeric_limits<double>::infinity()});
      continue;
    }
    ConditionDesign last{d.condition, {x}, {d.responses.back()}, {}, {}};
    const auto predicted = emulated.Predict(data[c].condition.name, x);
    for (const OutputSamples& o : EmulatedOutputs(last)) {
      const auto it = predicted.find(o.name);
      if (it == predicted.end()) continue;
      ConfirmationRow row;
      row.condition = data[c].condition.name;
      row.output = o.name;
      row.dem = o.values[0];
      // The window's own error as the emulator was fitted with it (NoiseScale: the blocked error
      // scaled to the beds' spread), so that the check is as sharp as the emulator's claim.
      row.dem_std = std::sqrt(std::max(0.0, o.noise_variance[0] * emulated.NoiseScale(o.name)));
      row.emulator = it->second.mean;
      // One window against the emulator's mean: the emulator's error and the scatter of a window
      // about the mean beyond its own blocked error (the nugget).
      row.emulator_std = std::sqrt(std::max(0.0, it->second.observation_variance));
      const double s = std::hypot(row.dem_std, row.emulator_std);
      row.z = s > 0.0 ? (row.dem - row.emulator) / s : (row.dem == row.emulator ? 0.0 : INFINITY);
      out.max_abs_z = std::max(out.max_abs_z, std::abs(row.z));
      out.rows.push_back(row);
    }
  }
  out.passed = out.max_abs_z <= options.confirm_z;
  return out;
}

}  // namespace

void CalibrateWithEmulator(const EmulatorOptions& options, const Options& nlopt, const Job& job, ForwardModel* inner,
                           const solver::EffectsConfig& effects, EmulatorRun* run) {
  if (const std::string why = options.Validate(); !why.empty()) throw UsageError(why);
  *run = EmulatorRun{};
  std::vector<ConditionDesign> designs;
  std::vector<double> centre;
  for (int round = 0; round <= options.max_refinements; ++round) {
    auto t0 = std::chrono::steady_clock::now();
    EvaluateDesign(options, job.data, job.parameters, inner, effects, DesignPoints(options, job.parameters, round, centre),
                   &designs);
    if (round == 0) EvaluateBeds(options, job.data, job.parameters, inner, effects, &designs);
    run->design_wall_s += Seconds(t0);

    t0 = std::chrono::steady_clock::now();
    GaussianProcessOptions fit;
    fit.seed = options.seed;
    EmulatedModel emulated(inner, job.parameters, designs, fit, options.threads);
    const Problem problem = MakeProblem(job, &emulated, effects);
    Options o = nlopt;
    // The emulator answers in microseconds: no farm, and at least the budget of a thorough search
    // (a DEM job's budget is sized for minutes per evaluation).
    o.runner = nullptr;
    o.screen_points = std::max(o.screen_points, 32);
    o.local_starts = std::max(o.local_starts, 2);
    o.max_evaluations = std::max(o.max_evaluations, 400);
    o.log_path = options.out_dir.empty() ? std::filesystem::path{}
                                         : options.out_dir / fmt::format("emulator_round{}.jsonl", round);
    Summary summary;
    Calibrate(o, problem, &summary);
    run->posterior = SamplePosterior(options, problem, summary.best_x,
                                     problem.lambda.mode == LambdaMode::kShared
                                         ? std::vector<double>{summary.lambda.empty() ? 0.0 : summary.lambda[0]}
                                         : summary.lambda);
    run->fit_wall_s += Seconds(t0);
    run->emulator = emulated.ToJson(/*with_design=*/true);
    run->summary = std::move(summary);
    run->rounds = round + 1;

    t0 = std::chrono::steady_clock::now();
    Confirmation confirmation = Confirm(options, job.data, job.parameters, inner, emulated, effects,
                                        run->summary.best_x, &designs);
    run->confirm_wall_s += Seconds(t0);
    const bool refine = round < options.max_refinements && (!confirmation.passed || round < options.min_refinements);
    spdlog::info("emulator round {}: {} design points per condition, fit {}, confirmation max |z| = {:.2f} ({}{})",
                 round, designs.empty() ? 0 : designs[0].x.size(), problem.Theta(run->summary.best_x).ToString(),
                 confirmation.max_abs_z, confirmation.passed ? "within the emulator's error" : "outside",
                 refine ? (confirmation.passed ? "; refining: emulator.min_refinements" : ": refining") : "");
    run->confirmations.push_back(std::move(confirmation));
    if (!refine) break;
    centre = run->summary.best_x;
  }
  // The posterior is the reported uncertainty: the emulator's error and the windows' noise are in
  // it, where the local Jacobian of the emulator knows neither.
  ParameterUncertainty& u = run->summary.uncertainty;
  for (std::size_t i = 0; i < u.names.size(); ++i) {
    const auto it = std::find(run->posterior.names.begin(), run->posterior.names.end(), u.names[i]);
    if (it == run->posterior.names.end()) continue;
    const std::size_t k = static_cast<std::size_t>(it - run->posterior.names.begin());
    const double s = run->posterior.std[k];
    const double scale = u.std[i] > 0.0 ? u.std_scaled[i] / u.std[i] : 1.0;
    // The value beside the posterior's σ is the posterior's mean: the optimum (`best`, where the
    // confirmation ran) of a posterior piled against a bound sits at the bound, and the σ of that
    // truncated posterior is no interval about it.
    u.value[i] = run->posterior.mean[k];
    u.std[i] = s;
    u.std_scaled[i] = s * scale;
    // A flat prior on [lower, upper] has σ = range/√12: a posterior about as wide says the data
    // do not constrain the parameter, whatever the fit's value.
    if (i < job.parameters.size()) {
      const FittedParameter& p = job.parameters[i];
      const double prior_std = (p.upper - p.lower) / std::sqrt(12.0);
      if (s > 0.8 * prior_std) {
        run->summary.warnings.push_back(fmt::format(
            "{} is not identified by these data: its posterior σ {:.3g} is {:.0f} % of a flat prior's on [{}, {}]; "
            "its fitted value {:.3g} is one point of the box, not a measurement",
            p.name, s, 100.0 * s / prior_std, p.lower, p.upper, u.value[i]));
      }
    }
  }
  run->design_points = designs.empty() ? 0 : static_cast<int>(designs[0].x.size());
  run->confirm_z = options.confirm_z;
  run->beds = designs.empty() ? 0 : static_cast<int>(designs[0].beds.size());
  run->dem_windows = run->design_points * std::max(1, inner->Packings()) + std::max(0, run->beds - 1);
  if (!run->confirmations.back().passed) {
    run->summary.warnings.push_back(fmt::format(
        "the confirmation DEM run at the fit is {:.1f} σ from the emulator after {} refinement(s): the emulator's "
        "error is understated near the fit; the posterior is conditional on the emulator",
        run->confirmations.back().max_abs_z, run->rounds - 1));
  }
}

EmulatorOptions EmulatorOptionsFromJob(const Job& job, const WindowStore& store,
                                       const std::filesystem::path& out_dir) {
  const EmulatorSpec& e = job.spec.emulator;
  EmulatorOptions o;
  o.design_points = e.design_points;
  o.refine_points = e.refine_points;
  o.refine_fraction = e.refine_fraction;
  o.min_refinements = e.min_refinements;
  o.max_refinements = e.max_refinements;
  o.confirm_z = e.confirm_z;
  o.walkers = e.walkers;
  o.steps = e.steps;
  o.burn_in = e.burn_in;
  o.beds = e.beds;
  o.seed = job.spec.algorithm.seed;
  o.threads = job.spec.algorithm.threads;
  o.store = store;
  o.out_dir = out_dir;
  return o;
}

nlohmann::json EmulatorRunJson(const EmulatorRun& run) {
  nlohmann::json j;
  j["rounds"] = run.rounds;
  j["design_points_per_condition"] = run.design_points;
  j["dem_windows_per_condition"] = run.dem_windows;
  j["beds"] = run.beds;
  j["wall_s"] = {{"design", run.design_wall_s}, {"fit", run.fit_wall_s}, {"confirmation", run.confirm_wall_s}};
  j["emulator"] = run.emulator;
  nlohmann::json p;
  const Posterior& q = run.posterior;
  p["names"] = q.names;
  p["mean"] = q.mean;
  p["std"] = q.std;
  p["map"] = q.map;
  p["covariance"] = q.covariance;
  p["quantiles_percent"] = {2.5, 16.0, 50.0, 84.0, 97.5};
  p["quantiles"] = q.quantiles;
  p["acceptance"] = q.acceptance;
  p["autocorrelation_steps"] = q.autocorrelation_steps;
  p["walkers"] = q.walkers;
  p["steps"] = q.steps;
  p["burn_in"] = q.burn_in;
  p["warning"] = q.warning;
  p["chain"] = q.chain;  // thinned samples (about 2000), for the report's corner plot
  p["log_probability"] = q.log_probability;
  j["posterior"] = p;
  j["confirm_z"] = run.confirm_z;
  nlohmann::json cs = nlohmann::json::array();
  for (const Confirmation& c : run.confirmations) {
    nlohmann::json cj;
    cj["x"] = c.x;
    cj["max_abs_z"] = c.max_abs_z;
    cj["passed"] = c.passed;
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& r : c.rows) {
      rows.push_back({{"condition", r.condition}, {"output", r.output}, {"dem", r.dem}, {"dem_std", r.dem_std},
                      {"emulator", r.emulator}, {"emulator_std", r.emulator_std}, {"z", r.z}});
    }
    cj["rows"] = rows;
    cs.push_back(cj);
  }
  j["confirmations"] = cs;
  return j;
}

}  // namespace drumlab::calibration
