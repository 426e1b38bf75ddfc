// Benchmark (issue 6): calibrate μ_k, e and λ against two conditions of the paper's drum
// (15 and 55 rpm, 800 particles) with the real DEM and replay thermal model. Twin experiment:
// the "measured" curves and flow observables (dynamic angle of repose and fraction of particles in
// flight) are made by the same model at known coefficients (plus repeat spread and measurement
// noise), so the answer is known. Reports evaluations, wall time and fitted values ± σ.
//
//   calibration_fit_bench [OUT_DIR] [window_s] [spin_up_s] [SEED]  the calibration
//   calibration_fit_bench OUT_DIR window_s spin_up_s scan           flow observables ± window
//       error on a 5-point design around the truth (which observable separates μ_k from e)
//   calibration_fit_bench OUT_DIR window_s spin_up_s SEED emulator [POINTS]  the same fit on an
//       emulator of a Sobol design of POINTS (default 20) DEM windows per condition
//       (emulator_calibration.h): the design's seed is fixed, so every SEED shares its windows and
//       adds only its truth windows and its confirmation runs
// window_s (default 1.0) is recorded after spin_up_s (default 1.5) of rotation. SEED (default 1)
// draws the experiment: its bed (the truth runs on packing particles.seed + SEED, the fit on the
// model's own packing, as a real drum is never the model's packing), its repeat spread and its
// noise. Each seed's results go to OUT_DIR/seed-SEED while the DEM windows stay in
// OUT_DIR/mechanics, shared by the seeds (the screen's windows are the same for every seed).
// Several seeds measure how often the reported σ covers the truth, which one draw cannot.
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/calibrate.h"
#include "drumlab/calibration/emulator_calibration.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/calibration/synth.h"
#include "drumlab/core/files.h"

int main(int argc, char** argv) {
  using namespace drumlab;
  using namespace drumlab::calibration;
  const std::filesystem::path out = argc > 1 ? argv[1] : "calibration_fit_bench";
  // Developed flow: the first 0.3 s of rotation are a transient (the bed is still being lifted at
  // 15 rpm, still collapsing at 55 rpm; docs/calibration.md has the scan).
  const double window_s = argc > 2 ? std::stod(argv[2]) : 1.0;
  const double spin_up_s = argc > 3 ? std::stod(argv[3]) : 1.5;
  const bool scan_only = argc > 4 && std::string(argv[4]) == "scan";
  const std::uint64_t seed = argc > 4 && !scan_only ? std::stoull(argv[4]) : 1;
  const bool on_emulator = argc > 5 && std::string(argv[5]) == "emulator";
  const int design_points = argc > 6 ? std::stoi(argv[6]) : 20;
  const std::filesystem::path results = out / ("seed-" + std::to_string(seed));
  const auto start = std::chrono::steady_clock::now();

  solver::SimulationConfig base;  // the paper's drum (solver defaults)
  base.run.threads = 1;           // one thread per drum run, two runs side by side
  base.run.settle_max_s = 0.5;
  base.thermal.mode = "replay";
  base.thermal.window_start_s = spin_up_s;
  base.thermal.window_length_s = window_s;
  base.thermal.sample_interval_s = 0.005;
  base.thermal.replay_step_s = 0.1;
  DemMechanicsSource source(out / "mechanics", 1, base);
  SolverForwardModel model(base, &source, "replay");
  // The experiment's bed: another packing of the same fill for every seed.
  solver::SimulationConfig experiment = base;
  experiment.particles.seed = base.particles.seed + seed;
  DemMechanicsSource experiment_source(out / "mechanics", 1, experiment);
  SolverForwardModel experiment_model(experiment, &experiment_source, "replay");

  // Truth: μ_k = 0.5, e = 0.6 (the drum config's values), λ = 0.25.
  const double truth_mu = 0.5, truth_e = 0.6, truth_lambda = 0.25;
  auto theta_of = [](double mu_k, double e) {
    MechanicalParameters theta;
    for (const char* pair : {"particle_particle", "particle_wall"}) {
      theta.values[std::string("contact.") + pair + ".dynamic_friction"] = mu_k;
      theta.values[std::string("contact.") + pair + ".restitution"] = e;
    }
    return theta;
  };
  const MechanicalParameters truth = theta_of(truth_mu, truth_e);
  const std::vector<Condition> conditions = {{"rpm15_n800", 15.0, 800, {}}, {"rpm55_n800", 55.0, 800, {}}};

  if (scan_only) {
    // Which observable separates sliding friction from restitution: each at the truth and one
    // step of 0.15 in μ_k and in e, both conditions, two drum runs side by side.
    const std::vector<std::pair<double, double>> design = {
        {truth_mu, truth_e}, {truth_mu + 0.15, truth_e}, {truth_mu - 0.15, truth_e}, {truth_mu, truth_e + 0.15},
        {truth_mu, truth_e - 0.15}};
    std::vector<std::pair<MechanicalParameters, Condition>> runs;
    for (const auto& [mu, e] : design) {
      for (const Condition& c : conditions) runs.emplace_back(theta_of(mu, e), c);
    }
    std::vector<std::shared_ptr<const StoredMechanics>> results(runs.size());
    std::vector<std::thread> workers;
    for (int w = 0; w < 2; ++w) {
      workers.emplace_back([&, w] {
        for (std::size_t k = w; k < runs.size(); k += 2) results[k] = model.Mechanics(runs[k].first, runs[k].second);
      });
    }
    for (auto& t : workers) t.join();
    nlohmann::json scan = nlohmann::json::array();
    for (std::size_t k = 0; k < runs.size(); ++k) {
      const auto& [mu, e] = design[k / conditions.size()];
      std::cout << runs[k].second.name << " mu_k " << mu << " e " << e;
      for (const auto& [name, value] : results[k]->observables) {
        std::cout << "  " << name << " " << value << " ± " << results[k]->observable_std.at(name);
      }
      std::cout << "\n";
      scan.push_back({{"condition", runs[k].second.name},
                      {"dynamic_friction", mu},
                      {"restitution", e},
                      {"observables", results[k]->observables},
                      {"observable_std", results[k]->observable_std}});
    }
    WriteJsonAtomically(out / "scan.json", scan);
    return 0;
  }
  SynthSpec spec;
  spec.rpm = {15.0, 55.0};
  spec.particles = {800.0, 800.0};
  spec.seed = seed;
  std::vector<std::vector<double>> truth_K;
  const auto curves = SynthesizeCurves(spec, experiment_model, truth, {}, truth_lambda, &truth_K);
  Problem problem;
  std::mt19937_64 rng(6 + seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  // Measurement errors of the observables: 0.5° for the angle, 0.005 for the fraction in flight
  // (image analysis), each combined with the truth window's own sampling error — the "measured"
  // value is one window's realisation, not the long-run mean a camera would average. The curves
  // likewise: the truth window's error in its heat source is a gain error common to every repeat,
  // which their spread cannot show, so the experiment states it (as a camera states its gain's).
  const std::vector<std::pair<std::string, double>> measured = {{"dynamic_angle_deg", 0.5},
                                                                {"fraction_in_flight", 0.005}};
  nlohmann::json truth_window_std;
  for (const auto& c : curves) {
    ConditionData d = MakeConditionData(c, TargetsSpec{});
    const auto mech = experiment_model.Mechanics(truth, d.condition);
    d.gain_variance += mech->window_gain_variance;
    truth_window_std[d.condition.name] = std::sqrt(mech->window_gain_variance);
    for (const auto& [name, error] : measured) {
      d.observables.push_back(Observable{name, mech->observables.at(name) + error * normal(rng),
                                         std::hypot(error, mech->observable_std.at(name))});
    }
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
  options.screen_points = 8;
  options.local_starts = 1;
  options.max_evaluations = 28;
  options.xtol_rel = 0.02;
  options.threads = 2;
  options.uncertainty_step = 0.05;
  options.log_path = results / "evaluations.jsonl";
  Summary summary;
  nlohmann::json emulator_run;
  if (on_emulator) {
    Job job;
    job.data = problem.data;
    job.parameters = problem.parameters;
    job.fingerprint = problem.fingerprint;
    job.spec.algorithm.screen_points = 32;
    job.spec.algorithm.local_starts = 2;
    job.spec.algorithm.max_evaluations = 400;
    job.spec.algorithm.threads = 2;
    job.spec.algorithm.seed = 1;  // one design for every SEED
    EmulatorOptions eo = EmulatorOptionsFromJob(job, out / "mechanics", results);
    eo.design_points = design_points;
    eo.pending_particle_steps = [&model](const MechanicalParameters& theta, const Condition& c) {
      return model.PendingParticleSteps(theta, c);
    };
    std::filesystem::create_directories(results);
    EmulatorRun run;
    CalibrateWithEmulator(eo, OptionsFromJob(job, results), job, &model, {}, &run);
    emulator_run = EmulatorRunJson(run);
    WriteJsonAtomically(results / "emulator.json", emulator_run);
    summary = std::move(run.summary);
  } else {
    Calibrate(options, problem, &summary);
  }
  WriteResults(results, problem, summary);
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::map<std::string, double> truth_values = {
      {"dynamic_friction", truth_mu}, {"restitution", truth_e}, {"lambda", truth_lambda}};
  nlohmann::json j = nlohmann::json::parse(ReadFile(results / "summary.json"));
  nlohmann::json z;  // (fitted − truth) / reported σ: |z| ≤ 1 about 68 % of the seeds if σ is right
  for (std::size_t i = 0; i < summary.uncertainty.names.size(); ++i) {
    const auto t = truth_values.find(summary.uncertainty.names[i]);
    if (t != truth_values.end()) {
      z[t->first] = (summary.uncertainty.value[i] - t->second) / summary.uncertainty.std_scaled[i];
    }
  }
  j["bench"] = {{"truth", truth_values},
                {"seed", seed},
                {"experiment_packing_seed", experiment.particles.seed},
                {"truth_window_relative_std", truth_window_std},
                {"z", z},
                {"window_s", window_s},
                {"spin_up_s", spin_up_s},
                {"truth_wall_s", truth_s},
                {"total_wall_s", total_s},
                {"threads", 2},
                {"method", on_emulator ? "emulator" : "nlopt on the DEM"}};
  if (on_emulator) {
    j["bench"]["dem_windows_per_condition"] = emulator_run["dem_windows_per_condition"];
    j["bench"]["rounds"] = emulator_run["rounds"];
    j["bench"]["emulator_wall_s"] = emulator_run["wall_s"];
  }
  WriteJsonAtomically(results / "bench.json", j);
  std::cout << "evaluations " << summary.evaluations << " (new " << summary.new_evaluations << ", failed "
            << summary.failed_evaluations << "), calibration wall " << summary.wall_s << " s, truth runs " << truth_s
            << " s, total " << total_s << " s\n";
  for (std::size_t i = 0; i < summary.uncertainty.names.size(); ++i) {
    std::cout << summary.uncertainty.names[i] << " = " << summary.uncertainty.value[i] << " ± "
              << summary.uncertainty.std_scaled[i] << " (Jacobian " << summary.uncertainty.std_jacobian[i]
              << ", profile " << summary.uncertainty.std_profile[i] << ")";
    if (z.contains(summary.uncertainty.names[i])) std::cout << ", z = " << z[summary.uncertainty.names[i]];
    std::cout << "\n";
  }
  const std::size_t p = problem.parameters.size();
  for (std::size_t l = 0; l < summary.uncertainty.lambda_window_std.size(); ++l) {
    std::cout << summary.uncertainty.names[p + l] << ": model windows' error " << summary.uncertainty.lambda_window_std[l]
              << " (scatter of lambda* over the evaluations " << summary.uncertainty.lambda_scatter[l] << ")\n";
  }
  for (const auto& [name, v] : truth_window_std.items()) {
    std::cout << "truth window " << name << ": relative error of its heat source " << v.get<double>() << "\n";
  }
  for (const auto& w : summary.warnings) std::cout << "warning: " << w << "\n";
  return 0;
}
