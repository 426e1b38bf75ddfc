#include "drumlab/calibration/emulated_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "drumlab/core/config_visitors.h"
#include "drumlab/core/errors.h"
#include "hash.h"

namespace drumlab::calibration {

namespace {

constexpr const char* kLogUnitRise = "log_unit_rise";
constexpr const char* kLogPower = "log_power_W";

// The λ = 1 rise at the last reading: the scale of the heat source as the curve sees it.
double FinalUnitRise(const ConditionResponse& r) { return r.unit_K.empty() ? NAN : r.unit_K.back(); }

}  // namespace

ParameterBox BoxOf(const std::vector<FittedParameter>& parameters) {
  ParameterBox box;
  for (const auto& p : parameters) {
    box.names.push_back(p.name);
    box.lower.push_back(p.lower);
    box.upper.push_back(p.upper);
  }
  return box;
}

std::size_t ReferencePoint(const std::vector<FittedParameter>& parameters, const std::vector<std::vector<double>>& x) {
  std::size_t reference = 0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < x.size(); ++k) {
    double r2 = 0.0;
    for (std::size_t i = 0; i < parameters.size(); ++i) {
      const double u = (x[k][i] - parameters[i].lower) / (parameters[i].upper - parameters[i].lower) - 0.5;
      r2 += u * u;
    }
    if (r2 < best) {
      best = r2;
      reference = k;
    }
  }
  return reference;
}

std::vector<OutputSamples> EmulatedOutputs(const ConditionDesign& design) {
  std::vector<OutputSamples> out;
  if (design.responses.empty()) return out;
  OutputSamples unit{kLogUnitRise, {}, {}}, power{kLogPower, {}, {}};
  // On the log scale a relative variance is an absolute one: model_gain_variance is the relative
  // variance of the window's heat source (ConditionResponse), which scales both the rise and P.
  for (const ConditionResponse& r : design.responses) {
    unit.values.push_back(std::log(FinalUnitRise(r)));
    unit.noise_variance.push_back(r.model_gain_variance);
    power.values.push_back(std::log(r.dissipated_power_W));
    power.noise_variance.push_back(r.model_gain_variance);
  }
  out.push_back(std::move(unit));
  if (std::all_of(power.values.begin(), power.values.end(), [](double v) { return std::isfinite(v); })) {
    out.push_back(std::move(power));
  }
  for (const auto& [name, value] : design.responses.front().observables) {
    OutputSamples o{name, {}, {}};
    for (const ConditionResponse& r : design.responses) {
      const auto it = r.observables.find(name);
      if (it == r.observables.end()) {
        throw RuntimeFailure(fmt::format("emulator design of {}: observable {} missing at some design points",
                                         design.condition.name, name));
      }
      o.values.push_back(it->second);
      const auto s = r.observable_std.find(name);
      o.noise_variance.push_back(s == r.observable_std.end() ? 0.0 : s->second * s->second);
    }
    out.push_back(std::move(o));
  }
  return out;
}

namespace {

// One output's beds in one condition: their sum of squares about their mean, degrees of freedom
// and mean own (blocked) noise variance.
struct BedSpread {
  double mean = 0.0, ss = 0.0, noise = 0.0, design_value = 0.0;
  int dof = 0;
};

std::map<std::string, BedSpread> SpreadOfBeds(const ConditionDesign& d) {
  std::map<std::string, BedSpread> out;
  if (d.beds.size() < 2) return out;
  const ConditionDesign beds{d.condition, std::vector<std::vector<double>>(d.beds.size(), d.bed_x), d.beds, {}, {}};
  for (const OutputSamples& o : EmulatedOutputs(beds)) {
    const double k = static_cast<double>(o.values.size());
    BedSpread s;
    for (std::size_t b = 0; b < o.values.size(); ++b) {
      s.mean += o.values[b] / k;
      s.noise += o.noise_variance[b] / k;
    }
    for (double v : o.values) s.ss += (v - s.mean) * (v - s.mean);
    s.dof = static_cast<int>(o.values.size()) - 1;
    s.design_value = o.values[0];
    if (std::isfinite(s.mean) && std::isfinite(s.ss) && std::isfinite(s.noise)) out[o.name] = s;
  }
  return out;
}

}  // namespace

EmulatedModel::EmulatedModel(ForwardModel* inner, std::vector<FittedParameter> parameters,
                             std::vector<ConditionDesign> designs, const GaussianProcessOptions& fit, int threads)
    : inner_(inner), parameters_(std::move(parameters)), box_(BoxOf(parameters_)) {
  box_.Validate();
  std::vector<std::map<std::string, BedSpread>> spreads;
  for (ConditionDesign& d : designs) {
    if (d.x.size() < 2 || d.x.size() != d.responses.size()) {
      throw RuntimeFailure(fmt::format("emulator of {}: {} usable design points; the design needs more that run",
                                       d.condition.name, d.x.size()));
    }
    for (std::size_t k = 0; k < d.responses.size(); ++k) {
      const double u = FinalUnitRise(d.responses[k]);
      if (!(u > 0.0) || !std::isfinite(u)) {
        throw RuntimeFailure(fmt::format("emulator of {}: design point {} has no positive λ = 1 rise ({})",
                                         d.condition.name, k, u));
      }
    }
    spreads.push_back(SpreadOfBeds(d));
  }
  // How far the windows' own error is to be trusted, output by output, pooled over the
  // conditions: the beds' scatter at one θ against their blocked noise. A blocked error of a
  // chaotic flow's mean is an upper estimate where the flow's blocks correlate beyond the block
  // length (the heat source: avalanches; 2-5x the beds' spread on data/embedded); a design
  // fitted with it smooths the response as if it were noise. Scaled down to the beds' spread,
  // never up: a scatter beyond the noise is the scatter from bed to bed, below.
  // With fewer than kMinPooledDof degrees of freedom the ratio is too uncertain to act on (a χ²
  // of 3 dof is below a tenth of its mean one time in 50).
  constexpr int kMinPooledDof = 6;
  struct Pooled {
    double ss = 0.0, noise = 0.0;  // Σ ss, Σ dof · noise
    int dof = 0;
  };
  std::map<std::string, Pooled> pooled;
  for (const auto& s : spreads)
    for (const auto& [name, b] : s) {
      pooled[name].ss += b.ss;
      pooled[name].noise += b.dof * b.noise;
      pooled[name].dof += b.dof;
    }
  for (const auto& [name, p] : pooled) {
    if (p.noise > 0.0 && p.dof >= kMinPooledDof) noise_scale_[name] = std::min(1.0, p.ss / p.noise);
  }
  for (std::size_t c = 0; c < designs.size(); ++c) {
    ConditionDesign& d = designs[c];
    PerCondition pc;
    // The first design's point whose beds were run (EvaluateBeds) stays the reference through the
    // refinements: its curve is stored, and a refinement point nearer the centre would need a window.
    const auto bed = std::find(d.x.begin(), d.x.end(), d.bed_x);
    pc.reference = !d.bed_x.empty() && bed != d.x.end() ? static_cast<std::size_t>(bed - d.x.begin())
                                                        : ReferencePoint(parameters_, d.x);
    for (const auto& [name, b] : spreads[c]) {
      // The scatter from bed to bed at one θ: the beds' spread beyond each window's own noise.
      const double s2 = std::max(0.0, b.ss / b.dof - NoiseScale(name) * b.noise);
      pc.bed_shift[name] = b.mean - b.design_value;
      pc.bed_variance[name] = (1.0 + 1.0 / (b.dof + 1.0)) * s2;
    }
    std::vector<OutputSamples> outputs = EmulatedOutputs(d);
    for (OutputSamples& o : outputs) {
      for (double& v : o.noise_variance) v *= NoiseScale(o.name);
      // One window's sampling error of the heat source, as the design's windows have it on average.
      if (o.name == kLogUnitRise && !o.noise_variance.empty()) {
        pc.window_gain_variance = std::accumulate(o.noise_variance.begin(), o.noise_variance.end(), 0.0) /
                                  static_cast<double>(o.noise_variance.size());
      }
    }
    pc.emulators = EmulatorSet::Fit(d.condition.name, box_, d.x, outputs, fit, threads);
    pc.design = std::move(d);
    conditions_.push_back(std::move(pc));
  }
}

double EmulatedModel::NoiseScale(const std::string& output) const {
  const auto it = noise_scale_.find(output);
  return it == noise_scale_.end() ? 1.0 : it->second;
}

const EmulatedModel::PerCondition& EmulatedModel::Find(const std::string& condition) const {
  for (const auto& c : conditions_) {
    if (c.design.condition.name == condition) return c;
  }
  throw UsageError(fmt::format("emulator: no design for condition {}", condition));
}

const EmulatorSet& EmulatedModel::Emulators(const std::string& condition) const { return Find(condition).emulators; }

std::vector<double> EmulatedModel::X(const MechanicalParameters& theta) const {
  std::vector<double> x;
  for (const auto& p : parameters_) {
    const auto it = theta.values.find(p.keys.front());
    if (it == theta.values.end()) throw UsageError(fmt::format("emulator: θ has no {} ({})", p.name, p.keys.front()));
    x.push_back(it->second);
  }
  return x;
}

std::map<std::string, Prediction> EmulatedModel::Predict(const std::string& condition,
                                                         const std::vector<double>& x) const {
  return Find(condition).emulators.Predict(x);
}

ConditionResponse EmulatedModel::Evaluate(const MechanicalParameters& theta, const Condition& condition,
                                          const solver::EffectsConfig& effects) {
  const PerCondition& pc = Find(condition.name);
  // The reference curve for these effects: the inner model's, once per (condition, effects).
  solver::EffectsConfig copy = effects;
  const std::string key = condition.name + "\n" + config::ToToml(copy, "effects");
  ConditionResponse r;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    auto it = reference_.find(key);
    if (it == reference_.end()) {
      lock.unlock();
      ConditionResponse computed = inner_->Evaluate(ThetaOf(parameters_, pc.design.x[pc.reference]), condition, effects);
      lock.lock();
      it = reference_.emplace(key, std::move(computed)).first;
    }
    r = it->second;
  }
  // The design's responses are the bed's rise (EvaluateDesign leaves the curves' ROI out); the
  // reference curve r, evaluated with it, carries the ROI's share at the reference point, and so
  // does every emulated curve scaled from it.
  const double reference_unit = FinalUnitRise(pc.design.responses[pc.reference]);
  const std::map<std::string, Prediction> p = pc.emulators.Predict(X(theta));
  const Prediction& unit = p.at(kLogUnitRise);
  auto shift = [&](const std::string& name) {
    const auto it = pc.bed_shift.find(name);
    return it == pc.bed_shift.end() ? 0.0 : it->second;
  };
  auto bed_variance = [&](const std::string& name) {
    const auto it = pc.bed_variance.find(name);
    return it == pc.bed_variance.end() ? 0.0 : it->second;
  };
  const double scale = std::exp(unit.mean + shift(kLogUnitRise)) / reference_unit;
  for (double& u : r.unit_K) u *= scale;
  if (const auto it = p.find(kLogPower); it != p.end()) r.dissipated_power_W = std::exp(it->second.mean + shift(kLogPower));
  else r.dissipated_power_W *= scale;
  r.drive_power_W = NAN;  // not emulated: the energy bound needs a DEM window
  // The model's error against a measurement of one bed: the emulator's own error of the mean
  // (the latent variance) and the scatter of one window about the mean beyond its own blocked
  // error (the fitted nugget), which a DEM window's response carries as its sampling error and a
  // recording of one bed carries too; the recording's own blocked error is in its std. Without the
  // nugget the emulator claims a precision no window has. In log space the variance is relative.
  // The recording's bed is not the design's: the scatter from bed to bed (EmulatedModel's header).
  r.model_gain_variance = unit.observation_variance + bed_variance(kLogUnitRise);
  r.window_gain_variance = pc.window_gain_variance;
  r.observables.clear();
  r.observable_std.clear();
  for (const auto& [name, q] : p) {
    if (name == kLogUnitRise || name == kLogPower) continue;
    r.observables[name] = q.mean + shift(name);
    r.observable_std[name] = std::sqrt(std::max(0.0, q.observation_variance) + bed_variance(name));
  }
  return r;
}

std::string EmulatedModel::Describe() const {
  std::size_t points = conditions_.empty() ? 0 : conditions_.front().design.x.size();
  return fmt::format("Gaussian-process emulator of {} design points per condition over {} ({})", points,
                     fmt::join(box_.names, ", "), inner_->Describe());
}

std::string EmulatedModel::Identity() const {
  Fnv1a h;
  for (const auto& c : conditions_) {
    h.Add(c.design.condition.name);
    for (const auto& x : c.design.x) h.Add(x);
    for (const auto& o : EmulatedOutputs(c.design)) {
      h.Add(o.name);
      h.Add(o.values);
      h.Add(o.noise_variance);
    }
    for (const auto& [name, v] : c.bed_shift) {
      h.Add(name);
      h.Add(v);
      h.Add(c.bed_variance.at(name));
    }
  }
  for (const auto& [name, scale] : noise_scale_) {
    h.Add(name);
    h.Add(scale);
  }
  return fmt::format("emulator {:016x} of {} over {}\n{}", h.value(), conditions_.size(), fmt::join(box_.names, ","),
                     inner_->Identity());
}

nlohmann::json EmulatedModel::ToJson(bool with_design) const {
  nlohmann::json j;
  j["parameters"] = box_.names;
  j["lower"] = box_.lower;
  j["upper"] = box_.upper;
  nlohmann::json cs = nlohmann::json::object();
  for (const auto& c : conditions_) {
    nlohmann::json cj;
    cj["design_points"] = c.design.x.size();
    cj["reference_point"] = c.reference;
    cj["beds"] = c.design.beds.size();
    if (with_design) cj["x"] = c.design.x;
    nlohmann::json outs = nlohmann::json::object();
    for (const auto& [name, gp] : c.emulators.emulators()) {
      const LeaveOneOut loo = gp.LeaveOneOutPredictions();
      nlohmann::json o;
      o["loo_rmse"] = loo.rmse;
      o["loo_rms_standardised"] = loo.rms_standardised;
      o["loo_latent_std"] = loo.rms_latent_std;
      o["noise_std"] = loo.mean_noise_std;
      o["length_scales"] = gp.hyperparameters().length_scales;
      o["warnings"] = gp.report().warnings;
      o["noise_scale"] = NoiseScale(name);
      if (const auto it = c.bed_variance.find(name); it != c.bed_variance.end()) {
        o["bed_to_bed_std"] = std::sqrt(it->second);  // the error (1 + 1/K) s_b² it adds, as a std
        o["bed_shift"] = c.bed_shift.at(name);
      }
      if (with_design) {
        o["values"] = gp.data().outputs;
        o["loo_mean"] = loo.mean;
      }
      outs[name] = o;
    }
    cj["outputs"] = outs;
    cs[c.design.condition.name] = cj;
  }
  j["conditions"] = cs;
  return j;
}

}  // namespace drumlab::calibration
