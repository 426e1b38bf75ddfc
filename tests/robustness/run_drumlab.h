// Runs the drumlab executable of this build (or any shell command) for the tests that run it.
#ifndef DRUMLAB_TESTS_ROBUSTNESS_RUN_DRUMLAB_H_
#define DRUMLAB_TESTS_ROBUSTNESS_RUN_DRUMLAB_H_

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace drumlab::testing {

// Exit status of the shell command `command` (its stdout and stderr appended to `output`);
// 128 + N when killed by signal N, as a shell reports it; -1 when it cannot be started.
inline int RunShell(const std::string& command, std::string* output) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) *output += buffer;
  const int status = ::pclose(pipe);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Exit status of `drumlab -q ARGS` (output as RunShell). Bounded by 120 s, so a regression that
// lets a command run its whole job still ends the test.
inline int RunDrumlab(const std::string& args, std::string* output) {
  return RunShell("timeout 120 " + std::string(DRUMLAB_BINARY_DIR) + "/drumlab -q " + args, output);
}

}  // namespace drumlab::testing

#endif  // DRUMLAB_TESTS_ROBUSTNESS_RUN_DRUMLAB_H_
