// Withheld-effect twin experiments on the solver's lumped thermal model (solver/thermal.h) with
// stand-in mechanics: the diagnosis must name the effect that made the data, and nothing on the
// null case.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "drumlab/calibration/solver_model.h"
#include "drumlab/calibration/synth.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/record.h"
#include "drumlab/diagnosis/diagnose.h"
#include "paper_mechanics.h"

namespace drumlab::diagnosis {
namespace {

using namespace calibration;

// Twin experiment: the five paper conditions made with `truth`, diagnosed with every effect off.
// `noise_scale` scales the spread (gain, reading noise) and the σ floor: 1e-3 is nearly noise-free.
DiagnosisSummary DiagnoseTwin(const solver::EffectsConfig& truth, std::uint64_t seed = 1, double noise_scale = 1.0,
                              const OutsidePerturbations& outside = {}, double lambda = 0.25,
                              const std::vector<std::string>& candidates = CandidateEffects()) {
  FunctionMechanicsSource source(testing::PaperMechanics, "paper stand-in");
  SolverForwardModel model(solver::SimulationConfig{}, &source, "lumped");
  SynthSpec spec;
  spec.seed = seed;
  spec.repeat_gain_spread *= noise_scale;
  spec.noise_K *= noise_scale;
  spec.outside = outside;
  TargetsSpec targets;
  targets.std_floor_K *= noise_scale;
  const auto curves = SynthesizeCurves(spec, model, {}, truth, lambda, nullptr);
  DiagnosisProblem problem;
  for (const auto& c : curves) problem.data.push_back(MakeConditionData(c, targets));
  problem.model = &model;
  DiagnosisOptions options;
  options.candidates = candidates;
  DiagnosisSummary s;
  Diagnose(options, problem, &s);
  return s;
}

const CandidateResult& Find(const DiagnosisSummary& s, const std::string& effect) {
  for (const auto& r : s.ranking) {
    if (r.effect == effect) return r;
  }
  throw std::runtime_error("no candidate " + effect);
}

TEST(CalibrationDiagnose, NullCaseGivesNoVerdict) {
  const DiagnosisSummary s = DiagnoseTwin({});
  EXPECT_EQ(s.verdict, "none") << s.verdict_reason;
  EXPECT_EQ(s.verdict_kind, VerdictKind::kNoGap) << s.verdict_reason;
  EXPECT_NE(s.verdict_reason.find("too small to see"), std::string::npos) << s.verdict_reason;
  EXPECT_GT(s.detectable_gap_K, 0.0);
  ASSERT_EQ(s.energy.size(), 5u);
  for (const EnergyBound& b : s.energy) {
    EXPECT_FALSE(b.exceeded) << b.condition;
    EXPECT_NEAR(b.lambda_required, 0.25, 0.05) << b.condition;
    // No loss at all needs less λ than the model with its wall losses, and the drive's work is
    // 1.25 x the bed's dissipation in the stand-in.
    EXPECT_LT(b.lambda_lossless, b.lambda_required) << b.condition;
    EXPECT_NEAR(b.drive_fraction, b.lambda_lossless / 1.25, 1e-9) << b.condition;
  }
  EXPECT_NEAR(s.baseline.lambda, 0.25, 0.02);
  for (const auto& w : s.where) EXPECT_EQ(w.signature, "consistent") << w.condition;
  EXPECT_LT(s.baseline.lambda_cv, 0.08);
  EXPECT_EQ(s.ranking.size(), 5u + 6u);  // five alone, six pairs without the camera gain
}

// The gap is measured in 3 smooth time shapes per condition: on data the baseline model made,
// their χ² must average its noise floor (15 shapes − λ = 14). Counting the reference reading's
// common offset as white noise read about 26 here.
TEST(CalibrationDiagnose, SmoothChi2OfARightModelAveragesItsNoiseFloor) {
  double sum = 0.0;
  const int seeds = 6;
  for (int seed = 1; seed <= seeds; ++seed) sum += DiagnoseTwin({}, seed).baseline.smooth_chi2;
  EXPECT_NEAR(sum / seeds, 14.0, 6.0);  // 3σ of a mean of six χ²(14)
}

TEST(CalibrationDiagnose, WithheldConvectionIsFoundAndTheGapShrinks) {
  solver::EffectsConfig truth;
  truth.convection.enabled = true;
  truth.convection.h_W_m2K = 15.0;
  const DiagnosisSummary s = DiagnoseTwin(truth);
  EXPECT_EQ(s.verdict, "convection") << s.verdict_reason;
  ASSERT_FALSE(s.ranking.empty());
  const CandidateResult& c = Find(s, "convection");
  ASSERT_EQ(c.params.size(), 1u);
  EXPECT_LT(std::abs(c.params[0].value - 15.0), 3.0 * c.params[0].std + 1e-9)
      << c.params[0].value << " ± " << c.params[0].std;
  // The profile interval brackets the fit and the truth, and is not wider than the search range.
  EXPECT_LT(c.params[0].lower_2sigma, c.params[0].value);
  EXPECT_GT(c.params[0].upper_2sigma, c.params[0].value);
  EXPECT_LT(c.params[0].lower_2sigma, 15.0);
  EXPECT_GT(c.params[0].upper_2sigma, 15.0);
  EXPECT_GT(c.params[0].lower_2sigma, c.params[0].lower);
  EXPECT_GT(c.shrink_percent, 80.0);
  EXPECT_LT(c.holdout_rmse_K, s.baseline.holdout_rmse_K);
  EXPECT_NEAR(c.lambda, 0.25, 3.0 * c.lambda_std + 0.01);
  // A missing loss makes the baseline's residuals concave (curvature / asymptote).
  int curvature = 0;
  for (const auto& w : s.where) curvature += w.signature == "curvature_asymptote";
  EXPECT_GE(curvature, 3);
  // Radiation gives the same curves but cannot take the convection's magnitude (ε ≤ 1): flagged,
  // and the verdict says why it lost.
  EXPECT_FALSE(Find(s, "radiation").plausible);
  EXPECT_NEAR(Find(s, "radiation").chi2, c.chi2, 1.0);
  EXPECT_NE(s.verdict_reason.find("radiation gives the same curves but is ruled out by magnitude"), std::string::npos)
      << s.verdict_reason;
}

TEST(CalibrationDiagnose, CameraGainIsReportedAsIndistinguishableNotDetected) {
  solver::EffectsConfig truth;
  truth.camera_gain.enabled = true;
  truth.camera_gain.factor = 1.1;
  const DiagnosisSummary s = DiagnoseTwin(truth);
  EXPECT_EQ(s.verdict, "none") << s.verdict_reason;
  EXPECT_NEAR(s.baseline.lambda, 0.275, 0.02);  // λ absorbs the gain
  EXPECT_FALSE(Find(s, "camera_gain").identifiable);
  bool note = false;
  for (const auto& n : s.notes) note = note || n.find("camera_gain") != std::string::npos;
  EXPECT_TRUE(note);
}

TEST(CalibrationDiagnose, JsonHasTheContractKeysWithOneTypePerKey) {
  solver::EffectsConfig truth;
  truth.ambient_drift.enabled = true;
  truth.ambient_drift.K_per_h = 1.5;
  const DiagnosisSummary s = DiagnoseTwin(truth);
  const nlohmann::json j = s.ToJson();
  for (const char* k : {"baseline", "ranking", "verdict", "verdict_kind", "where", "energy_bound", "signature"})
    EXPECT_TRUE(j.contains(k)) << k;
  ASSERT_EQ(j["conditions"].size(), 5u);
  // The baseline is a candidate record like every entry of the ranking: the same key has the
  // same type in both, per-condition values are one list of rows in the order of `conditions`.
  for (const nlohmann::json* c : {&j["baseline"], &j["ranking"][0]}) {
    for (const char* k : {"effect", "delta_aicc", "holdout_rmse_K", "rmse_K", "chi2", "lambda", "shrink_percent"})
      EXPECT_TRUE((*c)[k].is_number() || (*c)[k].is_string()) << k;
    EXPECT_TRUE((*c)["rmse_K"].is_number());
    EXPECT_TRUE((*c)["params"].is_array());
    ASSERT_EQ((*c)["per_condition"].size(), 5u);
    for (const char* k : {"rmse_K", "chi2", "lambda", "holdout_rmse_K"}) EXPECT_TRUE((*c)["per_condition"][4][k].is_number()) << k;
  }
  EXPECT_EQ(j["baseline"]["effect"], "baseline");
  EXPECT_EQ(j["where"][0]["condition"], j["conditions"][0]);
  EXPECT_TRUE(j["where"][0].contains("signature"));
  EXPECT_EQ(j["verdict_kind"], "effect");
  EXPECT_EQ(s.verdict, "ambient_drift") << s.verdict_reason;
  EXPECT_FALSE(s.ToMarkdown().empty());
}

TEST(CalibrationDiagnose, TheDiagnosisFileReadsBackAsWritten) {
  solver::EffectsConfig truth;
  truth.convection.enabled = true;
  truth.convection.h_W_m2K = 10.0;
  DiagnosisFile file;
  file.summary = DiagnoseTwin(truth);
  file.curves["rpm15_n600"] = {{0.0, 300.0}, {0.0, 0.5},         {0.01, 0.02},      {0.0, 0.6},
                               {0.0, 0.49},  "convection",       {0.0, 150.0, 300.0}, {0.0, 0.4, 0.6},
                               {0.0, 0.3, 0.49}};
  file.mechanics = {{"contact.particle_particle.dynamic_friction", 0.3}};
  file.model = "twin";
  file.metadata = CurrentRunInfo();
  const nlohmann::json written = record::ToJson(file);
  DiagnosisFile back;
  record::FromJson(written, "diagnosis.json", &back);
  // Equal as JSON (a non-finite σ is null in both) and, where every number is finite, as structs.
  EXPECT_EQ(record::ToJson(back), written);
  EXPECT_EQ(back.curves, file.curves);
  EXPECT_EQ(back.summary.verdict_kind, file.summary.verdict_kind);
  ASSERT_EQ(back.summary.ranking.size(), file.summary.ranking.size());
  EXPECT_EQ(back.summary.ranking[0].flags, file.summary.ranking[0].flags);
  EXPECT_EQ(back.summary.where, file.summary.where);
  EXPECT_EQ(back.summary.baseline.rmse_per_condition, file.summary.baseline.rmse_per_condition);
  EXPECT_EQ(back.summary.baseline.holdout_rmse_per_condition, file.summary.baseline.holdout_rmse_per_condition);
  // A file written before the dense model curves still reads, without them.
  nlohmann::json older = written;
  for (const char* key : {"model_time_s", "baseline_model_K", "best_model_K"}) older["curves"]["rpm15_n600"].erase(key);
  DiagnosisFile old_back;
  record::FromJson(older, "diagnosis.json", &old_back);
  EXPECT_TRUE(old_back.curves.at("rpm15_n600").model_time_s.empty());
  EXPECT_EQ(old_back.curves.at("rpm15_n600").best_K, file.curves.at("rpm15_n600").best_K);
}

// The report draws the models as curves: besides the readings, diagnosis.json holds them on a
// dense grid from 0 to the last reading, through the same values at the readings.
TEST(CalibrationDiagnose, BeforeAfterCurvesHoldTheModelsOnADenseGrid) {
  solver::EffectsConfig truth;
  truth.convection.enabled = true;
  truth.convection.h_W_m2K = 10.0;
  FunctionMechanicsSource source(testing::PaperMechanics, "paper stand-in");
  SolverForwardModel model(solver::SimulationConfig{}, &source, "lumped");
  DiagnosisProblem problem;
  for (const auto& c : SynthesizeCurves(SynthSpec{}, model, {}, truth, 0.25, nullptr))
    problem.data.push_back(MakeConditionData(c, TargetsSpec{}));
  problem.model = &model;
  DiagnosisOptions options;
  options.candidates = {"convection"};
  DiagnosisSummary s;
  Diagnose(options, problem, &s);
  ASSERT_EQ(s.verdict, "convection") << s.verdict_reason;
  for (const auto& [name, c] : BeforeAfterCurves(problem, s)) {
    ASSERT_EQ(c.model_time_s.size(), static_cast<std::size_t>(kDenseModelPoints)) << name;
    ASSERT_EQ(c.baseline_model_K.size(), c.model_time_s.size());
    ASSERT_EQ(c.best_model_K.size(), c.model_time_s.size());
    EXPECT_EQ(c.model_time_s.front(), 0.0);
    EXPECT_DOUBLE_EQ(c.model_time_s.back(), c.time_s.back());
    std::size_t matched = 0;
    for (std::size_t i = 0; i < c.time_s.size(); ++i) {
      const auto at = std::find_if(c.model_time_s.begin(), c.model_time_s.end(),
                                   [&](double t) { return std::abs(t - c.time_s[i]) < 1e-9; });
      if (at == c.model_time_s.end()) continue;
      const auto k = static_cast<std::size_t>(at - c.model_time_s.begin());
      EXPECT_NEAR(c.baseline_model_K[k], c.baseline_K[i], 1e-6 * (1.0 + std::abs(c.baseline_K[i]))) << name << " " << i;
      EXPECT_NEAR(c.best_model_K[k], c.best_K[i], 1e-6 * (1.0 + std::abs(c.best_K[i]))) << name << " " << i;
      ++matched;
    }
    EXPECT_GT(matched, c.time_s.size() / 2) << name << ": the readings should lie on the dense grid";
  }
}

// The same inputs give the same diagnosis.json, the wall time aside: each candidate's evaluation
// count is its own (it was a shared counter's difference while other candidates ran on other
// threads, and changed from run to run).
TEST(CalibrationDiagnose, TheSameInputsGiveTheSameDiagnosis) {
  solver::EffectsConfig truth;
  truth.convection.enabled = true;
  truth.convection.h_W_m2K = 10.0;
  nlohmann::json a = record::ToJson(DiagnoseTwin(truth)), b = record::ToJson(DiagnoseTwin(truth));
  a.erase("wall_s");
  b.erase("wall_s");
  EXPECT_EQ(a, b);
}

TEST(CalibrationDiagnose, AMistypedValueOfTheDiagnosisFileIsNamedWithItsPath) {
  DiagnosisFile file;
  file.summary.conditions = {"a", "b", "c"};
  file.summary.ranking.resize(3);
  file.summary.ranking[2].params = {{"convection.h_W_m2K", 7.5, 0.8}};
  nlohmann::json j = record::ToJson(file);
  j["ranking"][2]["params"][0]["std"] = "0.8";
  DiagnosisFile back;
  try {
    record::FromJson(j, "diagnosis.json", &back);
    FAIL() << "a string where a number belongs was read";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "diagnosis.json: ranking[2].params[0].std: expected a number, got a string (\"0.8\")");
  }
  j = record::ToJson(file);
  j["ranking"][0]["flags"] = nlohmann::json::array({{{"kind", "sideways"}, {"text", "?"}}});
  try {
    record::FromJson(j, "diagnosis.json", &back);
    FAIL() << "an unknown flag kind was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("diagnosis.json: ranking[0].flags[0].kind: expected one of form_not_determined"),
              std::string::npos)
        << e.what();
  }
}

double Param(const CandidateResult& r, const std::string& key) {
  for (const auto& p : r.params) {
    if (p.key == key) return p.value;
  }
  throw std::runtime_error("no parameter " + key);
}

// The wall's capacity and loss trade along a valley; without noise the multi-start log-space
// fit must still find the point that made the data, not a bound.
TEST(CalibrationDiagnose, WallHeatingFitRecoversItsParametersWithoutNoise) {
  solver::EffectsConfig truth;
  truth.wall_heating.enabled = true;
  truth.wall_heating.heat_capacity_J_K = 800.0;
  truth.wall_heating.loss_W_K = 0.3;
  const DiagnosisSummary s = DiagnoseTwin(truth, 1, 1e-3);
  EXPECT_EQ(s.verdict, "wall_heating") << s.verdict_reason;
  const CandidateResult& w = Find(s, "wall_heating");
  EXPECT_NEAR(Param(w, "wall_heating.heat_capacity_J_K"), 800.0, 40.0);
  EXPECT_NEAR(Param(w, "wall_heating.loss_W_K"), 0.3, 0.015);
  EXPECT_NEAR(w.lambda, 0.25, 0.005);
  EXPECT_TRUE(w.plausible);
  EXPECT_GT(w.shrink_percent, 95.0);
}

// Two effects at once: convection alone leaves a significant excess, the pair removes it.
TEST(CalibrationDiagnose, PairIsDiagnosedAsThePair) {
  solver::EffectsConfig truth;
  truth.convection.enabled = true;
  truth.convection.h_W_m2K = 10.0;
  truth.wall_heating.enabled = true;
  truth.wall_heating.heat_capacity_J_K = 800.0;
  truth.wall_heating.loss_W_K = 0.3;
  const DiagnosisSummary s = DiagnoseTwin(truth, 1, 0.1);
  EXPECT_EQ(s.verdict, "convection+wall_heating") << s.verdict_reason;
  const CandidateResult& pair = Find(s, "convection+wall_heating");
  EXPECT_NEAR(Param(pair, "convection.h_W_m2K"), 10.0, 1.0) << s.ToJson()["ranking"].dump(1);
  EXPECT_LT(pair.aicc, Find(s, "convection").aicc - 10.0);
  EXPECT_LT(pair.aicc, Find(s, "wall_heating").aicc - 10.0);
}

// The effect added through the registry alone (solver/effects/mesh_front.h): named as a
// candidate, the diagnosis fits its coefficient on data made with it.
TEST(CalibrationDiagnose, WithheldMeshFrontLossIsFitted) {
  solver::EffectsConfig truth;
  SetEffectParameter(truth, "mesh_front.h_W_m2K", 20.0);
  ASSERT_TRUE(truth.mesh_front.enabled);
  const DiagnosisSummary s = DiagnoseTwin(truth, 3, 0.1, {}, 0.25, {"mesh_front", "wall_heating"});
  EXPECT_EQ(s.verdict, "mesh_front") << s.verdict_reason;
  const CandidateResult& c = Find(s, "mesh_front");
  ASSERT_EQ(c.params.size(), 1u);
  EXPECT_EQ(c.params[0].key, "mesh_front.h_W_m2K");
  EXPECT_LT(std::abs(c.params[0].value - 20.0), 3.0 * c.params[0].std + 1e-9)
      << c.params[0].value << " ± " << c.params[0].std;
  EXPECT_GT(c.shrink_percent, 80.0);
  // Not a default candidate: its loss has the shape of fixed-h convection.
  const auto defaults = CandidateEffects();
  EXPECT_EQ(std::find(defaults.begin(), defaults.end(), "mesh_front"), defaults.end());
  // Issue 28 item 4: the diagnosis names no effect itself; the sparse regression's terms and the
  // notes come from the effect headers (RegressionTerms, DiagnosisNote), so mesh_front's loss is
  // listed with the others and the camera gain's note appears only when it is a candidate.
  ASSERT_FALSE(s.sparse.empty());
  EXPECT_EQ(s.sparse[0].effect, "convection|radiation|mesh_front");
  EXPECT_EQ(s.sparse[4].effect, "camera_gain|lambda");
  for (const auto& n : s.notes) EXPECT_EQ(n.find("camera_gain"), std::string::npos) << n;
}

// Ranz-Marshall convection grows with the particles' speed, so unlike fixed-h convection its
// curves are not radiation's: the rpm series tells them apart, and the fitted form is reported.
TEST(CalibrationDiagnose, SpeedDependentConvectionIsFoundInItsFormAndToldFromRadiation) {
  solver::EffectsConfig truth;
  SetEffectParameter(truth, "convection.exposed_fraction", 0.3);
  ASSERT_EQ(truth.convection.model, "ranz_marshall");
  const DiagnosisSummary s = DiagnoseTwin(truth, 2, 0.5);
  EXPECT_EQ(s.verdict, "convection") << s.verdict_reason;
  const CandidateResult& c = Find(s, "convection");
  EXPECT_EQ(c.convection_model, "ranz_marshall");
  ASSERT_EQ(c.params.size(), 1u);
  EXPECT_EQ(c.params[0].key, "convection.exposed_fraction");
  EXPECT_LT(c.params[0].lower_2sigma, 0.3);
  EXPECT_GT(c.params[0].upper_2sigma, 0.3);
  EXPECT_GT(c.shrink_percent, 80.0);
  // Radiation cannot follow the speed dependence: a clearly worse fit, not "the same curves".
  EXPECT_GT(Find(s, "radiation").chi2, c.chi2 + 10.0);
  EXPECT_EQ(s.verdict_reason.find("radiation gives the same curves"), std::string::npos) << s.verdict_reason;
  EXPECT_EQ(s.ToJson()["ranking"][0]["convection_model"], "ranz_marshall");
}

// Out of the candidate list (issue 17 item 4): a camera that reads the rise with a rise-dependent
// gain bends the curves upwards, which no loss does. The gap is real and no candidate is named.
TEST(CalibrationDiagnose, AGapNoCandidateMakesIsUnexplainedNotAttributed) {
  OutsidePerturbations outside;
  outside.camera_nonlinearity_per_K = 0.15;
  const DiagnosisSummary s = DiagnoseTwin({}, 1, 1.0, outside);
  EXPECT_EQ(s.verdict, "none") << s.verdict_reason;
  EXPECT_EQ(s.verdict_kind, VerdictKind::kUnexplained) << s.verdict_reason;
  EXPECT_EQ(s.verdict_reason.rfind("unexplained: ", 0), 0u) << s.verdict_reason;
  EXPECT_NE(s.verdict_reason.find(s.signature.text), std::string::npos);
  EXPECT_FALSE(s.signature.conditions.empty());
}

// λ that falls with the drum speed (the paper's 0.30 at 15 rpm, 0.19 at 55 rpm): the shapes are
// right and the conditions disagree on λ, a scale error no loss produces.
TEST(CalibrationDiagnose, ASpeedDependentLambdaIsUnexplainedWithAScaleSignature) {
  OutsidePerturbations outside;
  outside.lambda_rpm_exponent = -0.35;
  const DiagnosisSummary s = DiagnoseTwin({}, 1, 1.0, outside);
  EXPECT_EQ(s.verdict, "none") << s.verdict_reason;
  EXPECT_NE(s.verdict_kind, VerdictKind::kEffect) << s.verdict_reason;
  EXPECT_EQ(s.signature.kind, "scale") << s.signature.text;
  // λ alone per condition follows the truth: 0.25 (rpm/35)^-0.35.
  for (std::size_t c = 0; c < s.conditions.size(); ++c) {
    const double rpm = s.conditions[c].starts_with("rpm15") ? 15.0 : s.conditions[c].starts_with("rpm55") ? 55.0 : 35.0;
    EXPECT_NEAR(s.signature.lambda_per_condition[c], 0.25 * std::pow(rpm / 35.0, -0.35), 0.03) << s.conditions[c];
  }
}

// Measured heating that needs more heat than the bed's dissipation (λ = 1.6): no thermal effect
// can explain it; the diagnosis names the mechanics or the measurement.
TEST(CalibrationDiagnose, HeatingBeyondTheDissipationIsAnEnergyGapNotAThermalOne) {
  const DiagnosisSummary s = DiagnoseTwin({}, 1, 1.0, {}, 1.6);
  EXPECT_EQ(s.verdict, "none") << s.verdict_reason;
  EXPECT_EQ(s.verdict_kind, VerdictKind::kEnergy) << s.verdict_reason;
  ASSERT_EQ(s.energy.size(), 5u);
  for (const EnergyBound& b : s.energy) {
    EXPECT_TRUE(b.exceeded) << b.condition;
    EXPECT_NEAR(b.lambda_required, 1.6, 0.2) << b.condition;
  }
  EXPECT_NE(s.verdict_reason.find("not in the thermal model"), std::string::npos) << s.verdict_reason;
}

}  // namespace
}  // namespace drumlab::diagnosis

namespace drumlab::diagnosis {
namespace {

using namespace calibration;

// Issue 28: fixed-h convection just below its plausible range and radiation just above a black
// body give the same curves, both plausible within their intervals: the verdict is the set.
DiagnosisSummary DiagnoseTie(const std::vector<ParameterPrior>& priors = {}, DiagnosisOptions options = {}) {
  solver::EffectsConfig truth;
  truth.convection.enabled = true;
  truth.convection.h_W_m2K = 6.0;
  FunctionMechanicsSource source(testing::PaperMechanics, "paper stand-in");
  SolverForwardModel model(solver::SimulationConfig{}, &source, "lumped");
  SynthSpec spec;
  spec.seed = 1;
  TargetsSpec targets;
  const auto curves = SynthesizeCurves(spec, model, {}, truth, 0.25, nullptr);
  DiagnosisProblem problem;
  for (const auto& c : curves) problem.data.push_back(MakeConditionData(c, targets));
  problem.model = &model;
  problem.priors = priors;
  DiagnosisSummary s;
  Diagnose(options, problem, &s);
  return s;
}

bool IsMember(const DiagnosisSummary& s, const std::string& effect) {
  return std::any_of(s.members.begin(), s.members.end(), [&](const VerdictMember& m) { return m.effect == effect; });
}

TEST(DiagnosisTies, CandidatesTheDataDoNotSeparateAreOneSetVerdict) {
  const DiagnosisSummary s = DiagnoseTie();
  EXPECT_EQ(s.verdict_kind, VerdictKind::kIndistinguishable) << s.verdict_reason;
  EXPECT_EQ(s.verdict, "convection|radiation") << s.verdict_reason;
  ASSERT_EQ(s.members.size(), 2u);
  for (const VerdictMember& m : s.members) {
    ASSERT_EQ(m.params.size(), 1u) << m.effect;
    EXPECT_LT(m.params[0].lower_2sigma, m.params[0].value);
    EXPECT_GT(m.params[0].upper_2sigma, m.params[0].value);
    EXPECT_TRUE(m.plausible) << m.text;
    EXPECT_NE(s.verdict_reason.find(m.text), std::string::npos) << m.text << "\n" << s.verdict_reason;
  }
  // The record reads back with the set and its members.
  DiagnosisSummary back;
  record::FromJson(s.ToJson(), "test", &back);
  EXPECT_EQ(back.members, s.members);
  EXPECT_EQ(back.next_measurements, s.next_measurements);
}

TEST(DiagnosisTies, TheRankingStartsWithTheVerdict) {
  const DiagnosisSummary s = DiagnoseTie();
  ASSERT_FALSE(s.ranking.empty());
  EXPECT_TRUE(IsMember(s, s.ranking[0].effect)) << s.ranking[0].effect << " vs " << s.verdict;
  // A single verdict whose twin ruled out by magnitude has the lower AICc (convection h = 15 and
  // radiation at ε = 2.6 fit alike; seed 3 gives radiation the lower AICc by a hair).
  solver::EffectsConfig truth;
  truth.convection.enabled = true;
  truth.convection.h_W_m2K = 15.0;
  const DiagnosisSummary one = DiagnoseTwin(truth, 3);
  ASSERT_EQ(one.verdict, "convection") << one.verdict_reason;
  EXPECT_LT(Find(one, "radiation").aicc, Find(one, "convection").aicc);
  EXPECT_EQ(one.ranking[0].effect, "convection");
}

// One surface, one emissivity: with the camera's emissivity as radiation's prior, radiation cannot
// take convection's magnitude any more, and physics names one effect, saying why on the same line.
TEST(DiagnosisTies, TheCameraEmissivityRulesRadiationOut) {
  const std::vector<ParameterPrior> priors = CameraEmissivityPriors(0.38, 0.05, "camera");
  ASSERT_EQ(priors.size(), 1u);
  EXPECT_EQ(priors[0].key, "radiation.emissivity");
  const DiagnosisSummary s = DiagnoseTie(priors);
  EXPECT_EQ(s.verdict, "convection") << s.verdict_reason;
  EXPECT_EQ(s.verdict_kind, VerdictKind::kEffect) << s.verdict_reason;
  EXPECT_NE(s.verdict_reason.find("radiation is ruled out by its prior"), std::string::npos) << s.verdict_reason;
  const CandidateResult& r = Find(s, "radiation");
  ASSERT_EQ(r.params.size(), 1u);
  EXPECT_EQ(r.params[0].prior_value, 0.38);
  EXPECT_GT(r.prior_chi2, 4.0);
  EXPECT_LT(r.params[0].value, 0.7);  // pulled to the camera's value, away from the ~1 the curves want
  EXPECT_EQ(s.ranking[0].effect, "convection");
}

// The next measurement: only a covered mesh front stops convection and leaves radiation; another
// speed, fill or a longer or denser recording changes both alike (fixed h and linearised radiation
// are the same conductance ∝ N at every rpm).
TEST(DiagnosisTies, TheNextMeasurementThatSeparatesThePairRanksFirst) {
  const DiagnosisSummary s = DiagnoseTie();
  ASSERT_EQ(s.verdict_kind, VerdictKind::kIndistinguishable) << s.verdict_reason;
  ASSERT_FALSE(s.next_measurements.empty());
  auto row = [&](const std::string& id) {
    for (const NextMeasurement& m : s.next_measurements)
      if (m.measurement == id) return m;
    throw std::runtime_error("no row " + id);
  };
  EXPECT_EQ(s.next_measurements[0].measurement, "covered_front") << s.ToMarkdown();
  EXPECT_GT(row("covered_front").expected_delta_aicc, 10.0);
  for (const char* useless : {"speed", "fill", "longer", "every_60s", "torque", "room_logged", "none"})
    EXPECT_LT(row(useless).expected_delta_aicc, 4.0) << useless;
  EXPECT_EQ(row("covered_front").delta_aicc_if_true.size(), 2u);
  EXPECT_EQ(s.next_measurement_text.rfind("to tell convection/radiation apart: repeat ", 0), 0u)
      << s.next_measurement_text;
  EXPECT_NE(s.ToMarkdown().find(s.next_measurement_text), std::string::npos);
}

}  // namespace
}  // namespace drumlab::diagnosis
