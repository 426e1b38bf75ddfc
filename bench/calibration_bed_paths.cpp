// Diagnostic (issue 25): the flow observables of one stored DEM window as the model measures them
// (its particles drawn through the camera's view, SolverForwardModel) next to the particles' own
// (the DEM's, in the window's JSON). Run on a synthetic experiment's truth window and compare with
// `drumlab import` of that condition's flow recording (flow.json), which was rendered from the same
// window: the two camera paths should agree within the frames' scatter.
//
//   calibration_bed_paths TRUTH.toml STORE RPM PARTICLES CX,CY,R [cw|ccw]
// STORE: the truth's window store (`synth experiment --store`); its first packing is read, no DEM
// is run (a missing window is an error). CX,CY,R: the flow recording's drum circle in pixels.
#include <cstdio>
#include <iostream>
#include <string>

#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/config.h"
#include "drumlab/core/curves.h"
#include "drumlab/solver/config.h"

int main(int argc, char** argv) {
  using namespace drumlab;
  using namespace drumlab::calibration;
  if (argc < 6) {
    std::cerr << "usage: calibration_bed_paths TRUTH.toml STORE RPM PARTICLES CX,CY,R [cw|ccw]\n";
    return 2;
  }
  solver::SimulationConfig truth =
      solver::LoadSimulationConfig(config::Document::FromFile(argv[1]), {"synth", "calibration", "diagnosis"});
  truth.particles.packings = 1;  // the first packing: the one the recordings were rendered from
  solver::SimulationConfig packing = truth;
  packing.effects = solver::EffectsConfig{};
  DemMechanicsSource source(WindowStore(argv[2]), truth.run.threads, packing);
  SolverForwardModel model(truth, &source, "replay");
  CameraView view;
  if (std::sscanf(argv[5], "%lf,%lf,%lf", &view.drum_cx_px, &view.drum_cy_px, &view.drum_r_px) != 3) {
    std::cerr << "CX,CY,R: expected three numbers, got " << argv[5] << "\n";
    return 2;
  }
  view.clockwise = argc > 6 && std::string(argv[6]) == "cw";
  const double rpm = std::stod(argv[3]);
  const int n = std::stoi(argv[4]);
  Condition condition{ConditionName(rpm, n), rpm, n, {0.0, 1800.0}, view};
  const solver::SimulationConfig config = SolverForwardModel::ConfigFor(truth, {}, condition);
  if (source.PendingParticleSteps(config) > 0.0) {
    std::cerr << source.StorePath(config).string() << ": not stored; this tool runs no DEM\n";
    return 1;
  }
  const StoredMechanics particles = source.Get(config, {}, condition);
  const ConditionResponse camera = model.Evaluate({}, condition, {});
  std::cout << condition.name << " (" << source.StorePath(config).filename().string() << ")\n";
  for (const auto& [name, value] : camera.observables) {
    std::cout << "  " << name << ": model's camera path " << value << " ± " << camera.observable_std.at(name);
    const auto p = particles.observables.find(name);
    if (p != particles.observables.end()) std::cout << ", particles' own " << p->second;
    std::cout << "\n";
  }
  return 0;
}
