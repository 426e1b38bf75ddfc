// Error types shared by all modules. The CLI maps them to exit codes: UsageError and
// config::ConfigError -> 2, everything else -> 1.
#ifndef DRUMLAB_CORE_ERRORS_H_
#define DRUMLAB_CORE_ERRORS_H_

#include <stdexcept>
#include <string>

namespace drumlab {

// Bad command-line usage or an invalid request (exit code 2).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An input file that cannot be used: truncated, corrupt, or not what was expected. The message
// names the file and, where it applies, the byte offset or line and what was expected (exit code 1).
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A run that cannot go on (a blow-up, a failed write). Results already stored are kept (exit 1).
class RuntimeFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A simulation that failed because of its inputs (a DEM blow-up): the same inputs fail the same
// way, so a store of results may keep the failure instead of running it again.
class SimulationFailure : public RuntimeFailure {
 public:
  using RuntimeFailure::RuntimeFailure;
};

}  // namespace drumlab

#endif  // DRUMLAB_CORE_ERRORS_H_
