#include "commands.h"

namespace drumlab::cli {

void AddReproduce(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("reproduce", "the main job");
  app->callback([&action] { action = [] { return NotYetAvailable("reproduce", " import, calibrate, diagnose and report on the embedded dataset:issue 8"); }; });
}

}  // namespace drumlab::cli
