// Calibration job file (TOML) and its resolved form.
//
//   name = "paper-twin"
//   drum_config = "drum.toml"                 # SimulationConfig, relative to the job file
//   [experiments.rpm15_n600]
//   curves = "curves.csv"                     # core/curves.h CSV; or frames = "dir" (thermography)
//   condition = "rpm15_n600"                  # name in the CSV (default: the table name)
//   rpm = 15.0                                # 0 = take from the CSV
//   particles = 600
//   [experiments.rpm15_n600.observables.dynamic_angle_deg]
//   value = 28.0
//   std = 1.0
//   observables_from_frames = [...]          # with frames: from the folder's flow recording
//                                             # (default: all it has; a typed duplicate is an error)
//   [parameters.dynamic_friction]             # static_friction, dynamic_friction, restitution,
//   lower = 0.1                               # rolling_friction -> contact.<pair>.<name>
//   upper = 0.9
//   start = 0.5
//   pair = "both"                             # "both", "particle_particle", "particle_wall"
//   [lambda]  mode = "shared" | "per_condition" | "fixed", value (fixed), lower, upper
//   [targets] std_floor_K, standard_error, observable_weight
//   [algorithm] name, local, screen_points, local_starts, max_evaluations, xtol_rel, ftol_rel,
//               initial_step, seed, threads, screen ("halton")
//   [uncertainty] enabled, relative_step
//   [diagnosis] candidates, pairs, max_evaluations_per_fit, min_delta_aicc, min_holdout_gain, min_gap_shrink
//
// Unknown keys are errors with file:line:column (core/config.h).
#ifndef DRUMLAB_CALIBRATION_JOB_H_
#define DRUMLAB_CALIBRATION_JOB_H_

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "drumlab/calibration/forward_model.h"
#include "drumlab/core/config.h"
#include "drumlab/core/curves.h"
#include "drumlab/solver/effects.h"

namespace drumlab::calibration {

struct ObservableSpec {
  double value = std::nan("");
  double std = 1.0;
  template <class V>
  void Visit(V& v) {
    v.Field("value", value, "measured value");
    v.Field("std", std, "standard deviation of the measurement", config::Positive());
  }
  void Check(config::Problems& p) const;
};

struct ExperimentSpec {
  std::string curves;     // CSV (core/curves.h)
  std::string condition;  // condition name inside the CSV; "" = the table name
  std::string frames;     // folder of thermography frames, read through the import hook
  double rpm = 0.0;       // 0 = from the CSV
  int particles = 0;      // 0 = from the CSV
  std::map<std::string, ObservableSpec> observables;
  // Flow observables measured from the frame folder's flow recording; absent = every one it has.
  std::vector<std::string> observables_from_frames;
  template <class V>
  void Visit(V& v) {
    v.Field("curves", curves, "temperature-rise curves CSV");
    v.Field("condition", condition, "condition name inside the CSV");
    v.Field("frames", frames, "folder of thermography frames (import pipeline)");
    v.Field("rpm", rpm, "drum speed [rev/min]", config::NonNegative());
    v.Field("particles", particles, "particle count", config::NonNegative());
    v.Map("observables", observables);
    v.Field("observables_from_frames", observables_from_frames,
            "flow observables measured from the frame folder's flow recording (absent: every one it has)");
  }
  void Check(config::Problems& p) const;
};

struct ParameterSpec {
  double lower = 0.0;
  double upper = 1.0;
  double start = std::nan("");  // NaN = middle of the bounds
  std::string pair = "both";
  template <class V>
  void Visit(V& v) {
    v.Field("lower", lower, "lower bound");
    v.Field("upper", upper, "upper bound");
    v.Field("start", start, "start value");
    v.Field("pair", pair, "contact pair the coefficient applies to",
            config::OneOf({"both", "particle_particle", "particle_wall"}));
  }
  void Check(config::Problems& p) const;
};

struct LambdaSpec {
  std::string mode = "shared";
  double value = 0.25;  // used when mode = "fixed"
  double lower = 0.0;
  double upper = 1.0;
  template <class V>
  void Visit(V& v) {
    v.Field("mode", mode, "lambda shared by all conditions, one per condition, or fixed",
            config::OneOf({"shared", "per_condition", "fixed"}));
    v.Field("value", value, "fixed lambda", config::InRange(0.0, 1.0));
    v.Field("lower", lower, "lower clamp of the closed-form lambda", config::InRange(0.0, 1.0));
    v.Field("upper", upper, "upper clamp of the closed-form lambda", config::InRange(0.0, 1.0));
  }
  void Check(config::Problems& p) const;
};

struct TargetsSpec {
  double std_floor_K = 0.02;    // added in quadrature: camera / digitising floor
  bool standard_error = true;   // weight the mean curve by std/sqrt(repeats)
  // Share of the time-constant variance that is the reference reading's noise, common to every
  // reading of a repeat (ConditionData): 0.5 when the rise is taken against one reading like any
  // other (the import does this), less when the reference is an average of many frames.
  double reference_noise_share = 0.5;
  double observable_weight = 1.0;
  // false: the mechanics are fitted to the flow observables alone and the curves give λ at each θ
  // (a "cut" of the curves' feedback on θ, Plummer 2015): where the curves miss an effect (the
  // baseline model of a drum that loses heat), their shape would bend θ to mimic it.
  bool curves_inform_mechanics = true;
  // Where the recordings' heat came from. "experiment": a drum run for the curve's whole length,
  // whose heat source is averaged over hundreds of turns. "dem_window": recordings rendered from
  // one DEM window each (`drumlab synth experiment`), replayed for the curve: their heat source is
  // one window's mean, with that window's sampling error (ConditionResponse::window_gain_variance)
  // on top of the model's own.
  std::string recording_source = "experiment";
  // Added in quadrature to the blocked error of an observable measured from frames: what the
  // frames' scatter cannot show (the camera's levelling moves every angle alike; a local
  // reflection, the segmentation's pixel steps). area_in_flight takes the area floor.
  double frame_angle_floor_deg = 0.5;
  double frame_area_floor = 0.002;
  template <class V>
  void Visit(V& v) {
    v.Field("std_floor_K", std_floor_K, "uncertainty floor added in quadrature [K]", config::Positive());
    v.Field("standard_error", standard_error, "use std/sqrt(repeats) for the mean curve");
    v.Field("reference_noise_share", reference_noise_share,
            "share of the constant variance common to a repeat's readings (its reference reading)",
            config::InRange(0.0, 1.0));
    v.Field("observable_weight", observable_weight, "weight of the flow observables",
            config::NonNegative());
    v.Field("curves_inform_mechanics", curves_inform_mechanics,
            "false: fit the mechanics to the flow observables alone, the curves give lambda (emulator only)");
    v.Field("recording_source", recording_source,
            "experiment: a drum run for the whole curve; dem_window: recordings rendered from one DEM window each, "
            "whose heat source carries that window's sampling error",
            config::OneOf({"experiment", "dem_window"}));
    v.Field("frame_angle_floor_deg", frame_angle_floor_deg,
            "camera floor added in quadrature to an angle measured from frames [deg]", config::NonNegative());
    v.Field("frame_area_floor", frame_area_floor,
            "camera floor added in quadrature to area_in_flight measured from frames", config::NonNegative());
  }
};

struct AlgorithmSpec {
  std::string name = "BOBYQA";
  std::string local = "BOBYQA";  // local optimiser of MLSL
  std::string screen = "halton";
  int screen_points = 16;
  int local_starts = 2;
  int max_evaluations = 200;  // all phases together (screen, local searches, Jacobian)
  double xtol_rel = 1e-3;
  double ftol_rel = 1e-6;
  double initial_step = 0.25;  // fraction of each parameter's range
  std::uint64_t seed = 1;
  int threads = 2;
  template <class V>
  void Visit(V& v) {
    v.Field("name", name, "NLopt algorithm",
            config::OneOf({"BOBYQA", "SBPLX", "COBYLA", "NELDERMEAD", "DIRECT-L", "CRS2", "MLSL"}));
    v.Field("local", local, "local algorithm of MLSL",
            config::OneOf({"BOBYQA", "SBPLX", "COBYLA", "NELDERMEAD"}));
    v.Field("screen", screen, "quasi-random screen design", config::OneOf({"halton"}));
    v.Field("screen_points", screen_points, "points of the parallel screen", config::InRange(0, 100000));
    v.Field("local_starts", local_starts, "local searches from the best screen points",
            config::InRange(0, 1000));
    v.Field("max_evaluations", max_evaluations, "evaluation budget", config::InRange(1, 1e9));
    v.Field("xtol_rel", xtol_rel, "relative parameter tolerance", config::NonNegative());
    v.Field("ftol_rel", ftol_rel, "relative objective tolerance", config::NonNegative());
    v.Field("initial_step", initial_step, "initial step as a fraction of the range",
            config::InRange(1e-6, 1.0));
    v.Field("seed", seed, "seed of the screen and of NLopt's stochastic algorithms");
    v.Field("threads", threads, "parallel evaluations", config::InRange(1, 1024));
  }
};

struct UncertaintySpec {
  bool enabled = true;
  double relative_step = 0.02;  // finite-difference step as a fraction of the range
  template <class V>
  void Visit(V& v) {
    v.Field("enabled", enabled, "Jacobian uncertainty at the optimum");
    v.Field("relative_step", relative_step, "finite-difference step / range", config::InRange(1e-6, 0.5));
  }
};

// Calibration on an emulator of the DEM (emulator_calibration.h): a Sobol design of DEM windows
// over the parameter box, Gaussian-process emulators, NLopt and an ensemble sampler on them, a
// confirmation DEM run at the fit and refinements around it.
struct EmulatorSpec {
  bool enabled = false;
  int design_points = 20;
  int refine_points = 6;
  double refine_fraction = 0.25;
  int min_refinements = 0;
  int max_refinements = 2;
  double confirm_z = 3.0;
  int walkers = 0;
  int steps = 1500;
  int burn_in = 500;
  int beds = 4;
  template <class V>
  void Visit(V& v) {
    v.Field("enabled", enabled, "fit on an emulator of a designed set of DEM windows instead of on the DEM");
    v.Field("design_points", design_points, "Sobol design points over the parameter box (per condition)",
            config::InRange(4, 10000));
    v.Field("refine_points", refine_points, "points added around the fit in a refinement round",
            config::InRange(0, 10000));
    v.Field("refine_fraction", refine_fraction, "half-width of the refinement box / parameter range",
            config::InRange(0.01, 0.5));
    v.Field("min_refinements", min_refinements,
            "refinement rounds around the fit even when its confirmation run passes (at most max_refinements)",
            config::InRange(0, 20));
    v.Field("max_refinements", max_refinements, "refinement rounds at most", config::InRange(0, 20));
    v.Field("confirm_z", confirm_z, "confirmation run within this many sigma of the emulator",
            config::InRange(0.5, 100.0));
    v.Field("walkers", walkers, "ensemble sampler walkers (0 = automatic, else even)", config::InRange(0, 100000));
    v.Field("steps", steps, "sampler steps per walker", config::InRange(10, 10000000));
    v.Field("burn_in", burn_in, "sampler steps discarded", config::InRange(0, 10000000));
    v.Field("beds", beds,
            "packings of the design's reference point: their spread is the scatter from the design's bed to the "
            "recording's (1 = none)",
            config::InRange(1, 64));
  }
};

struct DiagnosisSpec {
  std::vector<std::string> candidates = solver::DefaultCandidateEffects();  // the effect registry's
  bool pairs = true;
  int max_evaluations_per_fit = 300;
  double min_delta_aicc = 10.0;    // a verdict needs AICc at least this much below the baseline
  double min_holdout_gain = 0.3;   // ... and the held-out gap shrunk by at least this fraction
  double min_gap_shrink = 0.7;     // ... and explain the gap: remove at least this share of it
  // The prior of radiation's emissivity (issue 28): NaN = the emissivity the camera conversion
  // used for the bed (the frames' stated value), with emissivity_std.
  double emissivity = std::nan("");
  double emissivity_std = 0.05;
  template <class V>
  void Visit(V& v) {
    v.Field("candidates", candidates, "candidate effects");
    v.Field("pairs", pairs, "also try pairs of candidates");
    v.Field("max_evaluations_per_fit", max_evaluations_per_fit, "NLopt budget per refit",
            config::InRange(1, 1e6));
    v.Field("min_delta_aicc", min_delta_aicc, "AICc gain a verdict needs", config::NonNegative());
    v.Field("min_holdout_gain", min_holdout_gain, "share of the held-out gap a verdict must remove",
            config::InRange(0.0, 1.0));
    v.Field("min_gap_shrink", min_gap_shrink,
            "share of the gap a verdict must remove; below it the gap is unexplained", config::InRange(0.0, 1.0));
    v.Field("emissivity", emissivity,
            "prior of the bed's emissivity for radiation (default: the one the camera conversion used)");
    v.Field("emissivity_std", emissivity_std, "its standard deviation", config::Positive());
  }
  void Check(config::Problems& p) const;
};

struct JobFile {
  std::string name;
  std::string drum_config;
  std::map<std::string, ExperimentSpec> experiments;
  std::map<std::string, ParameterSpec> parameters;
  LambdaSpec lambda;
  TargetsSpec targets;
  AlgorithmSpec algorithm;
  UncertaintySpec uncertainty;
  DiagnosisSpec diagnosis;
  EmulatorSpec emulator;
  template <class V>
  void Visit(V& v) {
    v.Field("name", name, "job name");
    v.Field("drum_config", drum_config, "drum configuration (SimulationConfig TOML)");
    v.Map("experiments", experiments);
    v.Map("parameters", parameters);
    v.Section("lambda", lambda);
    v.Section("targets", targets);
    v.Section("algorithm", algorithm);
    v.Section("uncertainty", uncertainty);
    v.Section("diagnosis", diagnosis);
    v.Section("emulator", emulator);
  }
};

// A measured flow observable of one condition.
struct Observable {
  std::string name;
  double value = 0.0;
  double std = 1.0;
};

// One condition's data as the objective sees it.
struct ConditionData {
  Condition condition;
  std::vector<double> rise_K;   // measured mean rise at condition.time_s
  std::vector<double> sigma_K;  // its uncertainty (std/sqrt(n) ⊕ floor), the diagonal
  // The errors of the mean curve are correlated in time, in two ways. Repeat-to-repeat spread is
  // mostly a per-repeat factor on the whole curve (contact, ROI, packing). And a rise is the
  // difference to the first reading of its repeat, so that reading's noise is common to every
  // later reading. The measured std is split as std² = s_g² rise² + s_c² (least squares over the
  // readings); when the curve starts with its reference reading (t = 0, rise 0, std 0), the
  // constant part is the reference's noise and each reading's own: s_o² = share · s_c²,
  // s_w² = (1 − share) · s_c² (targets.reference_noise_share, 0.5: the same camera reads both).
  // The mean curve's covariance is then
  // diag(white_sigma_K²) + gain_variance · rise riseᵀ + offset_variance · u uᵀ, u = 1 after t = 0
  // (gain_variance = s_g²/n, offset_variance = s_o²/n).
  std::vector<double> white_sigma_K;
  double gain_variance = 0.0;
  double offset_variance = 0.0;
  // The model's own scale uncertainty from its packing ensemble (ConditionResponse::
  // model_gain_variance), held fixed for a job: it adds model_gain_variance · rise riseᵀ to the
  // covariance (the measured rise stands for the model curve, which it matches at the fit).
  double model_gain_variance = 0.0;
  // targets.recording_source = "dem_window": the recording's heat source is one window's mean, and
  // the held model_gain_variance takes that window's sampling error too (HoldModelVariance).
  bool recording_is_window = false;
  std::vector<Observable> observables;
  ExperimentCurve curve;        // as read
};

// One fitted mechanical parameter.
struct FittedParameter {
  std::string name;               // job name, e.g. "dynamic_friction"
  std::vector<std::string> keys;  // SimulationConfig keys it sets
  double lower = 0.0, upper = 1.0, start = 0.5;
};

// The mechanical parameters at x (job order): each value under every config key of its parameter.
MechanicalParameters ThetaOf(const std::vector<FittedParameter>& parameters, const std::vector<double>& x);

// The resolved job: paths absolute, curves read, parameters mapped to config keys.
struct Job {
  JobFile spec;
  std::filesystem::path path;         // the job file
  std::filesystem::path drum_config;  // absolute
  std::vector<ConditionData> data;    // experiments in table order (sorted by name)
  std::vector<FittedParameter> parameters;
  std::string effective_toml;         // the job after --set overrides
  std::uint64_t fingerprint = 0;      // of the data and targets: a log of another job is refused

  MechanicalParameters Theta(const std::vector<double>& x) const;
  std::vector<double> Start() const;
};

// The objective's view of one measured curve: σ = std/sqrt(repeats) (or std) ⊕ the floor.
ConditionData MakeConditionData(const ExperimentCurve& curve, const TargetsSpec& targets, std::string name = {});

// A flow observable measured from a frame folder's flow recording (thermography/flow.h).
struct FrameObservable {
  double mean = 0.0;
  double standard_error = std::nan("");  // blocked over the frames; NaN with too few of them
  std::size_t frames = 0;                // frames with a bed, used
};
// What a frame folder gives a job: its temperature-rise curve and, when the folder has a flow
// recording, the flow observables measured from it by name (JobObservableNames()).
struct FrameFolder {
  ExperimentCurve curve;
  std::filesystem::path flow_recording;  // empty: the folder has none
  std::map<std::string, FrameObservable> observables;
  CameraView camera;  // of the flow recording (its manifest's drum circle and rotation)
};
// Reads an experiment given as a frame folder (thermography import). Set by the CLI when the
// thermography module provides its import; without it such an experiment is a ConfigError.
using FramesImporter = std::function<FrameFolder(const std::filesystem::path& folder, const std::string& condition)>;
void SetFramesImporter(FramesImporter importer);

// Parses, checks and resolves a job. Throws config::ConfigError (file:line:column and key) for
// bad keys and values, InputError for unreadable curves.
Job LoadJob(const std::filesystem::path& path, const std::vector<std::string>& overrides = {});
Job LoadJob(const config::Document& doc);

// Names of the mechanical parameters a job may fit.
const std::vector<std::string>& MechanicalParameterNames();

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_JOB_H_
