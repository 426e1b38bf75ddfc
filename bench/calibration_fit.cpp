// Benchmark (issue 6): calibrate μ_k, e and λ against two conditions of the paper's drum
// (15 and 55 rpm, 800 particles) with the real DEM and replay thermal model. Twin experiment:
// the "measured" curves and angles of repose are made by the same model at known coefficients
// (plus repeat spread), so the answer is known. Reports evaluations and wall time.
//
//   calibration_fit_bench [OUT_DIR] [window_s]
#include <chrono>
#include <iostream>
#include <random>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/calibration/synth.h"
#include "drumlab/core/files.h"

int main(int argc, char** argv) {
  using namespace drumlab;
  using namespace drumlab::calibration;
  const std::filesystem::path out = argc > 1 ? argv[1] : "calibration_fit_bench";
  const double window_s = argc > 2 ? std::stod(argv[2]) : 0.3;
  const auto start = std::chrono::steady_clock::now();

  solver::SimulationConfig base;  // the paper's drum (solver defaults)
  base.run.threads = 1;           // one thread per drum run, two runs side by side
  base.run.settle_max_s = 0.5;
  base.thermal.mode = "replay";
  base.thermal.window_start_s = window_s;
  base.thermal.window_length_s = window_s;
  base.thermal.sample_interval_s = 0.005;
  base.thermal.replay_step_s = 0.1;
  DemMechanicsSource source(out / "mechanics", 1, base);
  SolverForwardModel model(base, &source, "replay");

  // Truth: μ_k = 0.5, e = 0.6 (the drum config's values), λ = 0.25.
  const double truth_mu = 0.5, truth_e = 0.6, truth_lambda = 0.25;
  MechanicalParameters truth;
  for (const char* pair : {"particle_particle", "particle_wall"}) {
    truth.values[std::string("contact.") + pair + ".dynamic_friction"] = truth_mu;
    truth.values[std::string("contact.") + pair + ".restitution"] = truth_e;
  }
  SynthSpec spec;
  spec.rpm = {15.0, 55.0};
  spec.particles = {800.0, 800.0};
  std::vector<std::vector<double>> truth_K;
  const auto curves = SynthesizeCurves(spec, model, truth, {}, truth_lambda, &truth_K);
  Problem problem;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (const auto& c : curves) {
    ConditionData d = MakeConditionData(c, TargetsSpec{});
    const auto mech = model.Mechanics(truth, d.condition);
    d.observables.push_back(
        Observable{"dynamic_angle_deg", mech->observables.at("dynamic_angle_deg") + 0.5 * normal(rng), 0.5});
    problem.data.push_back(d);
  }
  const double truth_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  problem.parameters = {
      FittedParameter{"dynamic_friction",
                      {"contact.particle_particle.dynamic_friction", "contact.particle_wall.dynamic_friction"}, 0.2, 0.8,
                      0.35},
      FittedParameter{"restitution", {"contact.particle_particle.restitution", "contact.particle_wall.restitution"},
                      0.3, 0.9, 0.75}};
  problem.model = &model;
  problem.fingerprint = 20221121;
  Options options;
  options.algorithm = "BOBYQA";
  options.screen_points = 6;
  options.local_starts = 1;
  options.max_evaluations = 20;
  options.xtol_rel = 0.02;
  options.threads = 2;
  options.uncertainty_step = 0.05;
  options.log_path = out / "evaluations.jsonl";
  Summary summary;
  Calibrate(options, problem, &summary);
  WriteResults(out, problem, summary);
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  nlohmann::json j = nlohmann::json::parse(ReadFile(out / "summary.json"));
  j["bench"] = {{"truth", {{"dynamic_friction", truth_mu}, {"restitution", truth_e}, {"lambda", truth_lambda}}},
                {"window_s", window_s},
                {"truth_wall_s", truth_s},
                {"total_wall_s", total_s},
                {"threads", 2}};
  WriteJsonAtomically(out / "bench.json", j);
  std::cout << "evaluations " << summary.evaluations << " (new " << summary.new_evaluations << ", failed "
            << summary.failed_evaluations << "), calibration wall " << summary.wall_s << " s, truth runs " << truth_s
            << " s, total " << total_s << " s\n";
  for (std::size_t i = 0; i < summary.uncertainty.names.size(); ++i) {
    std::cout << summary.uncertainty.names[i] << " = " << summary.uncertainty.value[i] << " ± "
              << summary.uncertainty.std_scaled[i] << "\n";
  }
  for (const auto& w : summary.warnings) std::cout << "warning: " << w << "\n";
  return 0;
}
