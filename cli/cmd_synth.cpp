#include "commands.h"

namespace drumlab::cli {

void AddSynth(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("synth", "make synthetic camera frames and experiments");
  app->require_subcommand(1);
  AddSynthFrames(*app, action);
  AddSynthExperiment(*app, action);
}

}  // namespace drumlab::cli
