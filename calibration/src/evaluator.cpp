// The durable cache of evaluations (evaluator.h): answered from the evaluation log and appended
// to it, so a killed job resumes without losing or repeating an evaluation.
#include "evaluator.h"

#include <algorithm>
#include <exception>
#include <filesystem>
#include <utility>

#include <spdlog/spdlog.h>

#include "drumlab/calibration/evaluation_log.h"
#include "drumlab/core/errors.h"
#include "internal.h"

namespace drumlab::calibration {

Entry EvaluateEntry(const Problem& problem, const std::vector<double>& x, int threads, double penalty) {
  auto [record, responses] = EvaluatePointWithResponses(problem, x, threads, penalty);
  return Entry{std::move(record), std::move(responses)};
}

Evaluator::Evaluator(const Options& options, const Problem& problem, Summary* summary)
    : options_(options), problem_(problem), summary_(summary) {
  if (!options.log_path.empty()) Open();
}

std::shared_ptr<const Entry> Evaluator::Get(const std::vector<double>& x, const std::string& phase, int threads) {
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

std::vector<std::shared_ptr<const Entry>> Evaluator::GetBatch(const std::vector<std::vector<double>>& points,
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

void Evaluator::Open() {
  const auto& path = options_.log_path;
  if (!std::filesystem::exists(path)) {
    std::filesystem::create_directories(path.parent_path().empty() ? "." : path.parent_path());
    log_ = std::make_unique<AppendOnlyLog>(path);
    log_->Append(HeaderLine(problem_).dump());
    return;
  }
  const EvaluationLog log = ReadEvaluationLog(path);
  for (const int line : log.torn_lines) {
    // A record torn by a kill while it was written: that evaluation did not complete.
    spdlog::warn("{}:{}: ignoring a torn record (the job was killed while writing it)", path.string(), line);
  }
  if (log.header && log.header->fingerprint != problem_.fingerprint) {
    std::string differs;
    if (!log.header->fingerprint_parts.empty()) {
      for (const auto& [name, value] : problem_.fingerprint_parts) {
        const auto it = log.header->fingerprint_parts.find(name);
        if (it == log.header->fingerprint_parts.end() || it->second != value)
          differs += (differs.empty() ? "" : "; ") + name;
      }
    }
    if (differs.empty()) differs = "its data, parameters, targets, drum config, mode or effects";
    throw UsageError(path.string() + ": this evaluation log belongs to another job (differs: " + differs +
                     "); its evaluations are not reused: use another --out directory");
  }
  if (!log.header && !log.evaluations.empty()) throw InputError(path.string() + ": evaluation log has no header line");
  for (const LoggedEvaluation& logged : log.evaluations) {
    try {
      Entry e;
      e.record = logged.record;
      if (e.record.x.size() != problem_.parameters.size()) {
        throw InputError("expected " + std::to_string(problem_.parameters.size()) + " parameters");
      }
      if (!logged.responses.is_null()) e.responses = ResponsesFromLog(logged.responses, problem_);
      auto p = std::make_shared<const Entry>(std::move(e));
      cache_.emplace(p->record.hash, p);
      order_.push_back(p);
      sequence_ = std::max(sequence_, p->record.sequence + 1);
    } catch (const std::exception& ex) {
      throw InputError(path.string() + ":" + std::to_string(logged.line) + ": not an evaluation record (" +
                       ex.what() + ")");
    }
  }
  log_ = std::make_unique<AppendOnlyLog>(path);
  if (!log.ends_with_newline) log_->Append("");  // terminate a torn last line
  if (!log.header) log_->Append(HeaderLine(problem_).dump());
  summary_->evaluations = static_cast<int>(order_.size());
  if (!order_.empty()) {
    spdlog::info("resuming: {} evaluations read from {}", order_.size(), path.string());
  }
}

std::shared_ptr<const Entry> Evaluator::Find(std::uint64_t hash, const std::vector<double>& x) const {
  auto [lo, hi] = cache_.equal_range(hash);
  for (auto it = lo; it != hi; ++it) {
    if (it->second->record.x == x) return it->second;
  }
  return nullptr;
}

std::vector<std::shared_ptr<const Entry>> Evaluator::All() const {
  std::vector<std::shared_ptr<const Entry>> all;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    all = order_;
  }
  std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
    if (a->record.x != b->record.x) return a->record.x < b->record.x;
    return a->record.sequence < b->record.sequence;
  });
  return all;
}

std::shared_ptr<const Entry> Evaluator::Store(Entry entry) {
  std::lock_guard<std::mutex> lock(mutex_);
  // Two threads that asked for the same x at once (two local searches) both evaluated it: the
  // first one stored is the evaluation, so the set of entries does not depend on the timing.
  if (auto stored = Find(entry.record.hash, entry.record.x)) return stored;
  entry.record.sequence = sequence_++;
  if (log_) {
    log_->Append(EvaluationLine(entry).dump());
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

}  // namespace drumlab::calibration
