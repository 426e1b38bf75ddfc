#include "drumlab/core/progress.h"

#include <atomic>
#include <cstdio>

#include <fmt/format.h>
#include <unistd.h>

namespace drumlab {

namespace {
std::atomic<bool> g_quiet{false};

std::string FormatDuration(double seconds) {
  if (!(seconds >= 0.0) || seconds > 1e7) return "--:--";
  const long s = static_cast<long>(seconds + 0.5);
  if (s >= 3600) return fmt::format("{}h{:02}m", s / 3600, (s / 60) % 60);
  return fmt::format("{:02}:{:02}", s / 60, s % 60);
}
}  // namespace

void Progress::SetQuiet(bool quiet) { g_quiet = quiet; }

Progress::Progress(std::string label, double total, double log_every_s, End end)
    : label_(std::move(label)),
      total_(total),
      log_every_s_(log_every_s),
      end_(end),
      tty_(::isatty(::fileno(stderr)) != 0),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

Progress::~Progress() {
  if (!finished_ && tty_ && !g_quiet) std::fputc('\n', stderr);
}

void Progress::Update(double done, std::string_view detail) {
  done_ = done;
  if (g_quiet) return;
  const auto now = std::chrono::steady_clock::now();
  const double since_print = std::chrono::duration<double>(now - last_print_).count();
  if (since_print < (tty_ ? 0.2 : log_every_s_)) return;
  last_print_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  std::string line;
  if (end_ == End::kAtMost) {
    line = fmt::format("{}: {:.4g} (at most {:.4g}) elapsed {}{}{}", label_, done, total_, FormatDuration(elapsed),
                       detail.empty() ? "" : "  ", detail);
  } else {
    const double fraction = total_ > 0 ? done / total_ : 0.0;
    const double eta = fraction > 0 ? elapsed * (1.0 - fraction) / fraction : -1.0;
    line = fmt::format("{}: {:5.1f}% ({:.4g}/{:.4g}) elapsed {} ETA {}{}{}", label_, 100.0 * fraction, done, total_,
                       FormatDuration(elapsed), FormatDuration(eta), detail.empty() ? "" : "  ", detail);
  }
  if (tty_) {
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

void Progress::Finish(std::string_view detail) {
  if (finished_) return;
  finished_ = true;
  if (g_quiet) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  // The amount done, so that a run that stopped before its bound says where (and a log ends at 100 %).
  const std::string line =
      end_ == End::kAtMost
          ? fmt::format("{}: done in {} at {:.4g} (at most {:.4g}){}{}", label_, FormatDuration(elapsed), done_, total_,
                        detail.empty() ? "" : "  ", detail)
          : fmt::format("{}: 100.0% done in {}{}{}", label_, FormatDuration(elapsed), detail.empty() ? "" : "  ", detail);
  if (tty_) {
    std::fprintf(stderr, "\r\033[K%s\n", line.c_str());
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
}

}  // namespace drumlab
