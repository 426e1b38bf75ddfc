#include "commands.h"

namespace drumlab::cli {

void AddReport(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("report", "regenerate the comparison report from stored results");
  app->callback([&action] { action = [] { return NotYetAvailable("report", "issue 8"); }; });
}

}  // namespace drumlab::cli
