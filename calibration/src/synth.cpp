#include "drumlab/calibration/synth.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <string_view>

#include <fmt/format.h>

#include "drumlab/calibration/bed_render.h"
#include "drumlab/core/config.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/thermography/experiment_frames.h"

namespace drumlab::calibration {

void SynthSpec::Check(config::Problems& p) const {
  if (rpm.size() != particles.size()) p.Add("particles", "needs one entry per entry of `rpm`");
  if (rpm.empty()) p.Add("rpm", "at least one condition is needed");
  for (std::size_t i = 1; i < times_s.size(); ++i) {
    if (!(times_s[i] > times_s[i - 1])) p.Add("times_s", "must increase");
  }
  if (times_s.size() < 2) p.Add("times_s", "at least two reading times are needed");
}

std::vector<Condition> SynthSpec::Conditions() const {
  std::vector<Condition> out;
  for (std::size_t i = 0; i < rpm.size() && i < particles.size(); ++i) {
    const int n = static_cast<int>(std::lround(particles[i]));
    out.push_back(Condition{ConditionName(rpm[i], n), rpm[i], n, times_s});
  }
  return out;
}

namespace {

// The noise-free measured rise with the out-of-list perturbations applied (SynthSpec::outside).
std::vector<double> OutsideTruth(const OutsidePerturbations& o, const Condition& c, const ConditionResponse& r,
                                 double lambda) {
  double lambda_c = lambda * std::pow(c.rpm / o.lambda_reference_rpm, o.lambda_rpm_exponent);
  if (o.heater_W != 0.0) {
    if (!(r.dissipated_power_W > 0.0))
      throw UsageError("synth.outside.heater_W needs a model that gives the bed's dissipated power");
    lambda_c += o.heater_W / r.dissipated_power_W;  // the same source, through the same losses
  }
  std::vector<double> truth = r.RiseAt(lambda_c);
  for (std::size_t i = 0; i < truth.size(); ++i) {
    truth[i] *= 1.0 + o.camera_nonlinearity_per_K * truth[i];
    if (i > 0 && c.time_s[i] >= o.camera_step_at_s) truth[i] += o.camera_step_K;
  }
  return truth;
}

}  // namespace

std::vector<ExperimentCurve> SynthesizeCurves(const SynthSpec& spec, ForwardModel& model,
                                              const MechanicalParameters& theta,
                                              const solver::EffectsConfig& effects, double lambda,
                                              std::vector<std::vector<double>>* truth_K) {
  std::mt19937_64 rng(spec.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<ExperimentCurve> curves;
  if (truth_K) truth_K->clear();
  for (const Condition& c : spec.Conditions()) {
    const ConditionResponse r = model.Evaluate(theta, c, effects);
    if (const std::string why = r.Validate(c); !why.empty()) throw RuntimeFailure("synthetic experiment: " + why);
    const std::vector<double> truth = OutsideTruth(spec.outside, c, r, lambda);
    if (truth_K) truth_K->push_back(truth);
    ExperimentCurve curve;
    curve.condition = c.name;
    curve.rpm = c.rpm;
    curve.particles = c.particles;
    curve.time_s = c.time_s;
    for (int k = 0; k < spec.repeats; ++k) {
      // Repeat-to-repeat spread: a per-repeat factor (contact with the walls, ROI placement,
      // packing) on the rise, plus camera noise per reading; each reading is relative to the
      // repeat's own start, so the first rise is exactly zero.
      const double gain = 1.0 + spec.repeat_gain_spread * normal(rng);
      const double start_noise = spec.noise_K * normal(rng);
      std::vector<double> rep;
      for (std::size_t i = 0; i < truth.size(); ++i) {
        rep.push_back(i == 0 ? 0.0 : gain * truth[i] + spec.noise_K * normal(rng) - start_noise);
      }
      curve.repeats_K.push_back(std::move(rep));
    }
    curve.AggregateRepeats(1);
    curves.push_back(std::move(curve));
  }
  return curves;
}

void WriteSynthRecordings(const SynthSpec& spec, const std::vector<ExperimentCurve>& curves,
                          SolverForwardModel& model, const solver::SimulationConfig& truth, const std::string& mode,
                          const std::filesystem::path& frames_dir) {
  const thermography::SynthFormat format = thermography::ParseSynthFormat(spec.frames_format);
  const std::vector<Condition> conditions = spec.Conditions();
  if (conditions.size() != curves.size())
    throw UsageError(fmt::format("{} curves for {} conditions", curves.size(), conditions.size()));
  const double drum_radius_m = 0.5 * truth.drum.inner_diameter_m;
  for (std::size_t c = 0; c < curves.size(); ++c) {
    const ExperimentCurve& curve = curves[c];
    const std::shared_ptr<const StoredMechanics> mech = model.Mechanics({}, conditions[c], 0);
    if (!mech->window || mech->window->bed.frames() == 0)
      throw RuntimeFailure(fmt::format(
          "condition {}: the truth's DEM window has no bed frames (stored before drumlab kept them, or "
          "thermal.camera_frame_rate_hz = 0); remove its stored windows so that the DEM runs again",
          curve.condition));
    std::vector<std::vector<double>> deviation_K;
    if (mode == "replay") {
      deviation_K = ReplayParticleRises(*mech->window, truth.thermal, truth.effects, truth.thermal.lambda, curve.time_s);
      for (std::vector<double>& d : deviation_K) {
        double mean = 0.0;
        for (double v : d) mean += v;
        mean /= static_cast<double>(d.size());
        for (double& v : d) v -= mean;
      }
    }
    const thermography::SceneOptions scene = thermography::ConditionScene(
        spec.frame_width_px, curve.particles, truth.thermal.initial_temperature_K, truth.thermal.wall_temperature_K,
        spec.seed);
    const thermography::ConditionBed bed = WindowConditionBed(mech->window, std::move(deviation_K), drum_radius_m, scene);
    thermography::WriteConditionRecordings(curve, scene, format, ChildPath(frames_dir, curve.condition, "condition"),
                                           &bed);
  }
}

std::string SynthJobToml(const std::vector<ExperimentCurve>& curves, const std::string& curves_file,
                         const std::string& drum_config, const std::string& frames_dir, const std::string& fit_tables) {
  std::ostringstream o;
  o << "# Calibration job of a synthetic experiment for the baseline model (all effects off).\n"
    << "# `drumlab calibrate job.toml` fits " << (fit_tables.empty() ? "lambda" : "the tables at the end")
    << "; `drumlab diagnose job.toml --out D` runs as is.\n"
    << "name = \"synthetic\"\n"
    << "drum_config = " << config::TomlString(drum_config) << "\n\n";
  for (const ExperimentCurve& c : curves) {
    if (frames_dir.empty()) {
      o << "[experiments." << config::KeyPart(c.condition) << "]\ncurves = " << config::TomlString(curves_file)
        << "\n\n";
    } else {
      o << "[experiments." << config::KeyPart(c.condition) << "]\nframes = "
        << config::TomlString(frames_dir + "/" + c.condition) << "\nrpm = " << config::TomlNumber(c.rpm)
        << "\nparticles = " << c.particles << "\n\n";
    }
  }
  // Every curve and frame of a synthetic experiment is the replay of one DEM window per condition:
  // its heat source carries that window's sampling error (TargetsSpec::recording_source).
  const std::string source_key =
      "# The recordings are replays of one DEM window per condition (their heat source is one window's mean).\n"
      "recording_source = \"dem_window\"\n";
  std::string tables = fit_tables.empty()
                           ? "[lambda]\nmode = \"shared\"\n\n[algorithm]\nname = \"SBPLX\"\nscreen_points = 1\n"
                             "max_evaluations = 20\n"
                           : fit_tables;
  // A [targets] table of the fit tables takes the key; without one the job gets its own.
  std::size_t at = std::string::npos;
  for (std::size_t line = 0; line < tables.size();) {
    const std::size_t end = std::min(tables.find('\n', line), tables.size());
    std::string_view l(tables.data() + line, end - line);
    while (!l.empty() && (l.back() == ' ' || l.back() == '\t' || l.back() == '\r')) l.remove_suffix(1);
    if (l == "[targets]") {
      if (end == tables.size()) tables += '\n';
      at = end + 1;
      break;
    }
    line = end + 1;
  }
  if (at == std::string::npos) o << "[targets]\n" << source_key << "\n" << tables;
  else o << tables.substr(0, at) << source_key << tables.substr(at);
  return o.str();
}

}  // namespace drumlab::calibration
