// The durable cache of evaluations behind the driver and the uncertainty (evaluator.cpp), and the
// lines it writes to the evaluation log (evaluation_log.cpp). Not part of the public API.
#ifndef DRUMLAB_CALIBRATION_SRC_EVALUATOR_H_
#define DRUMLAB_CALIBRATION_SRC_EVALUATOR_H_

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/core/files.h"

namespace drumlab::calibration {

// A record together with the model responses it came from (needed for the Jacobian).
struct Entry {
  EvaluationRecord record;
  std::vector<ConditionResponse> responses;
};

Entry EvaluateEntry(const Problem& problem, const std::vector<double>& x, int threads, double penalty);

// The log's lines (evaluation_log.cpp; the reader is ReadEvaluationLog).
nlohmann::json HeaderLine(const Problem& problem);
nlohmann::json EvaluationLine(const Entry& entry);
// The responses of a logged evaluation, one per condition of `problem` (as many as were logged).
std::vector<ConditionResponse> ResponsesFromLog(const nlohmann::json& responses, const Problem& problem);

// Durable cache of evaluations keyed by the parameter hash (hits confirmed on the exact x).
class Evaluator {
 public:
  Evaluator(const Options& options, const Problem& problem, Summary* summary);

  // The entry for x, from the cache or evaluated now. Thread-safe. Returns nullptr when the job
  // has been stopped (budget for new evaluations reached).
  std::shared_ptr<const Entry> Get(const std::vector<double>& x, const std::string& phase, int threads);

  // Many points at once: cache hits answered, the rest evaluated in parallel.
  std::vector<std::shared_ptr<const Entry>> GetBatch(const std::vector<std::vector<double>>& points,
                                                     const std::string& phase);

  bool stopped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stopped_;
  }
  int visited() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return static_cast<int>(visited_.size());
  }
  // Every entry, ordered by x (lexicographically), then by sequence. Not in the order they were
  // stored: parallel evaluations finish in an order the scheduler picks, and the best point among
  // equal objectives, the profile's sums and the history must depend on the evaluations alone.
  std::vector<std::shared_ptr<const Entry>> All() const;
  int new_evaluations() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return new_;
  }

 private:
  void Open();
  std::shared_ptr<const Entry> Find(std::uint64_t hash, const std::vector<double>& x) const;
  std::shared_ptr<const Entry> Store(Entry entry);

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

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_SRC_EVALUATOR_H_
