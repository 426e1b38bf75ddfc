// The diagnosis summary as JSON (its records, diagnose.h) and as a Markdown section, the names of
// the typed flags and verdicts, and the before/after curves diagnosis.json holds for the report.
#include <sstream>

#include <nlohmann/json.hpp>

#include "drumlab/core/errors.h"
#include "internal.h"

namespace drumlab::diagnosis {

namespace {

constexpr record::EnumName<FlagKind> kFlagNames[] = {
    {FlagKind::kFormNotDetermined, "form_not_determined"},
    {FlagKind::kNotIdentifiable, "not_identifiable"},
    {FlagKind::kCorrelated, "correlated"},
    {FlagKind::kOutsidePlausibleRange, "outside_plausible_range"},
    {FlagKind::kPointOutsidePlausibleRange, "point_outside_plausible_range"},
    {FlagKind::kAtSearchBound, "at_search_bound"},
    {FlagKind::kLambdaAtBound, "lambda_at_bound"},
    {FlagKind::kAbsorbedByLambda, "absorbed_by_lambda"},
};

constexpr record::EnumName<VerdictKind> kVerdictNames[] = {
    {VerdictKind::kEffect, "effect"},
    {VerdictKind::kNoGap, "no_gap"},
    {VerdictKind::kUnexplained, "unexplained"},
    {VerdictKind::kEnergy, "energy_bound"},
    {VerdictKind::kIndistinguishable, "indistinguishable"},
};

constexpr record::EnumName<ConditionReading> kReadingNames[] = {
    {ConditionReading::kCamera, "camera"},
    {ConditionReading::kCovered, "covered"},
    {ConditionReading::kThermocouple, "thermocouple"},
};

template <class E>
const char* NameOf(std::span<const record::EnumName<E>> names, E kind) {
  for (const auto& n : names)
    if (n.value == kind) return n.name;
  return "unknown";
}

}  // namespace

std::span<const record::EnumName<FlagKind>> EnumNames(FlagKind) { return kFlagNames; }
std::span<const record::EnumName<VerdictKind>> EnumNames(VerdictKind) { return kVerdictNames; }
const char* ToString(FlagKind kind) { return NameOf(EnumNames(kind), kind); }
const char* ToString(VerdictKind kind) { return NameOf(EnumNames(kind), kind); }
const char* ToString(ConditionReading reading) { return NameOf<ConditionReading>(kReadingNames, reading); }
ConditionReading ParseConditionReading(const std::string& text) {
  for (const auto& n : kReadingNames)
    if (text == n.name) return n.value;
  throw UsageError("unknown condition reading `" + text + "` (known: camera, covered, thermocouple)");
}

nlohmann::json DiagnosisSummary::ToJson() const { return record::ToJson(*this); }

std::map<std::string, BeforeAfterCurve> BeforeAfterCurves(const DiagnosisProblem& problem,
                                                          const DiagnosisSummary& summary) {
  // The verdict's model: its first member when it is a set (files before issue 28: the verdict).
  const std::string& best_effect = summary.members.empty() ? summary.verdict : summary.members.front().effect;
  const CandidateResult* winner = nullptr;
  for (const CandidateResult& c : summary.ranking) {
    if (c.effect == best_effect) winner = &c;
  }
  solver::EffectsConfig best = problem.baseline;
  if (winner != nullptr) {
    for (const FittedEffectParameter& p : winner->params) SetEffectParameter(best, p.key, p.value);
  }
  std::map<std::string, BeforeAfterCurve> curves;
  for (std::size_t index = 0; index < problem.data.size(); ++index) {
    const calibration::ConditionData& d = problem.data[index];
    BeforeAfterCurve c;
    c.time_s = d.condition.time_s;
    c.measured_K = d.rise_K;
    c.std_K = d.curve.std_K;
    calibration::Condition dense = d.condition;
    dense.time_s.clear();
    const double last_s = c.time_s.empty() ? 0.0 : c.time_s.back();
    for (int k = 0; k < kDenseModelPoints; ++k)
      dense.time_s.push_back(last_s * static_cast<double>(k) / (kDenseModelPoints - 1));
    c.model_time_s = dense.time_s;
    auto rise = [&](const calibration::Condition& at, const solver::EffectsConfig& effects, double lambda) {
      return problem.model->Evaluate(problem.theta, at, EffectsOf(problem, index, effects)).RiseAt(lambda);
    };
    c.baseline_K = rise(d.condition, problem.baseline, summary.baseline.lambda);
    c.baseline_model_K = rise(dense, problem.baseline, summary.baseline.lambda);
    if (winner != nullptr) {
      c.best_K = rise(d.condition, best, winner->lambda);
      c.best_model_K = rise(dense, best, winner->lambda);
      c.best_effect = winner->effect;
    }
    curves[d.condition.name] = std::move(c);
  }
  return curves;
}

std::string DiagnosisSummary::ToMarkdown() const {
  std::ostringstream o;
  o.precision(3);
  o << "## Sim-to-real gap diagnosis\n\n";
  o << "**Verdict: " << verdict << "** (" << ToString(verdict_kind) << ") — " << verdict_reason << "\n\n";
  if (!energy.empty()) {
    o << "Energy bound (heat stored at the last reading against the drum's dissipation and drive work):\n\n"
         "| condition | drive power [W] | dissipated at lambda = 1 [W] | stored heat [J] | lambda without loss | "
         "lambda required | share of the drive's work | exceeded |\n|---|---|---|---|---|---|---|---|\n";
    for (const EnergyBound& b : energy) {
      o << "| " << b.condition << " | " << b.drive_power_W << " | " << b.dissipated_power_W << " | " << b.stored_heat_J
        << " | " << b.lambda_lossless << " | " << b.lambda_required << " | " << 100.0 * b.drive_fraction << " % | "
        << (b.exceeded ? "yes" : "no") << " |\n";
    }
    o << "\n";
  }
  o << "Baseline (shared lambda " << baseline.lambda << "): RMSE " << baseline.rmse_K << " K, chi2 " << baseline.chi2
    << " over " << points << " points, held-out RMSE " << baseline.holdout_rmse_K << " K, lambda CV "
    << 100.0 * baseline.lambda_cv << " %.\n\n";
  o << "| condition | signature | chi2 | lambda alone | worst window [s] |\n|---|---|---|---|---|\n";
  for (std::size_t c = 0; c < where.size(); ++c) {
    o << "| " << where[c].condition << " | " << where[c].signature << " | " << where[c].chi2 << " | "
      << baseline.lambda_per_condition[c] << " | " << where[c].worst_window_start_s << "-" << where[c].worst_window_end_s
      << " |\n";
  }
  o << "\n| rank | effect | dAICc | RMSE [K] | held-out RMSE [K] | shrink % | parameters | flags |\n"
       "|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < ranking.size(); ++i) {
    const auto& r = ranking[i];
    o << "| " << i + 1 << " | " << r.effect << " | " << r.delta_aicc << " | " << r.rmse_K << " | " << r.holdout_rmse_K
      << " | " << r.shrink_percent << " | ";
    for (const auto& p : r.params) o << p.key << " = " << p.value << " ± " << p.std << "; ";
    o << " | ";
    for (const auto& f : r.flags) o << f.text << "; ";
    o << " |\n";
  }
  o << "\nSparse regression (second opinion): " << sparse_verdict << "\n\n";
  for (const auto& n : notes) o << "- " << n << "\n";
  if (!next_measurements.empty()) {
    o << "\nNext measurement (expected dAICc between " << next_measurements.front().candidates
      << ", the least over which of them is true; >= 10 is decisive):\n\n"
         "| measurement | what to do | expected dAICc | dAICc if each is true |\n|---|---|---|---|\n";
    for (const NextMeasurement& m : next_measurements) {
      o << "| " << m.measurement << " | " << m.description << " | ";
      if (m.feasible) {
        o << m.expected_delta_aicc << " | ";
        for (std::size_t i = 0; i < m.delta_aicc_if_true.size(); ++i) o << (i ? ", " : "") << m.delta_aicc_if_true[i];
      } else {
        o << "- | " << m.note;
      }
      o << " |\n";
    }
  }
  if (!next_measurement_text.empty()) o << "\n" << next_measurement_text << "\n";
  return o.str();
}

}  // namespace drumlab::diagnosis
