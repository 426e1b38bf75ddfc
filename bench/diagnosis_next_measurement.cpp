// Next-measurement benchmark (issue 28 item 3): on withheld cases whose verdict is a set (fixed-h
// convection just below its plausible range and radiation near a black body give the same curves),
// the measurement the diagnosis proposes first is synthesised from the truth, with its own noise,
// the diagnosis is rerun with it, and the set must collapse to the truth (floor 80 %).
//
// Stand-in mechanics (tests/calibration/paper_mechanics.h) in the solver's lumped thermal mode, the
// five paper conditions, five repeats, readings every five minutes, λ = 0.25: the setting of the
// diagnosis tests and of calibration_withheld_bench --mechanics standin, so it runs in minutes.
//
//   diagnosis_next_measurement_bench [--seeds N] [--out table.md]
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "drumlab/calibration/solver_model.h"
#include "drumlab/calibration/synth.h"
#include "drumlab/core/files.h"
#include "drumlab/diagnosis/diagnose.h"
#include "drumlab/solver/effects.h"
#include "paper_mechanics.h"

namespace {

using namespace drumlab;
using namespace drumlab::calibration;
using namespace drumlab::diagnosis;

constexpr double kLambda = 0.25;

struct Case {
  std::string name, truth_effect, key;
  double value;
};

// The curves of `planned` measured on the truth (its own reading, noise and seed).
ConditionData Measure(const PlannedCurve& planned, ForwardModel& model, const solver::EffectsConfig& truth,
                      std::uint64_t seed) {
  SynthSpec spec;
  spec.rpm = {planned.rpm};
  spec.particles = {static_cast<double>(planned.particles)};
  spec.times_s.clear();
  for (int k = 0; k * planned.every_s <= planned.end_s * (1.0 + 1e-9); ++k) spec.times_s.push_back(k * planned.every_s);
  spec.seed = seed;
  const ConditionReading reading = ParseConditionReading(planned.reading);
  if (reading == ConditionReading::kThermocouple) spec.noise_K = 0.1;
  const auto curves = SynthesizeCurves(spec, model, {}, AsRead(truth, reading), kLambda, nullptr);
  return MakeConditionData(curves.front(), TargetsSpec{}, planned.condition);
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 5;
  int first_case = 0;
  std::string out;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--seeds") seeds = std::atoi(argv[i + 1]);
    else if (a == "--out") out = argv[i + 1];
    else if (a == "--first-case") first_case = std::atoi(argv[i + 1]);
    else { std::cerr << "unknown option " << a << "\n"; return 2; }
  }
  // Truths inside the plausible ranges (docs/effects.md): fixed h at the conduction limit's margin,
  // where radiation needs ε just above 1 and its interval reaches 1, and radiation near a black
  // body, where convection needs h just under 7 and its interval reaches 7.
  const std::vector<Case> cases = {{"convection h=7", "convection", "convection.h_W_m2K", 7.0},
                                   {"convection h=7.5", "convection", "convection.h_W_m2K", 7.5},
                                   {"radiation eps=0.9", "radiation", "radiation.emissivity", 0.9},
                                   {"radiation eps=0.95", "radiation", "radiation.emissivity", 0.95},
                                   {"radiation eps=1", "radiation", "radiation.emissivity", 1.0}};
  FunctionMechanicsSource source(testing::PaperMechanics, "paper stand-in");
  SolverForwardModel model(solver::SimulationConfig{}, &source, "lumped");
  std::ostringstream rows;
  int sets = 0, collapsed = 0;
  for (std::size_t ci = static_cast<std::size_t>(first_case); ci < cases.size(); ++ci) {
    const Case& c = cases[ci];
    for (int seed = 1; seed <= seeds; ++seed) {
      solver::EffectsConfig truth;
      SetEffectParameter(truth, c.key, c.value);
      SynthSpec spec;
      spec.seed = static_cast<std::uint64_t>(seed);
      DiagnosisProblem problem;
      for (const auto& curve : SynthesizeCurves(spec, model, {}, truth, kLambda, nullptr))
        problem.data.push_back(MakeConditionData(curve, TargetsSpec{}));
      problem.model = &model;
      DiagnosisSummary before;
      Diagnose(DiagnosisOptions{}, problem, &before);
      rows << "| " << c.name << " | " << seed << " | " << before.verdict << " | ";
      const NextMeasurement* top = nullptr;
      for (const NextMeasurement& m : before.next_measurements)
        if (!top && m.feasible && m.measurement != "none") top = &m;
      if (before.verdict_kind != VerdictKind::kIndistinguishable || top == nullptr) {
        rows << "- | - | - | not a set |\n";
        continue;
      }
      ++sets;
      // The measurement made on the truth, with its noise, and the diagnosis rerun with it.
      DiagnosisProblem more = problem;
      if (top->replaces) more.data.clear();
      more.readings.assign(more.data.size(), ConditionReading::kCamera);
      std::uint64_t next_seed = 1000u + static_cast<std::uint64_t>(seed);
      for (const PlannedCurve& p : top->curves) {
        more.data.push_back(Measure(p, model, truth, next_seed++));
        more.readings.push_back(ParseConditionReading(p.reading));
      }
      std::mt19937_64 rng(next_seed);
      std::normal_distribution<double> normal(0.0, 1.0);
      if (top->lambda_observed_std_relative > 0.0) {
        more.lambda_observed = kLambda * (1.0 + top->lambda_observed_std_relative * normal(rng));
        more.lambda_observed_std = top->lambda_observed_std_relative * kLambda;
      }
      if (top->drift_observed_std_K_h > 0.0) {
        more.drift_observed_K_h = solver::AmbientDriftRate_K_s(truth) * 3600.0 + top->drift_observed_std_K_h * normal(rng);
        more.drift_observed_std_K_h = top->drift_observed_std_K_h;
      }
      DiagnosisSummary after;
      Diagnose(DiagnosisOptions{}, more, &after);
      const bool right = after.verdict == c.truth_effect;
      collapsed += right;
      rows << top->measurement << " | " << top->expected_delta_aicc << " | " << after.verdict << " | "
           << (right ? "collapsed to the truth" : "NO") << " |\n";
      std::cerr << c.name << " seed " << seed << ": " << before.verdict << " -> " << top->measurement << " -> "
                << after.verdict << (right ? "" : " (" + after.verdict_reason + ")") << "\n";
    }
  }
  std::ostringstream table;
  table << "### Set verdicts collapsed by the proposed measurement: " << collapsed << "/" << sets << " ("
        << (sets ? 100.0 * collapsed / sets : 0.0) << " %, floor 80 %)\n\n"
        << "| case (truth) | seed | verdict | proposed measurement | expected dAICc | verdict with it | result |\n"
        << "|---|---|---|---|---|---|---|\n"
        << rows.str();
  std::cout << table.str();
  if (!out.empty()) WriteFileAtomically(out, table.str());
  return sets > 0 && collapsed >= 0.8 * sets ? 0 : 1;
}
