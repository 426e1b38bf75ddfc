// A forward model that answers from an emulator fitted to a designed set of evaluations of another
// (expensive) forward model: the DEM windows of a space-filling design over the search box.
//
// Per condition it holds one Gaussian process per emulated output, each fitted with the design
// responses' own sampling error as its known noise (a DEM window is one realisation of a chaotic
// flow, calibration notes §5.2):
//   log_unit_rise   log of the final λ = 1 rise (the heat source's scale), noise = the window's
//                   relative gain variance (ConditionResponse::model_gain_variance)
//   log_power_W     log of the dissipated power into the bed at λ = 1
//   <observable>    every flow observable the design responses carry, noise = observable_std²
// An evaluation takes the λ-free curve of the condition's reference design point (the one nearest
// the box centre; with beds, the point they were run at, which stays the reference through the
// refinements), run through the inner model for the asked effects, and scales its λ-part by
// the emulated heat-source ratio: with the thermal model linear in temperature and the heat
// source's distribution over the bed fixed, the λ-response is proportional to the source's scale.
// The design's responses are the bed's (EvaluateDesign leaves a camera's curve ROI out, so one
// design serves any ROI); the reference curve is evaluated with the condition's ROI, so every
// emulated curve carries the ROI's share of the rise at the reference point (roi_share).
// The model's error against a recording: the emulator's observation variance (its latent variance
// and nugget) and, when the design has beds, the scatter from bed to bed. Every design point
// starts from the design's one bed, a recording shows another: each output is shifted by the beds'
// mean minus the design bed's value, and its error gains (1 + 1/K) s_b², with s_b² the beds'
// sample variance less their own mean noise (K beds; clamped at 0). observable_std for
// observables, model_gain_variance for the curve. Where the beds scatter less than their own
// blocked noise says, pooled over the conditions, that output's design noise is scaled down to
// the beds' spread before the fit (NoiseScale): the blocked error of the heat source is an upper
// estimate, and a Gaussian process given too much noise smooths the response away.
#ifndef DRUMLAB_CALIBRATION_EMULATED_MODEL_H_
#define DRUMLAB_CALIBRATION_EMULATED_MODEL_H_

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/emulator.h"
#include "drumlab/calibration/forward_model.h"
#include "drumlab/calibration/job.h"

namespace drumlab::calibration {

// The search box of the fitted parameters (their names and bounds), as designs and emulators take it.
ParameterBox BoxOf(const std::vector<FittedParameter>& parameters);

// The design's evaluations of one condition (baseline effects), in design order.
struct ConditionDesign {
  Condition condition;
  std::vector<std::vector<double>> x;          // fitted parameters, job order
  std::vector<ConditionResponse> responses;    // of the inner model; failed points are left out
  // The reference point on several beds (packings): the design's own first, then the others
  // (EvaluateBeds). Empty or one: no scatter from bed to bed is known.
  std::vector<double> bed_x;
  std::vector<ConditionResponse> beds;
};

// The design point nearest the box centre (range-scaled): its curve shapes the emulated ones and
// its beds give the scatter from bed to bed.
std::size_t ReferencePoint(const std::vector<FittedParameter>& parameters, const std::vector<std::vector<double>>& x);

// The outputs a condition's design gives, as the emulators are fitted to them: log_unit_rise,
// log_power_W, then every observable the responses carry (failed or partial points left out of
// an observable's samples are not possible: every response of a design carries the same ones).
std::vector<OutputSamples> EmulatedOutputs(const ConditionDesign& design);

class EmulatedModel : public ForwardModel {
 public:
  // `inner` evaluates the reference points (and stays owned by the caller). Fits every
  // condition's emulators (in parallel over outputs).
  EmulatedModel(ForwardModel* inner, std::vector<FittedParameter> parameters,
                std::vector<ConditionDesign> designs, const GaussianProcessOptions& fit, int threads);

  ConditionResponse Evaluate(const MechanicalParameters& theta, const Condition& condition,
                             const solver::EffectsConfig& effects) override;
  std::string Describe() const override;
  // The inner model's identity, the fitted parameters and every design value bit for bit.
  std::string Identity() const override;
  int Packings() const override { return inner_->Packings(); }
  bool HasSamplingError() const override { return true; }

  // Emulator predictions of one condition's outputs at x (job order): name -> (mean, latent var).
  std::map<std::string, Prediction> Predict(const std::string& condition, const std::vector<double>& x) const;
  // Per condition, per output: the emulator's leave-one-out error against the design's noise.
  nlohmann::json ToJson(bool with_design) const;
  const EmulatorSet& Emulators(const std::string& condition) const;
  // The factor on an output's design noise (its windows' blocked variance) the emulator was
  // fitted with: the beds' pooled spread over that noise where it is smaller, else 1.
  double NoiseScale(const std::string& output) const;

 private:
  struct PerCondition {
    ConditionDesign design;
    std::size_t reference = 0;  // design point whose curve shapes the emulated ones
    EmulatorSet emulators;
    std::map<std::string, double> bed_shift, bed_variance;  // per output (ConditionDesign::beds)
    double window_gain_variance = 0.0;  // the design's mean noise of log_unit_rise, as fitted
  };
  const PerCondition& Find(const std::string& condition) const;
  std::vector<double> X(const MechanicalParameters& theta) const;

  ForwardModel* inner_;
  std::vector<FittedParameter> parameters_;
  std::mutex mutex_;
  std::map<std::string, ConditionResponse> reference_;  // per condition and effects (their TOML)
  ParameterBox box_;
  std::vector<PerCondition> conditions_;
  std::map<std::string, double> noise_scale_;  // NoiseScale, per output
};

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_EMULATED_MODEL_H_
