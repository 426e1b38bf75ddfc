// The calibration driver: a parallel quasi-random screen, then NLopt local searches from the best
// screen points (NLopt evaluates one point at a time; calibration notes §5.2), all through a
// durable evaluation log that doubles as a cache, so a killed job resumes without losing or
// repeating an evaluation.
#include "drumlab/calibration/calibrate.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <limits>
#include <memory>

#include <nlopt.hpp>
#include <spdlog/spdlog.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/progress.h"
#include "evaluator.h"
#include "hash.h"
#include "internal.h"
#include "uncertainty.h"

namespace drumlab::calibration {

namespace {

nlopt::algorithm LocalAlgorithm(const std::string& name) {
  if (name == "BOBYQA") return nlopt::LN_BOBYQA;
  if (name == "SBPLX") return nlopt::LN_SBPLX;
  if (name == "COBYLA") return nlopt::LN_COBYLA;
  if (name == "NELDERMEAD") return nlopt::LN_NELDERMEAD;
  throw UsageError("algorithm `" + name + "` is not a local NLopt algorithm");
}

bool IsLocal(const std::string& name) {
  return name == "BOBYQA" || name == "SBPLX" || name == "COBYLA" || name == "NELDERMEAD";
}

// Local algorithms whose runs do not touch NLopt's global random state (parallel-safe).
bool IsDeterministicLocal(const std::string& name) {
  return name == "BOBYQA" || name == "SBPLX" || name == "NELDERMEAD";
}

std::vector<double> ToX(const Problem& p, const std::vector<double>& u) {
  std::vector<double> x(u.size());
  for (std::size_t i = 0; i < u.size(); ++i) {
    const auto& par = p.parameters[i];
    x[i] = std::clamp(par.lower + u[i] * (par.upper - par.lower), par.lower, par.upper);
  }
  return x;
}

std::vector<double> ToU(const Problem& p, const std::vector<double>& x) {
  std::vector<double> u(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const auto& par = p.parameters[i];
    u[i] = (x[i] - par.lower) / (par.upper - par.lower);
  }
  return u;
}

struct SearchContext {
  Evaluator* evaluator;
  const Problem* problem;
  std::string phase;
  int threads;
  nlopt::opt* opt;
  double best = std::numeric_limits<double>::infinity();
};

double NloptObjective(unsigned n, const double* u, double* grad, void* data) {
  (void)grad;  // derivative-free algorithms only
  auto* ctx = static_cast<SearchContext*>(data);
  const std::vector<double> x = ToX(*ctx->problem, std::vector<double>(u, u + n));
  auto entry = ctx->evaluator->Get(x, ctx->phase, ctx->threads);
  if (!entry) {
    ctx->opt->force_stop();
    return std::numeric_limits<double>::max();
  }
  ctx->best = std::min(ctx->best, entry->record.objective);
  return entry->record.objective;
}

struct SearchResult {
  std::string phase;
  std::string result;  // NLopt's return code
  bool converged = false;
};

SearchResult RunNlopt(nlopt::algorithm algorithm, const std::string& local_name, const Options& options,
                      const Problem& problem, Evaluator& evaluator, const std::vector<double>& x0,
                      int maxeval, const std::string& phase, int threads) {
  const unsigned n = static_cast<unsigned>(problem.parameters.size());
  nlopt::opt opt(algorithm, n);
  opt.set_lower_bounds(std::vector<double>(n, 0.0));
  opt.set_upper_bounds(std::vector<double>(n, 1.0));
  opt.set_maxeval(std::max(1, maxeval));
  opt.set_xtol_rel(options.xtol_rel);
  opt.set_ftol_rel(options.ftol_rel);
  if (IsLocal(options.algorithm) || algorithm == nlopt::LN_BOBYQA) {
    opt.set_initial_step(std::vector<double>(n, options.initial_step));
  }
  if (algorithm == nlopt::G_MLSL_LDS) {
    nlopt::opt local(LocalAlgorithm(local_name), n);
    local.set_xtol_rel(std::max(options.xtol_rel, 1e-4));  // MLSL's defaults are far too tight
    local.set_ftol_rel(std::max(options.ftol_rel, 1e-8));
    local.set_initial_step(std::vector<double>(n, options.initial_step));
    opt.set_local_optimizer(local);
  }
  SearchContext ctx{&evaluator, &problem, phase, threads, &opt};
  opt.set_min_objective(NloptObjective, &ctx);
  std::vector<double> u = ToU(problem, x0);
  for (double& v : u) v = std::clamp(v, 0.0, 1.0);
  double f = 0.0;
  SearchResult out;
  out.phase = phase;
  try {
    const nlopt::result r = opt.optimize(u, f);
    out.converged = r == nlopt::XTOL_REACHED || r == nlopt::FTOL_REACHED || r == nlopt::STOPVAL_REACHED;
    out.result = r == nlopt::MAXEVAL_REACHED ? "maxeval" : (out.converged ? "converged" : "stopped");
  } catch (const nlopt::forced_stop&) {
    out.result = "interrupted";
  } catch (const nlopt::roundoff_limited&) {
    out.result = "roundoff_limited";
    out.converged = true;  // as far as the noise allows
  } catch (const std::exception& e) {
    out.result = std::string("failed: ") + e.what();
    spdlog::warn("{}: NLopt stopped: {}", phase, e.what());
  }
  return out;
}

}  // namespace

std::string Options::Validate(const Problem& problem) const {
  static const std::vector<std::string> algorithms = {"BOBYQA", "SBPLX", "COBYLA", "NELDERMEAD",
                                                      "DIRECT-L", "CRS2", "MLSL"};
  if (std::find(algorithms.begin(), algorithms.end(), algorithm) == algorithms.end()) {
    return "unknown algorithm `" + algorithm + "`";
  }
  if (!IsLocal(local_algorithm)) return "MLSL's local algorithm must be BOBYQA, SBPLX, COBYLA or NELDERMEAD";
  if (problem.model == nullptr) return "no forward model";
  if (problem.data.empty()) return "no experiments";
  if (max_evaluations < 1) return "max_evaluations must be positive";
  if (threads < 1) return "threads must be positive";
  if (algorithm == "BOBYQA" && problem.parameters.size() < 2 && !problem.parameters.empty()) {
    return "BOBYQA needs at least two parameters; use SBPLX or COBYLA for one";
  }
  for (const auto& p : problem.parameters) {
    if (!(p.upper > p.lower)) return "parameter " + p.name + ": upper bound must exceed the lower";
  }
  return {};
}

void Calibrate(const Options& options, const Problem& job_problem, Summary* summary) {
  if (summary == nullptr) throw UsageError("Calibrate: summary is null");
  if (const std::string why = options.Validate(job_problem); !why.empty()) throw UsageError("calibration: " + why);
  const auto start = std::chrono::steady_clock::now();
  *summary = Summary{};
  summary->model = job_problem.model->Describe();
  for (const auto& p : job_problem.parameters) summary->names.push_back(p.name);
  std::vector<double> x0;
  for (const auto& p : job_problem.parameters) x0.push_back(p.start);
  // The model's sampling error (its window's, its packings' spread), taken at the start point and
  // held for every θ (HoldModelVarianceAt).
  Problem problem = job_problem;
  if (job_problem.model->HasSamplingError()) {
    const std::string failed = HoldModelVarianceAt(&problem, x0, options.threads, options.failure_penalty);
    if (failed.empty()) {
      // The held variance weighs every logged objective: a log is reused only with the same one.
      Fnv1a held;
      for (const ConditionData& d : problem.data) held.Add(d.model_gain_variance);
      const char* part = "model's sampling error held in the covariance";
      problem.fingerprint_parts[part] = held.value();
      Fnv1a all;
      all.Add(static_cast<std::int64_t>(problem.fingerprint));
      all.Add(part);
      all.Add(static_cast<std::int64_t>(held.value()));
      problem.fingerprint = all.value();
    } else {
      summary->warnings.push_back("the start point failed (" + failed +
                                  "); the model's sampling error is not in the covariance");
    }
  }
  Evaluator evaluator(options, problem, summary);
  const std::size_t n = problem.parameters.size();
  const int jacobian_reserve = options.uncertainty ? static_cast<int>(2 * n + 1) : 0;

  // 1. Screen: the start point plus a seeded Halton design, evaluated in parallel.
  std::vector<std::vector<double>> points;
  points.push_back(x0);
  if (n > 0) {
    for (const auto& u : HaltonDesign(std::max(0, options.screen_points - 1), static_cast<int>(n), options.seed)) {
      points.push_back(ToX(problem, u));
    }
  }
  if (static_cast<int>(points.size()) > options.max_evaluations) points.resize(options.max_evaluations);
  Progress progress("calibration [evaluations]", options.max_evaluations, 10.0, Progress::End::kAtMost);
  auto screen = evaluator.GetBatch(points, "screen");
  progress.Update(evaluator.visited(), "screen done");

  std::vector<SearchResult> searches;
  const int remaining = options.max_evaluations - static_cast<int>(points.size()) - jacobian_reserve;
  if (n > 0 && remaining > 0 && !evaluator.stopped()) {
    // Best distinct successful screen points, ties broken by design order (deterministic).
    std::vector<int> order;
    for (int i = 0; i < static_cast<int>(screen.size()); ++i) {
      if (screen[i] && screen[i]->record.ok) order.push_back(i);
    }
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return screen[a]->record.objective < screen[b]->record.objective;
    });
    if (IsLocal(options.algorithm)) {
      const int starts = std::max(1, std::min<int>(options.local_starts, static_cast<int>(order.size())));
      if (order.empty()) {
        summary->warnings.push_back("every screen point failed; local searches start from the start values");
        order.push_back(0);
      }
      const int per_start = remaining / starts;
      searches.resize(starts);
      const bool parallel = IsDeterministicLocal(options.algorithm) && options.runner == nullptr;
      const int outer = parallel ? std::max(1, std::min(options.threads, starts)) : 1;
      const int inner = std::max(1, options.threads / outer);
      std::vector<std::string> errors(starts);
#pragma omp parallel for schedule(dynamic, 1) num_threads(outer) if (outer > 1)
      for (int s = 0; s < starts; ++s) {
        try {
          searches[s] = RunNlopt(LocalAlgorithm(options.algorithm), options.local_algorithm, options, problem,
                                 evaluator, points[order[s]], per_start, "local" + std::to_string(s), inner);
        } catch (const std::exception& e) {
          errors[s] = e.what();
        }
      }
      for (const auto& e : errors) {
        if (!e.empty()) throw RuntimeFailure("calibration: " + e);
      }
    } else {
      // Global algorithms run once over the remaining budget (NLopt's own sampling); their
      // stochastic ones are seeded for reproducibility.
      nlopt::srand(options.seed);
      const nlopt::algorithm algorithm = options.algorithm == "DIRECT-L" ? nlopt::GN_DIRECT_L
                                         : options.algorithm == "CRS2"   ? nlopt::GN_CRS2_LM
                                                                         : nlopt::G_MLSL_LDS;
      const std::vector<double> from = order.empty() ? x0 : points[order[0]];
      searches.push_back(RunNlopt(algorithm, options.local_algorithm, options, problem, evaluator, from, remaining,
                                  "global", options.threads));
    }
  }
  progress.Update(evaluator.visited(), "searches done");

  // Best over every evaluation of this job (earlier runs included: same objective); of equal
  // objectives the first in All()'s order, the smallest x, whichever thread stored it first.
  std::shared_ptr<const Entry> best;
  for (const auto& e : evaluator.All()) {
    if (e->record.ok && (!best || e->record.objective < best->record.objective)) best = e;
  }
  if (!best) {
    summary->status = evaluator.stopped() ? "interrupted" : "failed";
    summary->warnings.push_back("no successful evaluation");
  } else {
    summary->best_x = best->record.x;
    summary->objective = best->record.objective;
    summary->lambda = best->record.lambda;
    if (!evaluator.stopped() && options.uncertainty && n + 1 > 0) {
      ComputeUncertainty(options, problem, evaluator, best->record.x, best->record.lambda, best->record.objective,
                         summary, options.threads);
    }
    // The best fit itself (model curves and residuals) for the report.
    std::vector<ConditionResponse> responses = best->responses;
    if (responses.size() != problem.data.size()) {
      responses = EvaluateEntry(problem, best->record.x, options.threads, options.failure_penalty).responses;
    }
    if (responses.size() == problem.data.size()) {
      summary->best_fit = ProjectLambda(problem.data, responses, problem.lambda, problem.observable_weight,
                                 problem.curves_inform_mechanics);
    }
    bool converged = false;
    for (const auto& s : searches) converged = converged || s.converged;
    summary->status = evaluator.stopped() ? "interrupted" : (converged ? "converged" : "budget");
  }
  // λ·P is all temperature data see (calibration notes §2 item 2).
  bool observables = false;
  for (const auto& d : problem.data) observables = observables || !d.observables.empty();
  if (!observables && n > 0 && problem.lambda.mode != LambdaMode::kFixed) {
    summary->warnings.push_back(
        "lambda and the dissipated power appear only as a product in temperature data: with no flow "
        "observables the mechanical parameters are constrained only through that product (and the curve "
        "shape); add flow observables (e.g. dynamic_angle_deg) or fix lambda");
  }
  for (std::size_t i = 0; best && i < n; ++i) {
    const auto& par = problem.parameters[i];
    const double span = par.upper - par.lower;
    if (best->record.x[i] <= par.lower + 1e-6 * span || best->record.x[i] >= par.upper - 1e-6 * span) {
      summary->warnings.push_back("parameter " + par.name + " ends at a bound: widen the bounds");
    }
  }
  for (const auto& e : evaluator.All()) summary->history.push_back(e->record);
  summary->evaluations = static_cast<int>(summary->history.size());
  summary->new_evaluations = evaluator.new_evaluations();
  summary->wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  progress.Finish(summary->status);
}

}  // namespace drumlab::calibration
