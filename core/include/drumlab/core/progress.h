// Progress on stderr: one updating line with ETA on a terminal, periodic log lines otherwise
// (every `log_every_s` seconds of wall time), so CI logs stay readable.
#ifndef DRUMLAB_CORE_PROGRESS_H_
#define DRUMLAB_CORE_PROGRESS_H_

#include <chrono>
#include <string>
#include <string_view>

namespace drumlab {

class Progress {
 public:
  // kAtTotal: the work ends at `total` (a percentage and an ETA are shown). kAtMost: `total` is
  // only a bound the work may stop well before (settling to rest, an optimiser's budget), so the
  // line shows the amount done against the bound, without a percentage that would stop short.
  enum class End { kAtTotal, kAtMost };
  // `total` is in the caller's unit (steps, frames, evaluations, simulated seconds).
  Progress(std::string label, double total, double log_every_s = 10.0, End end = End::kAtTotal);
  ~Progress();
  // Reports `done` out of `total`; `detail` is appended (e.g. "KE 1.2e-3 J").
  void Update(double done, std::string_view detail = {});
  void Finish(std::string_view detail = {});
  // Quiet mode (tests, --quiet): nothing is printed.
  static void SetQuiet(bool quiet);

 private:
  std::string label_;
  double total_;
  double log_every_s_;
  End end_;
  double done_ = 0.0;
  bool tty_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
};

}  // namespace drumlab

#endif  // DRUMLAB_CORE_PROGRESS_H_
