// Withheld-effect twin experiments on the solver's lumped thermal model (solver/thermal.h) with
// stand-in mechanics: the diagnosis must name the effect that made the data, and nothing on the
// null case.
#include <cmath>

#include <gtest/gtest.h>

#include "drumlab/calibration/diagnose.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/calibration/synth.h"
#include "paper_mechanics.h"

namespace drumlab::calibration {
namespace {

// Twin experiment: the five paper conditions made with `truth`, diagnosed with every effect off.
// `noise_scale` scales the spread (gain, reading noise) and the σ floor: 1e-3 is nearly noise-free.
DiagnosisSummary DiagnoseTwin(const solver::EffectsConfig& truth, std::uint64_t seed = 1, double noise_scale = 1.0) {
  FunctionMechanicsSource source(testing::PaperMechanics, "paper stand-in");
  SolverForwardModel model(solver::SimulationConfig{}, &source, "lumped");
  SynthSpec spec;
  spec.seed = seed;
  spec.repeat_gain_spread *= noise_scale;
  spec.noise_K *= noise_scale;
  TargetsSpec targets;
  targets.std_floor_K *= noise_scale;
  const auto curves = SynthesizeCurves(spec, model, {}, truth, 0.25, nullptr);
  DiagnosisProblem problem;
  for (const auto& c : curves) problem.data.push_back(MakeConditionData(c, targets));
  problem.model = &model;
  DiagnosisOptions options;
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
  EXPECT_NEAR(s.baseline.lambda, 0.25, 0.02);
  for (const auto& w : s.where) EXPECT_EQ(w.signature, "consistent") << w.condition;
  EXPECT_LT(s.baseline_lambda_cv, 0.08);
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

TEST(CalibrationDiagnose, JsonHasTheContractKeys) {
  solver::EffectsConfig truth;
  truth.ambient_drift.enabled = true;
  truth.ambient_drift.K_per_h = 1.5;
  const DiagnosisSummary s = DiagnoseTwin(truth);
  const nlohmann::json j = s.ToJson();
  for (const char* k : {"baseline", "ranking", "verdict", "where"}) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_TRUE(j["baseline"]["rmse_K"].contains("rpm15_n600"));
  EXPECT_TRUE(j["baseline"]["chi2"].contains("rpm35_n800"));
  EXPECT_TRUE(j["baseline"]["lambda"].contains("rpm55_n600"));
  for (const char* k : {"effect", "delta_aicc", "holdout_rmse_K", "rmse_K", "shrink_percent", "params"}) {
    EXPECT_TRUE(j["ranking"][0].contains(k)) << k;
  }
  EXPECT_TRUE(j["where"]["rpm15_n600"].contains("signature"));
  EXPECT_EQ(j["where"]["rpm15_n600"]["worst_window_s"].size(), 2u);
  EXPECT_EQ(s.verdict, "ambient_drift") << s.verdict_reason;
  EXPECT_FALSE(s.ToMarkdown().empty());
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

}  // namespace
}  // namespace drumlab::calibration
