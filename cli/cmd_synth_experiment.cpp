#include "commands.h"

namespace drumlab::cli {

void AddSynthExperiment(CLI::App& synth, Action& action) {
  auto* app = synth.add_subcommand("experiment", "make a synthetic experiment with withheld effects and its calibration job");
  app->callback([&action] { action = [] { return NotYetAvailable("synth experiment", "issue 7"); }; });
}

}  // namespace drumlab::cli
