// The calibration driver: a parallel quasi-random screen, then NLopt local searches from the best
// screen points (NLopt evaluates one point at a time; calibration notes §5.2), all through a
// durable evaluation log that doubles as a cache, so a killed job resumes without losing or
// repeating an evaluation.
#include "drumlab/calibration/calibrate.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>

#include <Eigen/Dense>
#include <nlopt.hpp>
#include <spdlog/spdlog.h>

#include "drumlab/calibration/residual.h"
#include "drumlab/core/config.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/progress.h"
#include "drumlab/core/run_info.h"
#include "drumlab/h5/h5.h"
#include "hash.h"
#include "internal.h"

namespace drumlab::calibration {

namespace {

constexpr const char* kLogVersion = "drumlab-calibration-log-1";

// Correlation matrix of an n×n covariance given as cov(i, j); 1 on the diagonal of a zero variance.
template <class Covariance>
std::vector<std::vector<double>> CorrelationOf(std::size_t n, const Covariance& cov) {
  std::vector<std::vector<double>> r(n, std::vector<double>(n, 0.0));
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const double d = std::sqrt(std::max(0.0, cov(i, i)) * std::max(0.0, cov(j, j)));
      r[i][j] = d > 0.0 ? cov(i, j) / d : (i == j ? 1.0 : 0.0);
    }
  }
  return r;
}

nlohmann::json ResponseToJson(const ConditionResponse& r) {
  nlohmann::json j;
  j["offset_K"] = r.offset_K;
  j["unit_K"] = r.unit_K;
  if (std::isfinite(r.dissipated_power_W)) j["power_W"] = r.dissipated_power_W;
  if (std::isfinite(r.drive_power_W)) j["drive_power_W"] = r.drive_power_W;
  if (std::isfinite(r.heat_capacity_J_K)) j["heat_capacity_J_K"] = r.heat_capacity_J_K;
  if (!r.observables.empty()) j["observables"] = r.observables;
  if (!r.observable_std.empty()) j["observable_std"] = r.observable_std;
  if (r.packings > 1) {
    j["packings"] = r.packings;
    j["model_gain_variance"] = r.model_gain_variance;
  }
  return j;
}

ConditionResponse ResponseFromJson(const nlohmann::json& j, const Condition& c) {
  ConditionResponse r;
  r.time_s = c.time_s;
  r.offset_K = j.at("offset_K").get<std::vector<double>>();
  r.unit_K = j.at("unit_K").get<std::vector<double>>();
  if (j.contains("power_W")) r.dissipated_power_W = j["power_W"].get<double>();
  if (j.contains("drive_power_W")) r.drive_power_W = j["drive_power_W"].get<double>();
  if (j.contains("heat_capacity_J_K")) r.heat_capacity_J_K = j["heat_capacity_J_K"].get<double>();
  if (j.contains("observables")) r.observables = j["observables"].get<std::map<std::string, double>>();
  if (j.contains("observable_std")) r.observable_std = j["observable_std"].get<std::map<std::string, double>>();
  if (j.contains("packings")) r.packings = j["packings"].get<int>();
  if (j.contains("model_gain_variance")) r.model_gain_variance = j["model_gain_variance"].get<double>();
  return r;
}

// A record together with the model responses it came from (needed for the Jacobian).
struct Entry {
  EvaluationRecord record;
  std::vector<ConditionResponse> responses;
};

Entry EvaluateEntry(const Problem& problem, const std::vector<double>& x, int threads, double penalty) {
  auto [record, responses] = EvaluatePointWithResponses(problem, x, threads, penalty);
  return Entry{std::move(record), std::move(responses)};
}

// Durable cache of evaluations keyed by the parameter hash (hits confirmed on the exact x).
class Evaluator {
 public:
  Evaluator(const Options& options, const Problem& problem, Summary* summary)
      : options_(options), problem_(problem), summary_(summary) {
    if (!options.log_path.empty()) Open();
  }

  // The entry for x, from the cache or evaluated now. Thread-safe. Returns nullptr when the job
  // has been stopped (budget for new evaluations reached).
  std::shared_ptr<const Entry> Get(const std::vector<double>& x, const std::string& phase, int threads) {
    const std::uint64_t hash = problem_.Theta(x).Hash();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      visited_.insert(hash);
      if (auto hit = Find(hash, x)) {
        ++summary_->cached_evaluations;
        return hit;
      }
      if (stopped_) return nullptr;
      if (options_.stop_after_new_evaluations > 0 && reserved_ >= options_.stop_after_new_evaluations) {
        stopped_ = true;
        return nullptr;
      }
      ++reserved_;
    }
    Entry entry;
    if (options_.runner != nullptr) {
      std::vector<std::vector<ConditionResponse>> rs;
      auto records = options_.runner->Run(problem_, {x}, options_.failure_penalty, &rs);
      entry.record = records.at(0);
      if (!rs.empty()) entry.responses = std::move(rs[0]);
    } else {
      entry = EvaluateEntry(problem_, x, threads, options_.failure_penalty);
    }
    entry.record.phase = phase;
    return Store(std::move(entry));
  }

  // Many points at once: cache hits answered, the rest evaluated in parallel.
  std::vector<std::shared_ptr<const Entry>> GetBatch(const std::vector<std::vector<double>>& points,
                                                     const std::string& phase) {
    std::vector<std::shared_ptr<const Entry>> out(points.size());
    std::vector<int> todo;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (std::size_t i = 0; i < points.size(); ++i) {
        const std::uint64_t hash = problem_.Theta(points[i]).Hash();
        visited_.insert(hash);
        if (auto hit = Find(hash, points[i])) {
          ++summary_->cached_evaluations;
          out[i] = hit;
          continue;
        }
        bool duplicate = false;  // the same point twice in one batch is evaluated once
        for (int j : todo) duplicate = duplicate || points[j] == points[i];
        if (duplicate) continue;
        if (stopped_ || (options_.stop_after_new_evaluations > 0 &&
                         reserved_ >= options_.stop_after_new_evaluations)) {
          stopped_ = true;
          continue;
        }
        ++reserved_;
        todo.push_back(static_cast<int>(i));
      }
    }
    if (options_.runner != nullptr && !todo.empty()) {
      std::vector<std::vector<double>> xs;
      for (int i : todo) xs.push_back(points[i]);
      std::vector<std::vector<ConditionResponse>> rs;
      std::vector<EvaluationRecord> records = options_.runner->Run(problem_, xs, options_.failure_penalty, &rs);
      for (std::size_t k = 0; k < todo.size(); ++k) {
        Entry e{records[k], k < rs.size() ? rs[k] : std::vector<ConditionResponse>{}};
        e.record.phase = phase;
        out[todo[k]] = Store(std::move(e));
      }
    } else if (!todo.empty()) {
      const int n = static_cast<int>(todo.size());
      const int outer = std::max(1, std::min(options_.threads, n));
      const int inner = std::max(1, options_.threads / outer);
#pragma omp parallel for schedule(dynamic, 1) num_threads(outer) if (outer > 1)
      for (int k = 0; k < n; ++k) {
        // EvaluateEntry catches every simulation failure; Store only appends to the log, whose
        // failure (disk full) must not escape the parallel region either.
        try {
          Entry e = EvaluateEntry(problem_, points[todo[k]], inner, options_.failure_penalty);
          e.record.phase = phase;
          out[todo[k]] = Store(std::move(e));
        } catch (const std::exception& ex) {
          std::lock_guard<std::mutex> lock(mutex_);
          if (log_error_.empty()) log_error_ = ex.what();
        }
      }
      if (!log_error_.empty()) throw RuntimeFailure(log_error_);
    }
    // Duplicates inside the batch.
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (out[i]) continue;
      std::lock_guard<std::mutex> lock(mutex_);
      out[i] = Find(problem_.Theta(points[i]).Hash(), points[i]);
    }
    return out;
  }

  bool stopped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stopped_;
  }
  int visited() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return static_cast<int>(visited_.size());
  }
  std::vector<std::shared_ptr<const Entry>> All() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return order_;
  }
  int new_evaluations() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return new_;
  }

 private:
  void Open() {
    const auto& path = options_.log_path;
    if (std::filesystem::exists(path)) {
      std::ifstream in(path, std::ios::binary);
      std::string line;
      int line_no = 0;
      bool header = false;
      bool ends_with_newline = true;
      while (std::getline(in, line)) {
        ++line_no;
        ends_with_newline = !in.eof();
        if (line.empty()) continue;
        nlohmann::json j;
        try {
          j = nlohmann::json::parse(line);
        } catch (const std::exception&) {
          // A record torn by a kill while it was written: that evaluation did not complete.
          spdlog::warn("{}:{}: ignoring a torn record (the job was killed while writing it)", path.string(),
                       line_no);
          continue;
        }
        if (j.value("type", std::string()) == "header") {
          header = true;
          if (j.value("fingerprint", std::uint64_t{0}) != problem_.fingerprint) {
            std::string differs;
            if (j.contains("fingerprint_parts") && j["fingerprint_parts"].is_object()) {
              for (const auto& [name, value] : problem_.fingerprint_parts) {
                const auto it = j["fingerprint_parts"].find(name);
                if (it == j["fingerprint_parts"].end() || !it->is_number_unsigned() ||
                    it->get<std::uint64_t>() != value)
                  differs += (differs.empty() ? "" : "; ") + name;
              }
            }
            if (differs.empty()) differs = "its data, parameters, targets, drum config, mode or effects";
            throw UsageError(path.string() + ": this evaluation log belongs to another job (differs: " + differs +
                             "); its evaluations are not reused: use another --out directory");
          }
          continue;
        }
        try {
          Entry e;
          e.record = EvaluationRecord::FromJson(j);
          if (e.record.x.size() != problem_.parameters.size()) {
            throw InputError("expected " + std::to_string(problem_.parameters.size()) + " parameters");
          }
          if (j.contains("responses")) {
            const auto& rs = j["responses"];
            for (std::size_t c = 0; c < problem_.data.size() && c < rs.size(); ++c) {
              e.responses.push_back(ResponseFromJson(rs[c], problem_.data[c].condition));
            }
          }
          auto p = std::make_shared<const Entry>(std::move(e));
          cache_.emplace(p->record.hash, p);
          order_.push_back(p);
          sequence_ = std::max(sequence_, p->record.sequence + 1);
        } catch (const std::exception& ex) {
          throw InputError(path.string() + ":" + std::to_string(line_no) + ": not an evaluation record (" +
                           ex.what() + ")");
        }
      }
      if (!header && !order_.empty()) throw InputError(path.string() + ": evaluation log has no header line");
      log_ = std::make_unique<AppendOnlyLog>(path);
      if (!ends_with_newline) log_->Append("");  // terminate a torn last line
      if (!header) WriteHeader();
      summary_->evaluations = static_cast<int>(order_.size());
      if (!order_.empty()) {
        spdlog::info("resuming: {} evaluations read from {}", order_.size(), path.string());
      }
    } else {
      std::filesystem::create_directories(path.parent_path().empty() ? "." : path.parent_path());
      log_ = std::make_unique<AppendOnlyLog>(path);
      WriteHeader();
    }
  }

  void WriteHeader() {
    nlohmann::json h;
    h["type"] = "header";
    h["version"] = kLogVersion;
    h["fingerprint"] = problem_.fingerprint;
    h["fingerprint_parts"] = problem_.fingerprint_parts;
    std::vector<std::string> names;
    for (const auto& p : problem_.parameters) names.push_back(p.name);
    h["parameters"] = names;
    h["conditions"] = problem_.ConditionNames();
    h["created_utc"] = UtcTimestamp();
    log_->Append(h.dump());
  }

  std::shared_ptr<const Entry> Find(std::uint64_t hash, const std::vector<double>& x) const {
    auto [lo, hi] = cache_.equal_range(hash);
    for (auto it = lo; it != hi; ++it) {
      if (it->second->record.x == x) return it->second;
    }
    return nullptr;
  }

  std::shared_ptr<const Entry> Store(Entry entry) {
    std::lock_guard<std::mutex> lock(mutex_);
    entry.record.sequence = sequence_++;
    if (log_) {
      nlohmann::json j = entry.record.ToJson();
      j["type"] = "evaluation";
      if (!entry.responses.empty()) {
        nlohmann::json rs = nlohmann::json::array();
        for (const auto& r : entry.responses) rs.push_back(ResponseToJson(r));
        j["responses"] = rs;
      }
      log_->Append(j.dump());
    }
    if (!entry.record.ok) {
      ++summary_->failed_evaluations;
      spdlog::warn("evaluation {} failed and is penalised: {}", entry.record.sequence, entry.record.error);
    }
    auto p = std::make_shared<const Entry>(std::move(entry));
    cache_.emplace(p->record.hash, p);
    order_.push_back(p);
    ++new_;
    return p;
  }

  const Options& options_;
  const Problem& problem_;
  Summary* summary_;
  mutable std::mutex mutex_;
  std::multimap<std::uint64_t, std::shared_ptr<const Entry>> cache_;
  std::vector<std::shared_ptr<const Entry>> order_;
  std::set<std::uint64_t> visited_;
  std::unique_ptr<AppendOnlyLog> log_;
  std::int64_t sequence_ = 0;
  int reserved_ = 0;
  int new_ = 0;
  bool stopped_ = false;
  std::string log_error_;
};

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

// Weighted residual vector r = (y - model)/σ (and the observables), and its Jacobian in
// (θ, λ), from responses at θ and at θ ± h (calibration notes §5.2, §8 item 7); then the profile
// from every evaluation (ProfileFromEvaluations). The larger σ of the two is reported.
void ComputeUncertainty(const Options& options, const Problem& problem, Evaluator& evaluator,
                        const std::vector<double>& x, const std::vector<double>& lambda, double objective,
                        Summary* summary, int threads) {
  const std::size_t p = problem.parameters.size();
  const std::size_t nc = problem.data.size();
  std::vector<std::string> names;
  for (const auto& par : problem.parameters) names.push_back(par.name);
  const bool shared = problem.lambda.mode == LambdaMode::kShared;
  const bool fixed = problem.lambda.mode == LambdaMode::kFixed;
  const std::size_t nl = fixed ? 0 : (shared ? 1 : nc);
  if (p + nl == 0) return;  // nothing fitted (fixed λ, no parameter): no uncertainty to give
  if (!fixed) {
    if (shared) names.push_back("lambda");
    for (std::size_t c = 0; !shared && c < nc; ++c) names.push_back("lambda_" + problem.data[c].condition.name);
  }
  // Residual vector at x with λ given (not re-projected: the joint Jacobian).
  auto residuals = [&](const std::vector<ConditionResponse>& rs) {
    std::vector<double> r;
    for (std::size_t c = 0; c < nc; ++c) {
      const auto& d = problem.data[c];
      for (double z : Whiten(d, RiseResidual(d, rs[c], lambda[c]))) r.push_back(z);
      for (const Observable& o : d.observables) {
        r.push_back(std::sqrt(problem.observable_weight) * ObservableResidual(o, rs[c], d.condition.name));
      }
    }
    return r;
  };
  auto responses_at = [&](const std::vector<double>& xx) -> std::vector<ConditionResponse> {
    auto e = evaluator.Get(xx, "jacobian", threads);
    if (!e || !e->record.ok) return {};
    if (e->responses.size() == nc) return e->responses;
    // Records without stored responses (MPI farm): ask the model directly (its mechanics cache
    // makes this cheap for points it has seen).
    return EvaluateEntry(problem, xx, threads, options.failure_penalty).responses;
  };
  const auto base = responses_at(x);
  if (base.empty()) {
    summary->warnings.push_back("uncertainty: the best point could not be re-evaluated");
    return;
  }
  const std::vector<double> r0 = residuals(base);
  const std::size_t m = r0.size();
  Eigen::MatrixXd jac(m, p + nl);
  for (std::size_t i = 0; i < p; ++i) {
    const auto& par = problem.parameters[i];
    const double h = options.uncertainty_step * (par.upper - par.lower);
    std::vector<double> xp = x, xm = x;
    xp[i] = std::min(par.upper, x[i] + h);
    xm[i] = std::max(par.lower, x[i] - h);
    const auto rp_resp = responses_at(xp);
    const auto rm_resp = responses_at(xm);
    if (rp_resp.empty() || rm_resp.empty()) {
      summary->warnings.push_back("uncertainty: a finite-difference point for " + par.name + " failed");
      return;
    }
    const auto rp = residuals(rp_resp);
    const auto rm = residuals(rm_resp);
    for (std::size_t k = 0; k < m; ++k) jac(k, i) = (rp[k] - rm[k]) / (xp[i] - xm[i]);
  }
  // λ columns are analytic: ∂r/∂λ_c = -u/σ on condition c, 0 on the observables. Without
  // `with_model`, σ leaves out the model's held sampling error (the measurement's part alone).
  auto lambda_columns = [&](bool with_model) {
    Eigen::MatrixXd cols = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(nl));
    std::size_t row = 0;
    for (std::size_t c = 0; c < nc; ++c) {
      ConditionData measurement_only;
      const ConditionData* d = &problem.data[c];
      if (!with_model) {
        measurement_only = *d;
        measurement_only.model_gain_variance = 0.0;
        d = &measurement_only;
      }
      const std::vector<double> wu = Whiten(*d, base[c].unit_K);
      for (std::size_t k = 0; k < d->rise_K.size(); ++k, ++row) {
        if (nl > 0) cols(static_cast<Eigen::Index>(row), static_cast<Eigen::Index>(shared ? 0 : c)) = -wu[k];
      }
      row += d->observables.size();
    }
    return cols;
  };
  jac.rightCols(static_cast<Eigen::Index>(nl)) = lambda_columns(true);
  const Eigen::MatrixXd jtj = jac.transpose() * jac;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(jtj, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd s = svd.singularValues();
  const std::size_t q = p + nl;
  Eigen::VectorXd inv(q);
  bool rank_deficient = false;
  for (std::size_t i = 0; i < q; ++i) {
    if (s(i) > 1e-12 * s(0) && s(i) > 0.0) {
      inv(i) = 1.0 / s(i);
    } else {
      inv(i) = 0.0;
      rank_deficient = true;
    }
  }
  const Eigen::MatrixXd cov = svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
  double chi2 = 0.0;
  for (double v : r0) chi2 += v * v;
  const double dof = std::max(1.0, static_cast<double>(m) - static_cast<double>(q));
  const double scale = std::sqrt(std::max(1.0, chi2 / dof));
  ParameterUncertainty& u = summary->uncertainty;
  u.names = names;
  u.value.assign(x.begin(), x.end());
  if (!fixed) {
    if (shared) u.value.push_back(lambda[0]);
    for (std::size_t c = 0; !shared && c < nc; ++c) u.value.push_back(lambda[c]);
  }
  for (std::size_t i = 0; i < q; ++i) u.std_jacobian.push_back(std::sqrt(std::max(0.0, cov(i, i))));
  u.correlation = CorrelationOf(q, [&](std::size_t i, std::size_t j) { return cov(i, j); });
  // The profile from every evaluation so far (screen, searches, the Jacobian's points).
  std::vector<EvaluationRecord> records;
  for (const auto& e : evaluator.All()) records.push_back(e->record);
  const ProfileEstimate profile = ProfileFromEvaluations(problem.parameters, records, x, objective);
  u.profile_points = profile.points;
  u.profile_flat = profile.flat;
  u.std_profile = profile.std;
  u.profile_correlation =
      CorrelationOf(p, [&](std::size_t i, std::size_t j) { return profile.covariance[i][j]; });
  // λ by the delta method: its error with θ fixed (the analytic λ column) plus the spread of the
  // closed-form λ*(θ) over the profile's θ covariance (job-unit std, surface correlation). The
  // error with θ fixed holds the model window's sampling error, estimated two ways, the larger
  // taken: within the best point's windows (model_gain_variance in the covariance) and across the
  // evaluations' windows (λ*'s scatter about the surface).
  const Eigen::MatrixXd measurement_only = lambda_columns(false);
  for (std::size_t l = 0; l < nl; ++l) {
    const double with_model = 1.0 / std::max(1e-300, jac.col(p + l).squaredNorm());
    const double measurement = 1.0 / std::max(1e-300, measurement_only.col(l).squaredNorm());
    const std::size_t c = shared ? 0 : l;
    const double scatter = c < profile.lambda_scatter.size() ? profile.lambda_scatter[c] : 0.0;
    const double window = std::max(with_model - measurement, scatter * scatter);
    u.lambda_window_std.push_back(std::sqrt(std::max(0.0, window)));
    u.lambda_scatter.push_back(scatter);
    const double conditional = measurement + std::max(0.0, window);
    double spread = 0.0;
    if (c < profile.lambda_gradient.size()) {
      const auto& g = profile.lambda_gradient[c];
      for (std::size_t i = 0; i < p; ++i) {
        for (std::size_t j = 0; j < p; ++j) {
          spread += g[i] * g[j] * profile.std[i] * profile.std[j] * u.profile_correlation[i][j];
        }
      }
    }
    u.std_profile.push_back(std::sqrt(conditional + std::max(0.0, spread)));
  }
  for (std::size_t i = 0; i < q; ++i) {
    u.std.push_back(std::max(u.std_jacobian[i], u.std_profile[i]));
    u.std_scaled.push_back(u.std.back() * scale);
  }
  u.valid = !rank_deficient && !profile.flat;
  // Identifiability (calibration notes §2 item 2).
  if (rank_deficient) {
    Eigen::VectorXd v = svd.matrixV().col(q - 1);
    std::ostringstream combo;
    combo.precision(3);
    for (std::size_t i = 0; i < q; ++i) {
      if (std::abs(v(i)) > 0.1) combo << (combo.tellp() > 0 ? " " : "") << std::showpos << v(i) << "*" << names[i];
    }
    summary->warnings.push_back("not identifiable: the data do not constrain the combination " + combo.str() +
                                " (singular Jacobian)");
  }
  if (profile.flat) {
    std::ostringstream combo;
    combo.precision(3);
    for (std::size_t i = 0; i < p && i < profile.flat_direction.size(); ++i) {
      if (std::abs(profile.flat_direction[i]) > 0.1) {
        combo << (combo.tellp() > 0 ? " " : "") << std::showpos << profile.flat_direction[i] << "*" << names[i];
      }
    }
    summary->warnings.push_back("not identifiable: the objective's profile is flat along " +
                                (combo.tellp() > 0 ? combo.str() : std::string("every direction")) +
                                " (range-normalised; response surface of " + std::to_string(profile.points) +
                                " evaluations)");
  }
  for (std::size_t i = 0; i < p; ++i) {
    const auto& par = problem.parameters[i];
    if (u.std[i] > 0.5 * (par.upper - par.lower) || (rank_deficient && u.std_jacobian[i] == 0.0)) {
      summary->warnings.push_back("parameter " + par.name + " is not identifiable from the targets given (std " +
                                  std::to_string(u.std[i]) + " vs range " +
                                  std::to_string(par.upper - par.lower) + ")");
    }
  }
  // Correlations: the response surface's for the mechanical parameters when it has one (the
  // Jacobian's follows the local noise), the Jacobian's for λ.
  for (std::size_t i = 0; i < q; ++i) {
    for (std::size_t j = i + 1; j < q; ++j) {
      const double r = (j < p && profile.points > 0) ? u.profile_correlation[i][j] : u.correlation[i][j];
      if (std::abs(r) > 0.95) {
        std::ostringstream w;
        w.precision(3);
        w << names[i] << " and " << names[j] << " are strongly correlated (r = " << r
          << "): the data determine a combination of them, not each";
        summary->warnings.push_back(w.str());
      }
    }
  }
}

// The design of a quadratic in v = (x − best)/range/spread at `points`: per row 1, v_i and
// v_i v_j (i ≤ j); `pairs` receives the (i, j) of each quadratic column.
Eigen::MatrixXd QuadraticDesign(const std::vector<const EvaluationRecord*>& points, const std::vector<double>& best_x,
                                const std::vector<double>& range, const std::vector<double>& spread,
                                std::vector<std::pair<std::size_t, std::size_t>>* pairs = nullptr) {
  const std::size_t p = best_x.size(), m = points.size();
  Eigen::MatrixXd design(m, 1 + p + p * (p + 1) / 2);
  for (std::size_t k = 0; k < m; ++k) {
    std::size_t col = 0;
    design(k, col++) = 1.0;
    for (std::size_t i = 0; i < p; ++i, ++col) design(k, col) = (points[k]->x[i] - best_x[i]) / range[i] / spread[i];
    for (std::size_t i = 0; i < p; ++i) {
      for (std::size_t j = i; j < p; ++j, ++col) {
        design(k, col) = design(k, 1 + i) * design(k, 1 + j);
        if (k == 0 && pairs != nullptr) pairs->emplace_back(i, j);
      }
    }
  }
  return design;
}

// A quadratic response surface f ≈ c + gᵀv + Σ_{i≤j} q_ij v_i v_j in v = (x − best)/range,
// fitted to `points`, and the profile covariance it implies (see ProfileEstimate).
struct Surface {
  bool fitted = false;  // the points span a quadratic
  bool flat = false;
  Eigen::MatrixXd cov_v;          // range-normalised
  Eigen::VectorXd minimum_offset; // surface minimum − best, range-normalised (0 when not convex)
  std::vector<double> flat_direction;
};

Surface FitSurface(const std::vector<FittedParameter>& parameters, const std::vector<const EvaluationRecord*>& points,
                   const std::vector<double>& best_x) {
  const std::size_t p = parameters.size(), m = points.size();
  const std::size_t coefficients = 1 + p + p * (p + 1) / 2;
  Surface out;
  if (m < coefficients + 2) return out;
  // Columns scaled by the points' spread w for the conditioning of the fit (a converged search
  // clusters them tightly).
  std::vector<double> range(p), spread(p, 0.0);
  for (std::size_t i = 0; i < p; ++i) {
    range[i] = parameters[i].upper - parameters[i].lower;
    for (const EvaluationRecord* r : points) spread[i] = std::max(spread[i], std::abs(r->x[i] - best_x[i]) / range[i]);
    if (!(spread[i] > 0.0)) return out;  // no evaluation off the best point along this parameter
  }
  std::vector<std::pair<std::size_t, std::size_t>> quadratic;  // q coefficients -> (i, j)
  const Eigen::MatrixXd design = QuadraticDesign(points, best_x, range, spread, &quadratic);
  Eigen::VectorXd f(m), column_scale(coefficients);
  column_scale(0) = 1.0;
  for (std::size_t i = 0; i < p; ++i) column_scale(1 + i) = spread[i];
  for (std::size_t c = 0; c < quadratic.size(); ++c) {
    column_scale(1 + p + c) = spread[quadratic[c].first] * spread[quadratic[c].second];
  }
  for (std::size_t k = 0; k < m; ++k) f(k) = points[k]->objective;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(design, Eigen::ComputeThinU | Eigen::ComputeThinV);
  svd.setThreshold(1e-8);
  if (svd.rank() < static_cast<Eigen::Index>(coefficients)) return out;  // e.g. all points on one line
  out.fitted = true;
  const Eigen::VectorXd beta_scaled = svd.solve(f);
  const Eigen::VectorXd beta = (beta_scaled.array() / column_scale.array()).matrix();
  const double s2 = (f - design * beta_scaled).squaredNorm() / static_cast<double>(m - coefficients);
  const Eigen::MatrixXd beta_cov = s2 * column_scale.cwiseInverse().asDiagonal() *
                                   (design.transpose() * design).inverse() * column_scale.cwiseInverse().asDiagonal();
  Eigen::VectorXd g(p);
  Eigen::MatrixXd hessian(p, p);
  for (std::size_t i = 0; i < p; ++i) g(i) = beta(1 + i);
  for (std::size_t c = 0; c < quadratic.size(); ++c) {
    const auto [i, j] = quadratic[c];
    hessian(i, j) = hessian(j, i) = (i == j ? 2.0 : 1.0) * beta(1 + p + c);
  }
  const double box_variance = 1.0 / 12.0;  // a uniform spread over the whole range
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(hessian);
  out.cov_v = Eigen::MatrixXd::Zero(p, p);
  out.minimum_offset = Eigen::VectorXd::Zero(p);
  bool convex = true;
  for (std::size_t k = 0; k < p; ++k) {
    const Eigen::VectorXd v = eig.eigenvectors().col(k);
    // vᵀHv = Σ_{i≤j} a_ij q_ij with a_ii = 2 v_i², a_ij = 2 v_i v_j: its regression variance.
    Eigen::VectorXd a = Eigen::VectorXd::Zero(coefficients);
    for (std::size_t c = 0; c < quadratic.size(); ++c) {
      a(1 + p + c) = 2.0 * v(quadratic[c].first) * v(quadratic[c].second);
    }
    const double curvature = eig.eigenvalues()(k) - std::sqrt(std::max(0.0, a.dot(beta_cov * a)));
    convex = convex && eig.eigenvalues()(k) > 0.0;
    double variance = curvature > 0.0 ? 2.0 / curvature : box_variance;
    if (variance >= box_variance) {
      variance = box_variance;
      if (!out.flat) out.flat_direction.assign(v.data(), v.data() + p);
      out.flat = true;
    }
    out.cov_v += variance * v * v.transpose();
  }
  // The best evaluation is the surface's minimum plus noise: that offset is uncertainty too.
  if (convex) {
    out.minimum_offset = -eig.eigenvectors() * eig.eigenvalues().cwiseInverse().asDiagonal() *
                         eig.eigenvectors().transpose() * g;
  }
  return out;
}

}  // namespace

ProfileEstimate ProfileFromEvaluations(const std::vector<FittedParameter>& parameters,
                                       const std::vector<EvaluationRecord>& evaluations,
                                       const std::vector<double>& best_x, double best_objective) {
  const std::size_t p = parameters.size();
  ProfileEstimate out;
  out.std.assign(p, 0.0);
  out.likelihood_ratio_half_width.assign(p, 0.0);
  out.covariance.assign(p, std::vector<double>(p, 0.0));
  if (p == 0 || best_x.size() != p) return out;
  std::vector<const EvaluationRecord*> points;
  for (const EvaluationRecord& r : evaluations) {
    if (!r.ok || !std::isfinite(r.objective) || r.x.size() != p) continue;
    bool seen = false;
    for (const EvaluationRecord* q : points) seen = seen || q->x == r.x;
    if (!seen) points.push_back(&r);
  }
  for (const EvaluationRecord* r : points) {
    if (r->objective > best_objective + 1.0) continue;
    for (std::size_t i = 0; i < p; ++i) {
      out.likelihood_ratio_half_width[i] = std::max(out.likelihood_ratio_half_width[i], std::abs(r->x[i] - best_x[i]));
    }
  }
  out.std = out.likelihood_ratio_half_width;
  // The surface is fitted where a quadratic is asked to hold, within Δχ² = 25 of the best (5σ of
  // one parameter); when the noise of the evaluations there hides a curvature, over a wider
  // region (a quadratic that fits worse there has a larger residual, so it claims no more).
  Surface surface;
  std::vector<const EvaluationRecord*> near;
  for (const double region : {25.0, 100.0, 400.0, std::numeric_limits<double>::infinity()}) {
    std::vector<const EvaluationRecord*> in;
    for (const EvaluationRecord* r : points) {
      if (r->objective <= best_objective + region) in.push_back(r);
    }
    Surface trial = FitSurface(parameters, in, best_x);
    if (!trial.fitted) continue;
    surface = std::move(trial);
    near = std::move(in);
    if (!surface.flat) break;
  }
  if (!surface.fitted) return out;
  out.points = static_cast<int>(near.size());
  out.flat = surface.flat;
  out.flat_direction = surface.flat_direction;
  for (std::size_t i = 0; i < p; ++i) {
    const double range = parameters[i].upper - parameters[i].lower;
    // The offset is bounded by the box (the surface's minimum may lie outside it).
    const double offset = std::clamp(surface.minimum_offset(i), (parameters[i].lower - best_x[i]) / range,
                                     (parameters[i].upper - best_x[i]) / range);
    for (std::size_t j = 0; j < p; ++j) {
      out.covariance[i][j] = surface.cov_v(i, j) * range * (parameters[j].upper - parameters[j].lower);
    }
    out.std[i] = std::max(out.std[i], range * std::sqrt(surface.cov_v(i, i) + offset * offset));
  }
  // dλ/dx over the same points (linear least squares), for the delta method on λ.
  const std::size_t m = near.size();
  Eigen::MatrixXd linear(m, p + 1);
  for (std::size_t k = 0; k < m; ++k) {
    linear(k, 0) = 1.0;
    for (std::size_t i = 0; i < p; ++i) linear(k, 1 + i) = near[k]->x[i] - best_x[i];
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(linear, Eigen::ComputeThinU | Eigen::ComputeThinV);
  // And λ*(θ)'s scatter about a quadratic in θ over the same points: every evaluation runs its own
  // window, whose sampling error in the heat source λ* inherits 1 : 1, so the residual measures
  // that error across windows (0 with too few points for a quadratic).
  const std::size_t coefficients = 1 + p + p * (p + 1) / 2;
  std::vector<double> range(p);
  for (std::size_t i = 0; i < p; ++i) range[i] = parameters[i].upper - parameters[i].lower;
  const Eigen::MatrixXd quadratic = QuadraticDesign(near, best_x, range, std::vector<double>(p, 1.0));
  Eigen::JacobiSVD<Eigen::MatrixXd> qsvd(quadratic, Eigen::ComputeThinU | Eigen::ComputeThinV);
  qsvd.setThreshold(1e-8);
  const bool scatter = m >= coefficients + 2 && qsvd.rank() == static_cast<Eigen::Index>(coefficients);
  for (std::size_t c = 0; c < near[0]->lambda.size(); ++c) {
    Eigen::VectorXd y(m);
    for (std::size_t k = 0; k < m; ++k) y(k) = c < near[k]->lambda.size() ? near[k]->lambda[c] : 0.0;
    const Eigen::VectorXd b = svd.solve(y);
    out.lambda_gradient.emplace_back(b.data() + 1, b.data() + 1 + p);
    out.lambda_scatter.push_back(
        scatter ? std::sqrt((y - quadratic * qsvd.solve(y)).squaredNorm() / static_cast<double>(m - coefficients)) : 0.0);
  }
  return out;
}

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

Problem MakeProblem(const Job& job, ForwardModel* model, const solver::EffectsConfig& effects) {
  Problem p;
  p.data = job.data;
  p.parameters = job.parameters;
  p.lambda.mode = ParseLambdaMode(job.spec.lambda.mode);
  p.lambda.fixed_value = job.spec.lambda.value;
  p.lambda.lower = job.spec.lambda.lower;
  p.lambda.upper = job.spec.lambda.upper;
  p.observable_weight = job.spec.targets.observable_weight;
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
  // held for every θ: a covariance that moved with θ would reward parameters whose windows
  // scatter more.
  Problem problem = job_problem;
  if (job_problem.model->HasSamplingError()) {
    const Entry at_start = EvaluateEntry(job_problem, x0, options.threads, options.failure_penalty);
    if (at_start.record.ok) {
      HoldModelVariance(problem.data, at_start.responses);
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
      summary->warnings.push_back("the start point failed (" + at_start.record.error +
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

  // Best over every evaluation of this job (earlier runs included: same objective).
  std::shared_ptr<const Entry> best;
  for (const auto& e : evaluator.All()) {
    if (e->record.ok && (!best || e->record.objective < best->record.objective ||
                         (e->record.objective == best->record.objective && e->record.sequence < best->record.sequence))) {
      best = e;
    }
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
      summary->best_fit = ProjectLambda(problem.data, responses, problem.lambda, problem.observable_weight);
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

SummaryFile Summary::ToFile(const Problem& problem) const {
  SummaryFile f;
  f.status = status;
  for (std::size_t i = 0; i < names.size() && i < best_x.size(); ++i) f.best[names[i]] = best_x[i];
  f.objective = objective;
  f.evaluations = evaluations;
  f.new_evaluations = new_evaluations;
  f.cached_evaluations = cached_evaluations;
  f.failed_evaluations = failed_evaluations;
  f.wall_s = wall_s;
  f.model = model;
  for (std::size_t c = 0; c < problem.data.size() && c < lambda.size(); ++c) f.lambda[problem.data[c].condition.name] = lambda[c];
  f.lambda_mode = problem.lambda.mode == LambdaMode::kShared         ? "shared"
                  : problem.lambda.mode == LambdaMode::kPerCondition ? "per_condition"
                                                                     : "fixed";
  for (std::size_t c = 0; c < problem.data.size() && c < best_fit.chi2_per_condition.size(); ++c) {
    f.conditions[problem.data[c].condition.name] = {best_fit.chi2_per_condition[c], best_fit.rmse_per_condition[c],
                                                    static_cast<int>(problem.data[c].rise_K.size())};
  }
  f.chi2_temperature = best_fit.chi2_temperature;
  f.chi2_observables = best_fit.chi2_observables;
  const ParameterUncertainty& u = uncertainty;
  const std::size_t p = problem.parameters.size();
  for (std::size_t i = 0; i < u.names.size(); ++i) {
    const std::size_t l = i - std::min(i, p);
    const bool lambda_row = i >= p && l < u.lambda_window_std.size();
    f.uncertainty[u.names[i]] = {u.value[i],      u.std[i], u.std_scaled[i], u.std_jacobian[i], u.std_profile[i],
                                 lambda_row ? u.lambda_window_std[l] : 0.0, lambda_row ? u.lambda_scatter[l] : 0.0};
  }
  f.uncertainty_valid = u.valid;
  f.correlation = {u.names, u.correlation};
  f.profile = {u.profile_points, u.profile_flat, u.profile_correlation};
  f.warnings = warnings;
  f.metadata = CurrentRunInfo();
  return f;
}

std::vector<double> SummaryFile::BestX(const std::vector<FittedParameter>& parameters, const std::string& source) const {
  std::vector<double> x;
  for (const FittedParameter& p : parameters) {
    const auto it = best.find(p.name);
    if (it == best.end()) throw InputError(source + ": best: no " + p.name + " (the job fits it)");
    x.push_back(it->second);
  }
  return x;
}

void WriteResults(const std::filesystem::path& out_dir, const Problem& problem, const Summary& summary) {
  std::filesystem::create_directories(out_dir);
  h5::WriteAtomically(out_dir / "calibration.h5", [&](h5::File& f) {
    f.SetAttribute("status", summary.status);
    f.SetAttribute("model", summary.model);
    std::string names;
    for (const auto& n : summary.names) names += (names.empty() ? "" : ",") + n;
    f.SetAttribute("parameters", names);
    std::string conditions;
    for (const auto& c : problem.ConditionNames()) conditions += (conditions.empty() ? "" : ",") + c;
    f.SetAttribute("conditions", conditions);
    h5::Group best = f.CreateGroup("best");
    best.WriteDoubles("x", summary.best_x, {summary.best_x.size()});
    best.WriteDoubles("lambda", summary.lambda, {summary.lambda.size()});
    best.SetAttribute("objective", summary.objective);
    const std::size_t rows = summary.history.size();
    const std::size_t p = summary.names.size();
    const std::size_t nc = problem.data.size();
    std::vector<double> x(rows * p), obj(rows), lam(rows * nc, std::nan("")), wall(rows);
    std::vector<std::int64_t> ok(rows), seq(rows);
    for (std::size_t r = 0; r < rows; ++r) {
      const auto& h = summary.history[r];
      for (std::size_t i = 0; i < p && i < h.x.size(); ++i) x[r * p + i] = h.x[i];
      for (std::size_t c = 0; c < nc && c < h.lambda.size(); ++c) lam[r * nc + c] = h.lambda[c];
      obj[r] = h.objective;
      wall[r] = h.wall_s;
      ok[r] = h.ok ? 1 : 0;
      seq[r] = h.sequence;
    }
    h5::Group hist = f.CreateGroup("history");
    hist.WriteDoubles("x", x, {rows, p});
    hist.WriteDoubles("objective", obj, {rows});
    hist.WriteDoubles("lambda", lam, {rows, nc});
    hist.WriteDoubles("wall_time", wall, {rows}, "s");
    hist.WriteInts("ok", ok, {rows});
    hist.WriteInts("sequence", seq, {rows});
    if (!summary.uncertainty.names.empty()) {
      const std::size_t q = summary.uncertainty.names.size();
      h5::Group u = f.CreateGroup("uncertainty");
      std::string un;
      for (const auto& n : summary.uncertainty.names) un += (un.empty() ? "" : ",") + n;
      u.SetAttribute("names", un);
      u.WriteDoubles("value", summary.uncertainty.value, {q});
      u.WriteDoubles("std", summary.uncertainty.std, {q});
      u.WriteDoubles("std_scaled", summary.uncertainty.std_scaled, {q});
      u.WriteDoubles("std_jacobian", summary.uncertainty.std_jacobian, {q});
      u.WriteDoubles("std_profile", summary.uncertainty.std_profile, {q});
      std::vector<double> corr;
      for (const auto& row : summary.uncertainty.correlation) corr.insert(corr.end(), row.begin(), row.end());
      u.WriteDoubles("correlation", corr, {q, q});
    }
  });
  record::WriteJsonFile(out_dir / "summary.json", summary.ToFile(problem));
}

}  // namespace drumlab::calibration
