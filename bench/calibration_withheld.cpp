// Withheld-effect benchmark (issue 7 item 4): synthetic experiments of the five paper
// conditions (15/35/55 rpm at 600 particles, 400/600/800 particles at 35 rpm), five repeats each
// with repeat-to-repeat spread, made with one effect (or two, or none) that the baseline model is
// not told about, rendered to FLIR CSQ camera files (160×120 px, mesh window, NETD noise, 16-bit
// counts), read back by the thermography import, then diagnosed. Thermal model: the solver's
// lumped model (solver/thermal.h); mechanics: paper-scale stand-in
// (tests/calibration/paper_mechanics.h), so the benchmark runs in minutes.
//
// Score per case: right verdict (right effect ranked first; `none` for the null and camera-gain
// cases), its parameters within their 2σ profile-likelihood interval, gap shrunk ≥ 80 % (the
// diagnosis' own `shrink_percent`).
// The "true" shrink beside it uses the noise-free truth curves, which the diagnosis never sees.
//
//   calibration_withheld_bench [seeds] [markdown_out] [json_dir|-] [reading_interval_s] [lambda]
//
// reading_interval_s: 300 is the paper's protocol (the ROI mean every five minutes, 7 readings);
// the camera records continuously, so 60 (31 readings) is what the same recordings give when read
// every minute. lambda: the true heat-conversion coefficient. The default 0.5 gives the null case
// rises of 1.0-3.9 K in 30 minutes, still below the paper's measured "up to 5 °C"; 0.25 (the
// paper's fitted range, on its DEM's dissipation) gives half of that, and half the signal over the
// same reading noise.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "drumlab/calibration/diagnose.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/calibration/synth.h"
#include "drumlab/core/files.h"
#include "drumlab/solver/thermal.h"
#include "drumlab/thermography/experiment_frames.h"
#include "paper_mechanics.h"

namespace {

using namespace drumlab;
using namespace drumlab::calibration;

struct Case {
  std::string name;      // what the data were made with
  std::string expected;  // the verdict a right diagnosis gives
  std::vector<std::pair<std::string, double>> truth;  // effect parameters set
};

// RMS of model − truth over every reading after t = 0 of every condition [K].
double TrueGap(const DiagnosisProblem& problem, const solver::EffectsConfig& fx, double lambda,
               const std::vector<std::vector<double>>& truth_K) {
  double sq = 0.0;
  int n = 0;
  for (std::size_t c = 0; c < problem.data.size(); ++c) {
    const ConditionData& d = problem.data[c];
    const std::vector<double> model = problem.model->Evaluate(problem.theta, d.condition, fx).RiseAt(lambda);
    for (std::size_t k = 0; k < model.size(); ++k) {
      if (d.condition.time_s[k] <= 0.0) continue;
      sq += (model[k] - truth_K[c][k]) * (model[k] - truth_K[c][k]);
      ++n;
    }
  }
  return std::sqrt(sq / std::max(1, n));
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::stoi(argv[1]) : 5;
  const std::string md_path = argc > 2 ? argv[2] : "";
  const std::filesystem::path json_dir = argc > 3 && std::string(argv[3]) != "-" ? argv[3] : "";
  const double interval_s = argc > 4 ? std::stod(argv[4]) : 300.0;
  const double true_lambda = argc > 5 ? std::stod(argv[5]) : 0.5;
  const double duration_s = 1800.0;  // the paper's 30-minute runs
  // Convection in both forms: fixed h (natural convection, 12-14 W/m²K for ΔT = 1-5 K), and
  // Ranz-Marshall on the particles' speed (h = 19-29 W/m²K from 15 to 55 rpm in the stand-in) on
  // a share f of the surface (calibration notes §7.1).
  const std::vector<Case> cases = {
      {"none", "none", {}},
      {"convection h=15", "convection", {{"convection.h_W_m2K", 15.0}}},
      {"convection RM f=0.5", "convection", {{"convection.exposed_fraction", 0.5}}},
      {"convection RM f=0.2", "convection", {{"convection.exposed_fraction", 0.2}}},
      {"wall_heating C=800 G=0.3", "wall_heating",
       {{"wall_heating.heat_capacity_J_K", 800.0}, {"wall_heating.loss_W_K", 0.3}}},
      {"wall_heating C=400 G=0.1", "wall_heating",
       {{"wall_heating.heat_capacity_J_K", 400.0}, {"wall_heating.loss_W_K", 0.1}}},
      {"radiation eps=0.38", "radiation", {{"radiation.emissivity", 0.38}}},
      {"radiation eps=0.9", "radiation", {{"radiation.emissivity", 0.9}}},
      {"ambient_drift 1 K/h", "ambient_drift", {{"ambient_drift.K_per_h", 1.0}}},
      {"camera_gain 1.1", "none", {{"camera_gain.factor", 1.1}}},
      {"convection RM f=0.2 + wall_heating C=800 G=0.3", "convection+wall_heating",
       {{"convection.exposed_fraction", 0.2},
        {"wall_heating.heat_capacity_J_K", 800.0},
        {"wall_heating.loss_W_K", 0.3}}},
      {"convection RM f=0.2 + wall_heating C=400 G=0.1", "convection+wall_heating",
       {{"convection.exposed_fraction", 0.2},
        {"wall_heating.heat_capacity_J_K", 400.0},
        {"wall_heating.loss_W_K", 0.1}}},
      {"convection RM f=0.2 + ambient_drift 1 K/h", "convection+ambient_drift",
       {{"convection.exposed_fraction", 0.2}, {"ambient_drift.K_per_h", 1.0}}},
  };

  FunctionMechanicsSource source(testing::PaperMechanics, "paper-scale stand-in mechanics");
  SolverForwardModel model(solver::SimulationConfig{}, &source, "lumped");
  const solver::ThermalConfig thermal;  // the scene's back wall and ring at the solver's defaults
  // Per process: several copies may run at once on a shared machine.
  const std::filesystem::path scratch =
      std::filesystem::temp_directory_path() / ("drumlab_withheld_" + std::to_string(::getpid()));
  if (!json_dir.empty()) std::filesystem::create_directories(json_dir);
  const auto bench_start = std::chrono::steady_clock::now();
  std::ostringstream table, summary;
  table << std::setprecision(3);
  summary << std::setprecision(3);
  table << "| case | seed | verdict | right first | parameter (truth) | within 2σ | gap shrunk % | true gap shrunk % "
           "| held-out shrunk % | baseline RMSE K | after K | wall s |\n"
           "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  summary << "| withheld effect (truth) | right verdict | parameters within 2σ | gap shrunk ≥ 80 % | all three "
             "| median shrink % | median true shrink % |\n|---|---|---|---|---|---|---|\n";
  int passed = 0, total = 0;
  double max_wall = 0.0, max_import_error = 0.0, frames_s = 0.0;
  double min_rise = 1e300, max_rise = 0.0;  // of the null case's truth at the last reading [K]
  for (const Case& c : cases) {
    int case_pass = 0, n_right = 0, n_within = 0, n_shrunk = 0;
    std::vector<double> shrinks, true_shrinks;
    for (int seed = 1; seed <= seeds; ++seed) {
      solver::EffectsConfig fx;
      for (const auto& [k, v] : c.truth) SetEffectParameter(fx, k, v);
      SynthSpec spec;
      spec.seed = static_cast<std::uint64_t>(seed);
      spec.times_s = solver::OutputTimes(duration_s, interval_s);
      std::vector<std::vector<double>> truth_K;
      const auto curves = SynthesizeCurves(spec, model, {}, fx, true_lambda, &truth_K);
      if (c.truth.empty()) {
        for (const auto& t : truth_K) {
          min_rise = std::min(min_rise, t.back());
          max_rise = std::max(max_rise, t.back());
        }
      }
      // Through the camera: every repeat rendered and imported back.
      const auto frames_start = std::chrono::steady_clock::now();
      DiagnosisProblem problem;
      for (const ExperimentCurve& cv : curves) {
        const std::filesystem::path folder = scratch / cv.condition;
        const thermography::SceneOptions scene = thermography::ConditionScene(
            160, cv.particles, thermal.initial_temperature_K, thermal.wall_temperature_K, spec.seed);
        thermography::WriteConditionRecordings(cv, scene, thermography::SynthFormat("csq"), folder);
        const ExperimentCurve imported =
            thermography::ImportConditionRecordings(folder, cv.condition, cv.rpm, cv.particles, 1);
        for (std::size_t k = 0; k < cv.time_s.size(); ++k) {
          max_import_error =
              std::max(max_import_error, std::abs(imported.temperature_rise_K[k] - cv.temperature_rise_K[k]));
        }
        problem.data.push_back(MakeConditionData(imported, TargetsSpec{}));
      }
      std::filesystem::remove_all(scratch);
      frames_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - frames_start).count();
      problem.model = &model;
      DiagnosisSummary s;
      Diagnose(DiagnosisOptions{}, problem, &s);
      if (!json_dir.empty()) {
        std::string file = c.name;
        for (char& ch : file) ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
        WriteJsonAtomically(json_dir / (file + "_seed" + std::to_string(seed) + ".json"), s.ToJson());
      }
      max_wall = std::max(max_wall, s.wall_s);
      const bool right = s.verdict == c.expected;
      bool within = true, shrunk = true;
      std::ostringstream param;
      param << std::setprecision(3);
      double shrink = 0.0, true_shrink = 0.0, hold = 0.0, after = s.baseline.rmse_K;
      if (c.expected != "none") {
        const CandidateResult* r = nullptr;
        for (const auto& x : s.ranking) {
          if (x.effect == c.expected) r = &x;
        }
        if (r != nullptr) {
          shrink = r->shrink_percent;
          hold = r->holdout_shrink_percent;
          after = r->rmse_K;
          shrunk = shrink >= 80.0;
          solver::EffectsConfig fitted;
          for (const auto& p : r->params) SetEffectParameter(fitted, p.key, p.value);
          const double before_gap = TrueGap(problem, {}, s.baseline.lambda, truth_K);
          true_shrink = 100.0 * (1.0 - TrueGap(problem, fitted, r->lambda, truth_K) / before_gap);
          for (const auto& [k, v] : c.truth) {
            // A parameter of the other form (h for a Ranz-Marshall truth) is not a recovered value.
            bool found = false;
            for (const auto& p : r->params) {
              if (p.key != k) continue;
              found = true;
              // Within the 2σ profile-likelihood interval (the Jacobian σ is shown beside it).
              const bool ok = v >= p.lower_2sigma && v <= p.upper_2sigma;
              within = within && ok;
              param << p.key.substr(p.key.find('.') + 1) << " " << p.value << "±" << p.std << " [" << p.lower_2sigma
                    << ", " << p.upper_2sigma << "] (" << v << ") ";
            }
            if (!found) {
              within = false;
              param << k.substr(k.find('.') + 1) << " not fitted: " << r->convection_model << " form (" << v << ") ";
            }
          }
        } else {
          within = shrunk = false;
        }
        shrinks.push_back(shrink);
        true_shrinks.push_back(true_shrink);
      } else {
        param << "-";
      }
      const bool pass = right && within && shrunk;
      case_pass += pass;
      n_right += right;
      n_within += within;
      n_shrunk += shrunk;
      passed += pass;
      ++total;
      const bool none = c.expected == "none";
      table << "| " << c.name << " | " << seed << " | " << s.verdict << " | " << (right ? "yes" : "NO") << " | "
            << param.str() << " | " << (none ? "-" : (within ? "yes" : "NO")) << " | " << (none ? 0.0 : shrink)
            << " | " << (none ? 0.0 : true_shrink) << " | " << (none ? 0.0 : hold) << " | " << s.baseline.rmse_K
            << " | " << after << " | " << s.wall_s << " |\n";
    }
    auto median = [](std::vector<double> v) {
      if (v.empty()) return std::string("-");
      std::sort(v.begin(), v.end());
      const std::size_t h = v.size() / 2;
      std::ostringstream o;
      o << std::setprecision(3) << (v.size() % 2 == 1 ? v[h] : 0.5 * (v[h - 1] + v[h]));
      return o.str();
    };
    const bool none = c.expected == "none";
    summary << "| " << c.name << " | " << n_right << "/" << seeds << " | " << n_within << "/" << (none ? "-" : std::to_string(seeds))
            << " | " << n_shrunk << "/" << (none ? "-" : std::to_string(seeds)) << " | " << case_pass << "/" << seeds
            << " | " << median(shrinks) << " | " << median(true_shrinks) << " |\n";
    std::cout << std::left << std::setw(46) << c.name << " passed " << case_pass << "/" << seeds << std::endl;
  }
  const double bench_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - bench_start).count();
  std::ostringstream head;
  head << std::setprecision(3) << "score " << passed << "/" << total << " (lambda " << true_lambda
       << ", readings every " << interval_s << " s, rise of the null case after " << static_cast<int>(duration_s)
       << " s: " << min_rise << "-" << max_rise << " K), slowest diagnosis " << max_wall
       << " s, frames rendered and imported in " << frames_s << " s (largest |imported - written| mean rise "
       << max_import_error << " K), benchmark " << bench_s << " s\n";
  std::cout << "\n" << head.str() << "\n" << summary.str() << "\n" << table.str();
  if (!md_path.empty()) std::ofstream(md_path) << head.str() << "\n" << summary.str() << "\n" << table.str();
  return 0;
}
