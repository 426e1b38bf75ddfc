#include "commands.h"

namespace drumlab::cli {

void AddThermography(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("thermography", "ISO 18434-1 helpers");
  app->callback([&action] { action = [] { return NotYetAvailable("thermography", " reflected temperature and emissivity:issue 5"); }; });
}

}  // namespace drumlab::cli
