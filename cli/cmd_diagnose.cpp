#include "commands.h"

namespace drumlab::cli {

void AddDiagnose(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("diagnose", "diagnose the remaining sim-to-real gap");
  app->callback([&action] { action = [] { return NotYetAvailable("diagnose", "issue 7"); }; });
}

}  // namespace drumlab::cli
