// Runs the drumlab executable of this build for the robustness tests.
#ifndef DRUMLAB_TESTS_ROBUSTNESS_RUN_DRUMLAB_H_
#define DRUMLAB_TESTS_ROBUSTNESS_RUN_DRUMLAB_H_

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace drumlab::testing {

// Exit status of `drumlab -q ARGS` (stdout and stderr appended to `output`); 128 + N when killed
// by signal N, as a shell reports it. Bounded by 120 s, so a regression that lets a command run
// its whole job still ends the test.
inline int RunDrumlab(const std::string& args, std::string* output) {
  const std::string cmd = "timeout 120 " + std::string(DRUMLAB_BINARY_DIR) + "/drumlab -q " + args + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (pipe == nullptr) return -1;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) *output += buffer;
  const int status = ::pclose(pipe);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace drumlab::testing

#endif  // DRUMLAB_TESTS_ROBUSTNESS_RUN_DRUMLAB_H_
