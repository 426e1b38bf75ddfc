// Withheld-effect benchmark (issue 7 item 4): synthetic experiments of the five paper
// conditions (15/35/55 rpm at 600 particles, 400/600/800 particles at 35 rpm), five repeats each
// with repeat-to-repeat spread, made with one effect (or two, or none) that the baseline model is
// not told about, then diagnosed. Thermal model: the solver's lumped model (solver/thermal.h);
// mechanics: paper-scale stand-in (tests/calibration/paper_mechanics.h), so the benchmark runs
// in seconds. Score per case: right effect ranked first (verdict), its parameter within 2σ,
// gap shrunk ≥ 80 %, no false alarm on the null and camera-gain cases.
//
//   calibration_withheld_bench [seeds] [markdown_out]
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "drumlab/calibration/diagnose.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/calibration/synth.h"
#include "paper_mechanics.h"

namespace {

using namespace drumlab;
using namespace drumlab::calibration;

struct Case {
  std::string name;      // what the data were made with
  std::string expected;  // the verdict a right diagnosis gives
  std::vector<std::pair<std::string, double>> truth;  // effect parameters set
};

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::stoi(argv[1]) : 5;
  const std::string md_path = argc > 2 ? argv[2] : "";
  const std::vector<Case> cases = {
      {"none", "none", {}},
      {"convection h=15", "convection", {{"convection.h_W_m2K", 15.0}}},
      {"wall_heating C=800 G=0.3", "wall_heating",
       {{"wall_heating.heat_capacity_J_K", 800.0}, {"wall_heating.loss_W_K", 0.3}}},
      {"wall_heating C=400 G=0.1", "wall_heating",
       {{"wall_heating.heat_capacity_J_K", 400.0}, {"wall_heating.loss_W_K", 0.1}}},
      {"radiation eps=0.38", "radiation", {{"radiation.emissivity", 0.38}}},
      {"radiation eps=0.9", "radiation", {{"radiation.emissivity", 0.9}}},
      {"ambient_drift 1 K/h", "ambient_drift", {{"ambient_drift.K_per_h", 1.0}}},
      {"camera_gain 1.1", "none", {{"camera_gain.factor", 1.1}}},
      {"convection h=10 + wall_heating C=800 G=0.3", "convection+wall_heating",
       {{"convection.h_W_m2K", 10.0}, {"wall_heating.heat_capacity_J_K", 800.0}, {"wall_heating.loss_W_K", 0.3}}},
  };
  FunctionMechanicsSource source(testing::PaperMechanics, "paper-scale stand-in mechanics");
  SolverForwardModel model(solver::SimulationConfig{}, &source, "lumped");
  std::ostringstream table;
  table << std::setprecision(3);
  table << "| case | seed | verdict | right first | parameter (truth) | within 2σ | gap shrunk % | held-out shrunk % "
           "| baseline RMSE K | after K | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  int passed = 0, total = 0;
  double max_wall = 0.0;
  for (const Case& c : cases) {
    int case_pass = 0;
    for (int seed = 1; seed <= seeds; ++seed) {
      solver::EffectsConfig fx;
      for (const auto& [k, v] : c.truth) SetEffectParameter(fx, k, v);
      SynthSpec spec;
      spec.seed = static_cast<std::uint64_t>(seed);
      const auto curves = SynthesizeCurves(spec, model, {}, fx, 0.25, nullptr);
      DiagnosisProblem problem;
      for (const auto& cv : curves) problem.data.push_back(MakeConditionData(cv, TargetsSpec{}));
      problem.model = &model;
      DiagnosisSummary s;
      Diagnose(DiagnosisOptions{}, problem, &s);
      max_wall = std::max(max_wall, s.wall_s);
      const bool right = s.verdict == c.expected;
      bool within = true, shrunk = true;
      std::ostringstream param;
      param << std::setprecision(3);
      double shrink = 0.0, hold = 0.0, after = s.baseline.rmse_K;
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
          for (const auto& [k, v] : c.truth) {
            for (const auto& p : r->params) {
              if (p.key != k) continue;
              const bool ok = std::abs(p.value - v) <= 2.0 * p.std;
              within = within && ok;
              param << p.key.substr(p.key.find('.') + 1) << " " << p.value << "±" << p.std << " (" << v << ") ";
            }
          }
        }
      } else {
        param << "-";
      }
      const bool pass = right && within && shrunk;
      case_pass += pass;
      passed += pass;
      ++total;
      table << "| " << c.name << " | " << seed << " | " << s.verdict << " | " << (right ? "yes" : "NO") << " | "
            << param.str() << " | " << (c.expected == "none" ? "-" : (within ? "yes" : "NO")) << " | "
            << (c.expected == "none" ? 0.0 : shrink) << " | " << (c.expected == "none" ? 0.0 : hold) << " | "
            << s.baseline.rmse_K << " | " << after << " | " << s.wall_s << " |\n";
    }
    std::cout << std::left << std::setw(46) << c.name << " passed " << case_pass << "/" << seeds << "\n";
  }
  std::cout << "\nscore " << passed << "/" << total << ", slowest diagnosis " << max_wall << " s\n\n" << table.str();
  if (!md_path.empty()) std::ofstream(md_path) << table.str();
  return 0;
}
