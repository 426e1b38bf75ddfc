#include "commands.h"

namespace drumlab::cli {

void AddCalibrate(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("calibrate", "fit friction, restitution, rolling resistance and lambda to measured curves");
  app->callback([&action] { action = [] { return NotYetAvailable("calibrate", "issue 6"); }; });
}

}  // namespace drumlab::cli
