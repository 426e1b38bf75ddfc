// The diagnosis summary as JSON (diagnosis.json, read by the report) and as a Markdown section,
// and the text forms of the typed flags and verdicts.
#include <sstream>

#include <nlohmann/json.hpp>

#include "internal.h"

namespace drumlab::diagnosis {

const char* ToString(FlagKind kind) {
  switch (kind) {
    case FlagKind::kFormNotDetermined: return "form_not_determined";
    case FlagKind::kNotIdentifiable: return "not_identifiable";
    case FlagKind::kCorrelated: return "correlated";
    case FlagKind::kOutsidePlausibleRange: return "outside_plausible_range";
    case FlagKind::kPointOutsidePlausibleRange: return "point_outside_plausible_range";
    case FlagKind::kAtSearchBound: return "at_search_bound";
    case FlagKind::kLambdaAtBound: return "lambda_at_bound";
    case FlagKind::kAbsorbedByLambda: return "absorbed_by_lambda";
  }
  return "unknown";
}

const char* ToString(VerdictKind kind) {
  switch (kind) {
    case VerdictKind::kEffect: return "effect";
    case VerdictKind::kNoGap: return "no_gap";
    case VerdictKind::kUnexplained: return "unexplained";
    case VerdictKind::kEnergy: return "energy_bound";
  }
  return "unknown";
}

namespace {

nlohmann::json CandidateJson(const CandidateResult& r, const std::vector<std::string>& conditions) {
  nlohmann::json j;
  j["effect"] = r.effect;
  j["delta_aicc"] = r.delta_aicc;
  j["aicc"] = r.aicc;
  j["akaike_weight"] = r.akaike_weight;
  j["holdout_rmse_K"] = r.holdout_rmse_K;
  j["rmse_K"] = r.rmse_K;
  j["chi2"] = r.chi2;
  j["shrink_percent"] = r.shrink_percent;
  j["rmse_shrink_percent"] = r.rmse_shrink_percent;
  j["holdout_shrink_percent"] = r.holdout_shrink_percent;
  j["gap_sigma"] = r.gap_sigma;
  j["smooth_chi2"] = r.smooth_chi2;
  j["holdout_smooth_chi2"] = r.holdout_smooth_chi2;
  j["holdout_chi2"] = r.holdout_chi2;
  j["holdout_gap_sigma"] = r.holdout_gap_sigma;
  j["chi2_lambda_per_condition"] = r.chi2_lambda_per_condition;
  j["lambda_homogeneity_p"] = r.lambda_homogeneity_p;
  nlohmann::json params = nlohmann::json::object();
  for (const auto& p : r.params) {
    params[p.key] = {{"value", p.value}, {"std", p.std}};
    if (p.log_scale) params[p.key]["std_ln"] = p.std_ln;
    params[p.key]["interval_2sigma"] = {p.lower_2sigma, p.upper_2sigma};
  }
  j["params"] = params;
  j["lambda"] = r.lambda;
  j["lambda_std"] = r.lambda_std;
  j["lambda_cv"] = r.lambda_cv;
  nlohmann::json per = nlohmann::json::object();
  for (std::size_t c = 0; c < conditions.size() && c < r.rmse_per_condition.size(); ++c) {
    per[conditions[c]] = {{"rmse_K", r.rmse_per_condition[c]},
                          {"chi2", r.chi2_per_condition[c]},
                          {"lambda", r.lambda_per_condition[c]},
                          {"holdout_rmse_K", c < r.holdout_rmse_per_condition.size() ? r.holdout_rmse_per_condition[c]
                                                                                      : 0.0}};
  }
  j["per_condition"] = per;
  j["plausible"] = r.plausible;
  j["point_plausible"] = r.point_plausible;
  j["identifiable"] = r.identifiable;
  nlohmann::json flags = nlohmann::json::array(), kinds = nlohmann::json::array();
  for (const CandidateFlag& f : r.flags) flags.push_back(f.text), kinds.push_back(ToString(f.kind));
  j["flags"] = flags;
  j["flag_kinds"] = kinds;
  j["evaluations"] = r.evaluations;
  if (!r.convection_model.empty()) j["convection_model"] = r.convection_model;
  return j;
}

}  // namespace

nlohmann::json DiagnosisSummary::ToJson() const {
  nlohmann::json j;
  j["conditions"] = conditions;
  j["points"] = points;
  nlohmann::json base;
  nlohmann::json rmse = nlohmann::json::object(), chi2 = nlohmann::json::object(), lam = nlohmann::json::object();
  for (std::size_t c = 0; c < conditions.size(); ++c) {
    rmse[conditions[c]] = baseline.rmse_per_condition[c];
    chi2[conditions[c]] = baseline.chi2_per_condition[c];
    lam[conditions[c]] = baseline_lambda_per_condition[c];
  }
  base["rmse_K"] = rmse;
  base["chi2"] = chi2;
  base["lambda"] = lam;
  base["lambda_shared"] = baseline.lambda;
  base["lambda_shared_std"] = baseline.lambda_std;
  base["lambda_cv"] = baseline_lambda_cv;
  base["rmse_total_K"] = baseline.rmse_K;
  base["chi2_total"] = baseline.chi2;
  base["aicc"] = baseline.aicc;
  base["holdout_rmse_K"] = baseline.holdout_rmse_K;
  base["noise_rms_K"] = noise_rms_K;
  base["gap_sigma"] = baseline.gap_sigma;
  base["holdout_chi2"] = baseline.holdout_chi2;
  base["holdout_gap_sigma"] = baseline.holdout_gap_sigma;
  base["smooth_chi2"] = baseline.smooth_chi2;
  base["holdout_smooth_chi2"] = baseline.holdout_smooth_chi2;
  nlohmann::json hold = nlohmann::json::object();
  for (std::size_t c = 0; c < conditions.size() && c < baseline.holdout_rmse_per_condition.size(); ++c) {
    hold[conditions[c]] = baseline.holdout_rmse_per_condition[c];
  }
  base["holdout_rmse_per_condition_K"] = hold;
  j["baseline"] = base;
  nlohmann::json where_j = nlohmann::json::object();
  for (const auto& w : where) {
    where_j[w.condition] = {{"signature", w.signature},
                            {"worst_window_s", {w.worst_window_start_s, w.worst_window_end_s}},
                            {"worst_window_rms_sigma", w.worst_window_rms_sigma},
                            {"chi2", w.chi2},
                            {"points", w.points},
                            {"p_value", w.chi2_p_value},
                            {"z_source", w.z_source},
                            {"z_curvature", w.z_curvature}};
  }
  j["where"] = where_j;
  nlohmann::json ranking_j = nlohmann::json::array();
  for (const auto& r : ranking) ranking_j.push_back(CandidateJson(r, conditions));
  j["ranking"] = ranking_j;
  j["verdict"] = verdict;
  j["verdict_kind"] = ToString(verdict_kind);
  j["verdict_reason"] = verdict_reason;
  if (!partial.empty()) j["partial"] = {{"effect", partial}, {"shrink_percent", partial_shrink_percent}};
  j["signature"] = {{"conditions", signature.conditions},
                    {"timing", signature.timing},
                    {"kind", signature.kind},
                    {"chi2_shared_lambda", signature.chi2_shared_lambda},
                    {"chi2_lambda_per_condition", signature.chi2_lambda_per_condition},
                    {"lambda_per_condition", signature.lambda_per_condition},
                    {"lambda_cv", signature.lambda_cv},
                    {"text", signature.text}};
  nlohmann::json energy_j = nlohmann::json::array();
  for (const EnergyBound& b : energy) {
    energy_j.push_back({{"condition", b.condition},
                        {"drive_power_W", b.drive_power_W},
                        {"dissipated_power_W", b.dissipated_power_W},
                        {"heat_capacity_J_K", b.heat_capacity_J_K},
                        {"stored_heat_J", b.stored_heat_J},
                        {"lambda_lossless", b.lambda_lossless},
                        {"lambda_required", b.lambda_required},
                        {"drive_fraction", b.drive_fraction},
                        {"exceeded", b.exceeded}});
  }
  j["energy_bound"] = energy_j;
  j["detectable_gap_sigma"] = detectable_gap_sigma;
  j["detectable_gap_K"] = detectable_gap_K;
  nlohmann::json sparse_j = nlohmann::json::array();
  for (const auto& t : sparse) {
    sparse_j.push_back({{"term", t.term}, {"effect", t.effect}, {"coefficient", t.coefficient}, {"std", t.std},
                        {"active", t.active}});
  }
  j["sparse_regression"] = {{"terms", sparse_j}, {"verdict", sparse_verdict}};
  j["notes"] = notes;
  j["evaluations"] = evaluations;
  j["wall_s"] = wall_s;
  return j;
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
    << 100.0 * baseline_lambda_cv << " %.\n\n";
  o << "| condition | signature | chi2 | lambda alone | worst window [s] |\n|---|---|---|---|---|\n";
  for (std::size_t c = 0; c < where.size(); ++c) {
    o << "| " << where[c].condition << " | " << where[c].signature << " | " << where[c].chi2 << " | "
      << baseline_lambda_per_condition[c] << " | " << where[c].worst_window_start_s << "-" << where[c].worst_window_end_s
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
  return o.str();
}

}  // namespace drumlab::diagnosis
