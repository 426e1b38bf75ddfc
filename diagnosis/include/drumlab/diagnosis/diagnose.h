// Sim-to-real gap diagnosis (issue 7): where the calibrated baseline misses the data, which
// unmodelled effect explains it, and how far the gap shrinks when that effect is added. Its own
// module above calibration (issue 17 item 1); the sources are split by job (docs/diagnosis.md).
//
// Everything runs on the stored mechanics of one θ: the forward model is asked for the λ-free
// response with different EffectsConfig, never for a new drum run per candidate.
//
//   DiagnosisProblem problem{data, theta, baseline_effects, &model, lambda_bounds};
//   DiagnosisOptions options = DiagnosisOptionsFromJob(job);
//   DiagnosisSummary summary;
//   Diagnose(options, problem, &summary);
//   record::WriteJsonFile(out / "diagnosis.json", DiagnosisFile{summary, ...});
//
// Every result struct here is a record (core/record.h): diagnosis.json is written and read
// through these Visit descriptions, by `drumlab diagnose`, the report and `drumlab reproduce`.
#ifndef DRUMLAB_DIAGNOSIS_DIAGNOSE_H_
#define DRUMLAB_DIAGNOSIS_DIAGNOSE_H_

#include <functional>
#include <limits>
#include <map>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/forward_model.h"
#include "drumlab/calibration/job.h"
#include "drumlab/core/record.h"
#include "drumlab/core/run_info.h"
#include "drumlab/solver/effects.h"

namespace drumlab::diagnosis {

// The default candidate effects (solver::DefaultCandidateEffects(): every registered effect in
// drumlab/solver/effects/registry.h with parameters, less those left out of the default list);
// each effect's file gives its fitted parameters (keys under effects.<name>) and their ranges.
// Any registered effect with parameters may be named in DiagnosisOptions::candidates.
const std::vector<std::string>& CandidateEffects();

struct DiagnosisOptions {
  std::vector<std::string> candidates = CandidateEffects();
  bool pairs = true;
  int max_evaluations_per_fit = 300;
  double min_delta_aicc = 10.0;
  double min_holdout_gain = 0.3;
  // A candidate is the verdict only when it explains the gap: it removes at least this share of
  // it, its fit is not rejected, no parameter sits at a search bound and the conditions then
  // agree on λ; otherwise the gap is "unexplained" and the candidate is named as partial.
  double min_gap_shrink = 0.7;
  // Candidates the data do not separate: within tie_delta_aicc in AICc (Burnham & Anderson 2002
  // §2.6: ΔAIC < 2 has "substantial support"), or whose fitted curves differ by less than the
  // noise (whitened squared distance below tie_curve_chi2 over all readings). The verdict is then
  // the set of them (VerdictKind::kIndistinguishable).
  double tie_delta_aicc = 2.0;
  double tie_curve_chi2 = 1.0;
  // The next measurement (next_measurement.cpp): rank the feasible measurements by how well they
  // would separate the candidates left in the verdict. New conditions tried for another speed and
  // another fill (each at the other's most common value).
  bool next_measurement = true;
  std::vector<double> next_rpm = {5.0, 75.0};
  std::vector<int> next_particles = {300, 1000};
  int threads = 2;
  std::string Validate() const;
};
DiagnosisOptions DiagnosisOptionsFromJob(const calibration::Job& job);

// A Gaussian prior of a fitted parameter, as a datum: ((value − prior) / std)² is added to χ².
struct ParameterPrior {
  std::string key;  // "radiation.emissivity"
  double value = 0.0;
  double std = 0.0;
  std::string source;  // where it comes from, for the reason and the report
};

// The priors of every effect parameter that is the bed surface's emissivity (the effect header's
// kCameraEmissivityParameter: radiation's), from the emissivity the camera conversion used.
std::vector<ParameterPrior> CameraEmissivityPriors(double emissivity, double std, const std::string& source);

// How a condition's curve is read: by the camera; by the camera with the mesh front covered by an
// IR-transparent film (no air exchange: the effects with kAirExchange are off); or by a
// thermocouple in the bed (the effects with kCameraReading, the camera's gain, are off).
enum class ConditionReading { kCamera, kCovered, kThermocouple };
const char* ToString(ConditionReading reading);
ConditionReading ParseConditionReading(const std::string& text);  // UsageError naming the known ones
// The effects as a curve read that way sees them.
solver::EffectsConfig AsRead(solver::EffectsConfig effects, ConditionReading reading);

struct DiagnosisProblem {
  std::vector<calibration::ConditionData> data;
  calibration::MechanicalParameters theta;  // the calibrated mechanics (stored)
  solver::EffectsConfig baseline;           // the calibrated model's effects (usually all off)
  calibration::ForwardModel* model = nullptr;
  double lambda_lower = 0.0;
  double lambda_upper = 1.0;
  std::vector<ParameterPrior> priors;  // usually CameraEmissivityPriors of the job's camera
  std::vector<ConditionReading> readings;  // per condition of `data`; empty = all by the camera
  // Direct observations beside the curves (NaN = none): λ from the drive torque, which pins the
  // bed's dissipation, and the room's drift from a logged room temperature.
  double lambda_observed = std::numeric_limits<double>::quiet_NaN();
  double lambda_observed_std = 0.0;
  double drift_observed_K_h = std::numeric_limits<double>::quiet_NaN();
  double drift_observed_std_K_h = 0.0;
  // Whether the model can evaluate a condition not in `data` without a new drum run (a stored
  // window); null = every condition (analytic mechanics). The next measurement tries another
  // speed or fill only where it can.
  std::function<bool(const calibration::Condition&)> can_evaluate;
};

struct FittedEffectParameter {
  std::string key;  // e.g. "convection.h_W_m2K"
  double value = 0.0;
  double std = 0.0;  // from the Jacobian of the weighted residuals (λ included); ∞ when not identifiable
  bool log_scale = false;  // fitted in ln(value): the interval is value·exp(±std_ln), std = value·std_ln
  double std_ln = 0.0;
  // Profile-likelihood 2σ interval (Δχ² = 4 with the other parameters and λ refitted): holds at a
  // bound and along curved valleys where the Jacobian σ does not; a search bound when open.
  double lower_2sigma = 0.0, upper_2sigma = 0.0;
  double lower = 0.0, upper = 0.0;  // search range
  double plausible_lo = 0.0, plausible_hi = 0.0;  // physical range (docs/effects.md gives the sources)
  double prior_value = 0.0, prior_std = 0.0;      // ParameterPrior; std 0 = none

  template <class V>
  void Visit(V& v) {
    v.Field("key", key);
    v.Field("value", value);
    v.Field("std", std);
    v.Field("log_scale", log_scale);
    v.Field("std_ln", std_ln);
    v.Field("lower_2sigma", lower_2sigma);
    v.Field("upper_2sigma", upper_2sigma);
    v.Field("lower", lower);
    v.Field("upper", upper);
    v.Optional("plausible_lo", plausible_lo);  // files before issue 28 leave these out
    v.Optional("plausible_hi", plausible_hi);
    v.Optional("prior_value", prior_value);
    v.Optional("prior_std", prior_std);
  }
  bool operator==(const FittedEffectParameter&) const = default;
};

// What a candidate's fit says about it, as a kind the verdict rules test and a text for people.
enum class FlagKind {
  kFormNotDetermined,          // convection: the other form fits about as well
  kNotIdentifiable,            // singular Jacobian jointly with λ
  kCorrelated,                 // two parameters determined only as a combination
  kOutsidePlausibleRange,      // the whole 2σ interval lies outside the physical range
  kPointOutsidePlausibleRange, // the estimate does, its interval reaches into the range
  kAtSearchBound,              // a parameter at the bound of its search range
  kLambdaAtBound,
  kAbsorbedByLambda,           // camera gain: multiplies the rise exactly as λ does
};
const char* ToString(FlagKind kind);
std::span<const record::EnumName<FlagKind>> EnumNames(FlagKind);  // the names diagnosis.json stores

struct CandidateFlag {
  FlagKind kind = FlagKind::kNotIdentifiable;
  std::string text;

  template <class V>
  void Visit(V& v) {
    v.Field("kind", kind);
    v.Field("text", text);
  }
  bool operator==(const CandidateFlag&) const = default;
};

struct CandidateResult {
  std::string effect;  // "convection" or "convection+wall_heating"
  // The form convection was fitted in, the better of "fixed" (h, key convection.h_W_m2K) and
  // "ranz_marshall" (h from each particle's speed, key convection.exposed_fraction); empty when
  // the candidate has no convection.
  std::string convection_model;
  std::vector<FittedEffectParameter> params;
  double lambda = 0.0;     // shared λ refitted with the effect
  double lambda_std = 0.0;
  std::vector<double> lambda_per_condition;  // per-condition λ with the effect's parameters
  double lambda_cv = 0.0;                    // their coefficient of variation
  // χ² with one λ per condition and the effect's parameters held, and the p-value of the gain
  // over one shared λ (χ² with conditions − 1 degrees of freedom): small = the conditions still
  // disagree on λ, a dependency across conditions the effect does not produce.
  double chi2_lambda_per_condition = 0.0;
  double lambda_homogeneity_p = 1.0;
  double chi2 = 0.0;     // includes prior_chi2
  double prior_chi2 = 0.0;  // the priors' part of chi2 (ParameterPrior)
  std::vector<double> chi2_per_condition;
  std::vector<double> rmse_per_condition;
  double rmse_K = 0.0;
  double aicc = 0.0;
  double delta_aicc = 0.0;  // AICc - AICc(baseline): negative = better than the baseline
  double akaike_weight = 0.0;
  double holdout_rmse_K = 0.0;  // leave one condition out
  std::vector<double> holdout_rmse_per_condition;
  double holdout_chi2 = 0.0;  // whitened χ² of the held-out predictions
  // The part of χ² in the smooth time shapes τ, τ², τ³ of each condition (m = 3 per condition):
  // where a systematic gap lies, with a noise floor that scatters by √(2m) instead of √(2n).
  double smooth_chi2 = 0.0;
  double holdout_smooth_chi2 = 0.0;
  // Gap = √max(0, smooth χ² − floor) in units of σ, floor m − k fitted (m held out); shrink = the
  // share of the baseline's gap removed.
  double gap_sigma = 0.0;
  double holdout_gap_sigma = 0.0;
  double shrink_percent = 0.0;
  double rmse_shrink_percent = 0.0;     // plain RMSE reduction vs the baseline
  double holdout_shrink_percent = 0.0;  // held-out gap removed
  bool plausible = true;        // every parameter's 2σ interval reaches its physical range
  bool point_plausible = true;  // ... and every point estimate lies inside it
  bool identifiable = true;  // false for camera_gain (absorbed by λ)
  std::vector<CandidateFlag> flags;
  int evaluations = 0;
  bool Has(FlagKind kind) const;

  // The baseline is written with this record too, so a key has one meaning for every model. The
  // per-condition vectors are one list of rows in the order of DiagnosisSummary::conditions
  // (held-out values absent with fewer than two conditions).
  template <class V>
  void Visit(V& v) {
    v.Field("effect", effect);
    v.Optional("convection_model", convection_model);  // older files leave it out when empty
    v.Field("params", params);
    v.Field("lambda", lambda);
    v.Field("lambda_std", lambda_std);
    v.Field("lambda_cv", lambda_cv);
    v.Field("chi2_lambda_per_condition", chi2_lambda_per_condition);
    v.Field("lambda_homogeneity_p", lambda_homogeneity_p);
    v.Field("chi2", chi2);
    v.Optional("prior_chi2", prior_chi2);
    v.Field("rmse_K", rmse_K);
    v.Field("aicc", aicc);
    v.Field("delta_aicc", delta_aicc);
    v.Field("akaike_weight", akaike_weight);
    v.Field("holdout_rmse_K", holdout_rmse_K);
    v.Field("holdout_chi2", holdout_chi2);
    v.Field("smooth_chi2", smooth_chi2);
    v.Field("holdout_smooth_chi2", holdout_smooth_chi2);
    v.Field("gap_sigma", gap_sigma);
    v.Field("holdout_gap_sigma", holdout_gap_sigma);
    v.Field("shrink_percent", shrink_percent);
    v.Field("rmse_shrink_percent", rmse_shrink_percent);
    v.Field("holdout_shrink_percent", holdout_shrink_percent);
    v.Field("plausible", plausible);
    v.Field("point_plausible", point_plausible);
    v.Field("identifiable", identifiable);
    v.Field("flags", flags);
    v.Field("evaluations", evaluations);
    v.Columns("per_condition", record::Column("rmse_K", rmse_per_condition), record::Column("chi2", chi2_per_condition),
              record::Column("lambda", lambda_per_condition),
              record::OptionalColumn("holdout_rmse_K", holdout_rmse_per_condition));
  }
  bool operator==(const CandidateResult&) const = default;
};

struct ConditionWhere {
  std::string condition;
  std::string signature;  // "early_slope", "curvature_asymptote", "late_drift", "consistent"
  double chi2 = 0.0;
  int points = 0;
  double chi2_p_value = 1.0;
  double z_source = 0.0, z_curvature = 0.0;  // significance of the two residual templates
  double worst_window_start_s = 0.0, worst_window_end_s = 0.0;
  double worst_window_rms_sigma = 0.0;  // RMS of residual/σ in the worst window

  template <class V>
  void Visit(V& v) {
    v.Field("condition", condition);
    v.Field("signature", signature);
    v.Field("chi2", chi2);
    v.Field("points", points);
    v.Field("p_value", chi2_p_value);
    v.Field("z_source", z_source);
    v.Field("z_curvature", z_curvature);
    v.Field("worst_window_start_s", worst_window_start_s);
    v.Field("worst_window_end_s", worst_window_end_s);
    v.Field("worst_window_rms_sigma", worst_window_rms_sigma);
  }
  bool operator==(const ConditionWhere&) const = default;
};

struct SparseTerm {
  std::string term;
  std::string effect;
  double coefficient = 0.0;
  double std = 0.0;
  bool active = false;

  template <class V>
  void Visit(V& v) {
    v.Field("term", term);
    v.Field("effect", effect);
    v.Field("coefficient", coefficient);
    v.Field("std", std);
    v.Field("active", active);
  }
  bool operator==(const SparseTerm&) const = default;
};

// Why the verdict is what it is; the report and the benchmarks read this, not the reason's text.
enum class VerdictKind {
  kEffect,       // a candidate (or a pair) explains the gap
  kNoGap,        // the baseline is within the measured spread: nothing to explain, or too small to see
  kUnexplained,  // a gap exists and no candidate explains it (the residual's signature says how it looks)
  kEnergy,       // the measured heating needs more heat than the drive delivers: mechanics or measurement
  // Several candidates explain the gap and the data do not separate them (DiagnosisOptions::
  // tie_delta_aicc, tie_curve_chi2): the verdict is the set, "convection|radiation".
  kIndistinguishable,
};
const char* ToString(VerdictKind kind);
std::span<const record::EnumName<VerdictKind>> EnumNames(VerdictKind);  // the names diagnosis.json stores

// The energy bound of one condition: how much of the bed's dissipation (λ) and of the drive's work
// the measured curve requires. The stored heat C·ΔT at the last reading is a lower bound of the
// heat generated (every loss only adds to it).
struct EnergyBound {
  std::string condition;
  double drive_power_W = 0.0;       // work the drive does on the bed per second (stored mechanics)
  double dissipated_power_W = 0.0;  // dissipated into the bed at λ = 1
  double heat_capacity_J_K = 0.0;
  double stored_heat_J = 0.0;       // C · measured rise at the last reading
  double lambda_lossless = 0.0;     // stored heat / (P_dissipated · t): the least λ with no loss at all
  double lambda_required = 0.0;     // λ of this condition alone in the baseline (its losses included), unbounded
  double drive_fraction = 0.0;      // stored heat / (P_drive · t)
  bool exceeded = false;            // λ_required > 1 or drive_fraction > 1

  template <class V>
  void Visit(V& v) {
    v.Field("condition", condition);
    v.Field("drive_power_W", drive_power_W);
    v.Field("dissipated_power_W", dissipated_power_W);
    v.Field("heat_capacity_J_K", heat_capacity_J_K);
    v.Field("stored_heat_J", stored_heat_J);
    v.Field("lambda_lossless", lambda_lossless);
    v.Field("lambda_required", lambda_required);
    v.Field("drive_fraction", drive_fraction);
    v.Field("exceeded", exceeded);
  }
  bool operator==(const EnergyBound&) const = default;
};

// How the baseline's residual looks, for a gap no candidate explains.
struct ResidualSignature {
  std::vector<std::string> conditions;  // conditions whose misfit is significant (p < 0.01)
  std::string timing;                   // "early", "late", "curvature", "mixed" or "none"
  // "scale": one λ per condition removes the misfit (the conditions disagree on λ, the shapes are
  // right); "shape": it does not; "mixed": it removes more than half of the excess only.
  std::string kind;
  double chi2_shared_lambda = 0.0;      // whitened, one λ for all conditions
  double chi2_lambda_per_condition = 0.0;
  std::vector<double> lambda_per_condition;  // unbounded, one per condition
  double lambda_cv = 0.0;
  std::string text;                     // one sentence for the reason and the report

  template <class V>
  void Visit(V& v) {
    v.Field("conditions", conditions);
    v.Field("timing", timing);
    v.Field("kind", kind);
    v.Field("chi2_shared_lambda", chi2_shared_lambda);
    v.Field("chi2_lambda_per_condition", chi2_lambda_per_condition);
    v.Field("lambda_per_condition", lambda_per_condition);
    v.Field("lambda_cv", lambda_cv);
    v.Field("text", text);
  }
  bool operator==(const ResidualSignature&) const = default;
};

// One candidate of the verdict: the effect with its fit, so that a set verdict states each member's
// parameter, interval and plausibility.
struct VerdictMember {
  std::string effect;
  std::string convection_model;
  std::vector<FittedEffectParameter> params;
  double delta_aicc = 0.0;
  bool plausible = true, point_plausible = true;
  std::string text;  // "radiation: emissivity = 0.98 [0.8, 1.1], plausible [0.02, 1]"

  template <class V>
  void Visit(V& v) {
    v.Field("effect", effect);
    v.Optional("convection_model", convection_model);
    v.Field("params", params);
    v.Field("delta_aicc", delta_aicc);
    v.Field("plausible", plausible);
    v.Field("point_plausible", point_plausible);
    v.Field("text", text);
  }
  bool operator==(const VerdictMember&) const = default;
};

// One feasible additional measurement and how well it would tell the verdict's candidates apart:
// simulated with each fitted model as the truth (noise-free data on the augmented design, the
// measurement's noise in the covariance), every other candidate refitted to it. The expected
// ΔAICc is the smallest over the ordered pairs (whichever candidate is true, the others lose at
// least this much); ≥ 10 is decisive.
// A curve a measurement adds (or, `replaces`, measures anew instead of the existing ones).
struct PlannedCurve {
  std::string condition;
  double rpm = 0.0;
  int particles = 0;
  std::string reading = "camera";  // ToString(ConditionReading)
  double every_s = 0.0, end_s = 0.0;

  template <class V>
  void Visit(V& v) {
    v.Field("condition", condition);
    v.Field("rpm", rpm);
    v.Field("particles", particles);
    v.Field("reading", reading);
    v.Field("every_s", every_s);
    v.Field("end_s", end_s);
  }
  bool operator==(const PlannedCurve&) const = default;
};

struct NextMeasurement {
  std::string measurement;  // "covered_front", "speed", "fill", "longer", "every_60s", "thermocouple", "torque", "room_logged", "none"
  std::string description;  // what to do, with the noise assumed
  std::string candidates;   // the set it separates, "convection|radiation"
  double expected_delta_aicc = 0.0;
  std::vector<double> delta_aicc_if_true;  // per candidate (in `candidates` order) as the truth
  bool feasible = true;     // false: the model cannot simulate it here (why in `note`)
  std::string note;
  std::vector<PlannedCurve> curves;  // the curves it adds
  bool replaces = false;             // they replace the existing curves (a longer or denser reading)
  double lambda_observed_std_relative = 0.0;  // the torque's λ observation, relative σ (0 = none)
  double drift_observed_std_K_h = 0.0;        // the room logger's drift observation (0 = none)

  template <class V>
  void Visit(V& v) {
    v.Field("measurement", measurement);
    v.Field("description", description);
    v.Field("candidates", candidates);
    v.Field("expected_delta_aicc", expected_delta_aicc);
    v.Field("delta_aicc_if_true", delta_aicc_if_true);
    v.Field("feasible", feasible);
    v.Field("note", note);
    v.Field("curves", curves);
    v.Field("replaces", replaces);
    v.Field("lambda_observed_std_relative", lambda_observed_std_relative);
    v.Field("drift_observed_std_K_h", drift_observed_std_K_h);
  }
  bool operator==(const NextMeasurement&) const = default;
};

struct DiagnosisSummary {
  std::vector<std::string> conditions;
  CandidateResult baseline;  // the model as calibrated, shared λ (effect "baseline")
  std::vector<ConditionWhere> where;
  std::vector<CandidateResult> ranking;  // sorted by AICc
  std::string verdict;                   // effect, "a+b", or "none"
  VerdictKind verdict_kind = VerdictKind::kNoGap;
  std::string verdict_reason;
  // The candidate that removes the most of an unexplained gap (kUnexplained only; never the
  // verdict: it leaves a significant misfit), and how much of the gap it removes.
  std::string partial;  // empty when there is none
  double partial_shrink_percent = 0.0;
  // The candidates of the verdict (one for an effect or a pair, several when indistinguishable),
  // in the verdict's order; the ranking's first rows are these.
  std::vector<VerdictMember> members;
  // The feasible additional measurements, best separating first, and the sentence that ends the
  // report's diagnosis section ("to tell X from Y: do Z (expected ΔAICc …)"); empty when the
  // verdict leaves nothing to separate.
  std::vector<NextMeasurement> next_measurements;
  std::string next_measurement_text;
  ResidualSignature signature;
  std::vector<EnergyBound> energy;  // empty when the model does not give drive power and heat capacity
  // The smallest smooth gap these data would detect (p = 0.01), in σ of the mean curves and in K.
  double detectable_gap_sigma = 0.0;
  double detectable_gap_K = 0.0;
  std::vector<SparseTerm> sparse;
  std::string sparse_verdict;
  std::vector<std::string> notes;
  int evaluations = 0;
  double wall_s = 0.0;
  int points = 0;
  double noise_rms_K = 0.0;  // RMS σ of the mean curves: the RMSE a perfect model leaves

  template <class V>
  void Visit(V& v) {
    v.Field("conditions", conditions);
    v.Field("points", points);
    v.Field("noise_rms_K", noise_rms_K);
    v.Field("baseline", baseline);
    v.Field("where", where);
    v.Field("ranking", ranking);
    v.Field("verdict", verdict);
    v.Field("verdict_kind", verdict_kind);
    v.Field("verdict_reason", verdict_reason);
    v.Field("partial", partial);
    v.Field("partial_shrink_percent", partial_shrink_percent);
    v.Optional("verdict_members", members);  // absent in files before issue 28
    v.Optional("next_measurements", next_measurements);
    v.Optional("next_measurement_text", next_measurement_text);
    v.Field("signature", signature);
    v.Field("energy_bound", energy);
    v.Field("detectable_gap_sigma", detectable_gap_sigma);
    v.Field("detectable_gap_K", detectable_gap_K);
    v.Field("sparse_regression", sparse);
    v.Field("sparse_verdict", sparse_verdict);
    v.Field("notes", notes);
    v.Field("evaluations", evaluations);
    v.Field("wall_s", wall_s);
  }
  bool operator==(const DiagnosisSummary&) const = default;

  nlohmann::json ToJson() const;  // record::ToJson(*this)
  // A short Markdown section for the report.
  std::string ToMarkdown() const;
};

void Diagnose(const DiagnosisOptions& options, const DiagnosisProblem& problem,
              DiagnosisSummary* summary);

// One condition's measured curve with the baseline model and the verdict's model, each at its own
// fitted shared λ: the report's before/after figure. std_K is the SD over the repeats as measured
// (the fit weights the mean curve by its own covariance instead: ConditionData in job.h).
struct BeforeAfterCurve {
  std::vector<double> time_s, measured_K, std_K, baseline_K;
  std::vector<double> best_K;  // empty without a verdict
  std::string best_effect;     // the verdict (its first member when a set); empty without one
  // The same models on kDenseModelPoints times from 0 to the last reading, so the figure draws
  // them as curves rather than lines through the readings; empty in files written before.
  std::vector<double> model_time_s, baseline_model_K, best_model_K;

  template <class V>
  void Visit(V& v) {
    v.Field("time_s", time_s);
    v.Field("measured_K", measured_K);
    v.Field("std_K", std_K);
    v.Field("baseline_K", baseline_K);
    v.Field("best_K", best_K);
    v.Field("best_effect", best_effect);
    v.Optional("model_time_s", model_time_s);
    v.Optional("baseline_model_K", baseline_model_K);
    v.Optional("best_model_K", best_model_K);
  }
  bool operator==(const BeforeAfterCurve&) const = default;
};
inline constexpr int kDenseModelPoints = 241;
// The curves of every condition, by condition name.
std::map<std::string, BeforeAfterCurve> BeforeAfterCurves(const DiagnosisProblem& problem,
                                                          const DiagnosisSummary& summary);

// diagnosis.json: the summary's fields at the top level, and what the report needs beside them.
struct DiagnosisFile {
  DiagnosisSummary summary;
  std::map<std::string, BeforeAfterCurve> curves;
  std::map<std::string, double> mechanics;  // the θ diagnosed
  std::string model;                        // ForwardModel::Describe
  RunInfo metadata;

  template <class V>
  void Visit(V& v) {
    summary.Visit(v);
    v.Field("curves", curves);
    v.Field("mechanics", mechanics);
    v.Field("model", model);
    v.Field("metadata", metadata);
  }
  bool operator==(const DiagnosisFile&) const = default;
};

// Sets effects.<key> ("convection.h_W_m2K", ...) and enables the effect (the registry's setter).
using solver::SetEffectParameter;

}  // namespace drumlab::diagnosis

#endif  // DRUMLAB_DIAGNOSIS_DIAGNOSE_H_
