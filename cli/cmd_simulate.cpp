#include "commands.h"

namespace drumlab::cli {

void AddSimulate(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("simulate", "run the thermal DEM of the drum from a config");
  app->callback([&action] { action = [] { return NotYetAvailable("simulate", "issue 3/4"); }; });
}

}  // namespace drumlab::cli
