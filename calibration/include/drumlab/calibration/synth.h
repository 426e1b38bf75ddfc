// Synthetic experiments for the withheld-effect benchmark (issue 7 item 4): curves made by the
// forward model with effects switched on that the calibrated model is not told about, five
// repeats per condition with repeat-to-repeat spread, and the calibration job of the baseline.
#ifndef DRUMLAB_CALIBRATION_SYNTH_H_
#define DRUMLAB_CALIBRATION_SYNTH_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/calibration/forward_model.h"
#include "drumlab/calibration/solver_model.h"
#include "drumlab/core/config.h"
#include "drumlab/core/curves.h"

namespace drumlab::calibration {

// Perturbations of the truth that none of the diagnosis' candidates produces (issue 17 item 4):
// what a real sim-to-real gap may be when it is no unmodelled heat loss. Each is off at 0.
struct OutsidePerturbations {
  // The camera reads rise·(1 + κ·rise): a rise-dependent gain, as an emissivity or reflected-
  // temperature correction that is wrong by an amount growing with the scene's contrast. It bends
  // the curve upwards, which no loss does.
  double camera_nonlinearity_per_K = 0.0;
  // A jump of every later reading (a non-uniformity correction or refocus of the camera mid-run).
  double camera_step_K = 0.0;
  double camera_step_at_s = 900.0;
  // A constant heat source into the bed, the same in every condition (motor heat conducted in
  // through the shaft): per condition it acts as λ + P_heater/P_dissipated, so the conditions
  // disagree on λ in proportion to 1/P, which no loss produces.
  double heater_W = 0.0;
  // λ depends on the drum speed, λ·(rpm/reference)^β (the paper fitted 0.30 at 15 rpm and 0.19 at
  // 55 rpm: β ≈ −0.35): a dependency across conditions the thermal candidates cannot mimic.
  double lambda_rpm_exponent = 0.0;
  double lambda_reference_rpm = 35.0;
  bool any() const {
    return camera_nonlinearity_per_K != 0.0 || camera_step_K != 0.0 || heater_W != 0.0 || lambda_rpm_exponent != 0.0;
  }
  template <class V>
  void Visit(V& v) {
    v.Field("camera_nonlinearity_per_K", camera_nonlinearity_per_K, "camera reads rise (1 + k rise) [1/K]",
            config::InRange(-0.5, 0.5));
    v.Field("camera_step_K", camera_step_K, "jump of the readings from camera_step_at_s on [K]",
            config::InRange(-10.0, 10.0));
    v.Field("camera_step_at_s", camera_step_at_s, "time of the jump [s]", config::Positive());
    v.Field("heater_W", heater_W, "constant heat source into the bed in every condition [W]",
            config::InRange(0.0, 100.0));
    v.Field("lambda_rpm_exponent", lambda_rpm_exponent, "lambda scales as (rpm / reference)^exponent",
            config::InRange(-3.0, 3.0));
    v.Field("lambda_reference_rpm", lambda_reference_rpm, "reference speed of lambda [rev/min]", config::Positive());
  }
};

// The [synth] section of a truth file.
struct SynthSpec {
  std::vector<double> rpm = {15.0, 35.0, 55.0, 35.0, 35.0};
  std::vector<double> particles = {600.0, 600.0, 600.0, 400.0, 800.0};
  std::vector<double> times_s = {0, 300, 600, 900, 1200, 1500, 1800};  // a reading every 5 min
  int repeats = 5;
  double repeat_gain_spread = 0.04;  // std of the per-repeat factor on the rise (contact, ROI)
  double noise_K = 0.05;             // per-reading camera noise
  std::uint64_t seed = 1;
  bool frames = false;               // render camera frames (thermography) and read them back
  std::string frames_format = "csq"; // a name of thermography::SynthFormatNames()
  int frame_width_px = 160;          // small frames keep the embedded dataset small
  OutsidePerturbations outside;      // [synth.outside]
  // The calibrated model's drum config (drum.toml) is the truth with every effect off and these
  // "dotted.key=value" assignments applied: its mechanics' start values, its packings.
  std::vector<std::string> baseline_set;
  // The job's fit tables ([parameters.*], [lambda], [algorithm], [emulator], ...) as TOML in this
  // file, relative to the truth file; empty: λ alone, shared, by SBPLX.
  std::string job_fit;
  template <class V>
  void Visit(V& v) {
    v.Field("rpm", rpm, "drum speed of each condition [rev/min]", config::Positive());
    v.Field("particles", particles, "particle count of each condition", config::Positive());
    v.Field("times_s", times_s, "reading times [s]", config::NonNegative());
    v.Field("repeats", repeats, "repeats per condition", config::InRange(2, 1000));
    v.Field("repeat_gain_spread", repeat_gain_spread, "std of the per-repeat gain [-]", config::InRange(0.0, 0.5));
    v.Field("noise_K", noise_K, "per-reading noise [K]", config::NonNegative());
    v.Field("seed", seed, "random seed of the spread and noise");
    v.Field("frames", frames, "render frames through the thermography module and import them");
    // Checked against the thermography format table (SynthFormatNames) by the command that
    // renders the frames, before it writes anything (no config check reaches the table).
    v.Field("frames_format", frames_format, "file format of the rendered recordings");
    v.Field("frame_width_px", frame_width_px, "width of the rendered frames (4:3) [px]", config::InRange(64, 1024));
    v.Section("outside", outside);
    v.Field("baseline_set", baseline_set, "assignments that make the calibrated model's drum config from the truth");
    v.Field("job_fit", job_fit, "TOML file of the job's fit tables (relative to the truth file)");
  }
  void Check(config::Problems& p) const;
  std::vector<Condition> Conditions() const;
};

// Mean curves and raw repeats of every condition at λ, with `effects` on and spec.outside applied,
// for mechanics θ. The truth (noise-free measured rise) is returned in `truth_K`.
std::vector<ExperimentCurve> SynthesizeCurves(const SynthSpec& spec, ForwardModel& model,
                                              const MechanicalParameters& theta,
                                              const solver::EffectsConfig& effects, double lambda,
                                              std::vector<std::vector<double>>* truth_K);

// The camera recordings of a synthetic experiment (SynthSpec::frames) in frames_dir/<condition>,
// rendered from the truth's DEM windows (packing 0 of each condition in `model`):
// thermography::WriteConditionRecordings with the window's bed frames (WindowConditionBed,
// bed_render.h), so each reading shows the particles where the DEM put them and each folder gets
// the flow recording (the window's bed at the camera's frame rate). With mode "replay" each
// particle is at its own temperature: the bed's reading plus the particle's deviation from the
// bed mean in the replay of the window at the truth's λ and effects (ReplayParticleRises); with
// "lumped", which has no particles, every particle is at the bed's reading. RuntimeFailure
// when a truth window has no bed frames (stored before drumlab kept them, or
// thermal.camera_frame_rate_hz = 0).
void WriteSynthRecordings(const SynthSpec& spec, const std::vector<ExperimentCurve>& curves,
                          SolverForwardModel& model, const solver::SimulationConfig& truth, const std::string& mode,
                          const std::filesystem::path& frames_dir);

// The calibration job of a synthetic experiment for the baseline model: experiments from
// `curves_file` (relative to the job), or, when `frames_dir` is given, from the camera recordings
// in `frames_dir/<condition>` (read through the thermography import); `drum_config` relative
// too; then `fit_tables` (SynthSpec::job_fit's text), or a shared λ fitted alone when empty.
std::string SynthJobToml(const std::vector<ExperimentCurve>& curves, const std::string& curves_file,
                         const std::string& drum_config, const std::string& frames_dir = {},
                         const std::string& fit_tables = {});

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_SYNTH_H_
