#include "commands.h"

namespace drumlab::cli {

void AddSynthFrames(CLI::App& synth, Action& action) {
  auto* app = synth.add_subcommand("frames", "render synthetic FLIR frames of the drum in every supported format");
  app->callback([&action] { action = [] { return NotYetAvailable("synth frames", "issue 5"); }; });
}

}  // namespace drumlab::cli
