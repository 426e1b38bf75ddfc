#include "commands.h"

namespace drumlab::cli {

void AddImport(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("import", "import FLIR recordings and extract ROI temperature curves");
  app->callback([&action] { action = [] { return NotYetAvailable("import", "issue 5"); }; });
}

}  // namespace drumlab::cli
