#include "drumlab/calibration/solver_model.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <map>

#include <fmt/format.h>

#include "drumlab/core/blocking.h"
#include "drumlab/core/curves.h"
#include "drumlab/core/errors.h"
#include "drumlab/thermography/flow.h"
#include "internal.h"

namespace drumlab::calibration {

namespace {

// The camera's view as a scene: the drum circle in the camera's pixel coordinates, in the
// smallest image that holds the drum, its ring and the curves' ROI (the analysis looks only inside
// the drum circle, the ROI's mean only at its pixels); no noise, mesh or reflection.
thermography::SceneOptions CameraScene(const CameraView& view) {
  thermography::SceneOptions scene;
  scene.drum = {view.drum_cx_px, view.drum_cy_px, view.drum_r_px};
  const double margin = scene.ring_width_px + 2.0;
  double right = view.drum_cx_px + view.drum_r_px + margin, bottom = view.drum_cy_px + view.drum_r_px + margin;
  if (view.curve_roi) {
    const thermography::Roi& roi = *view.curve_roi;
    if (roi.shape == thermography::Roi::Shape::kRect) {
      right = std::max(right, static_cast<double>(roi.x) + roi.width);
      bottom = std::max(bottom, static_cast<double>(roi.y) + roi.height);
    }
    for (const auto& [x, y] : roi.vertices) {
      right = std::max(right, x + 1.0);
      bottom = std::max(bottom, y + 1.0);
    }
  }
  scene.width = static_cast<int>(std::ceil(right));
  scene.height = static_cast<int>(std::ceil(bottom));
  scene.netd_K = 0.0;
  return scene;
}

// What the camera sees of a window's bed (thermography/flow.h), each bed frame drawn through the
// camera's view (the drum circle in pixels, the drum's radius in metres):
// - the flow observables: the same AnalyseBed as the recording's frames; the mean over the frames
//   and its blocked standard error, as the recording's are summarised;
// - the ROI's share of the bed's rise: the particles drawn kContrastK above the back wall
//   (RenderFrame's true temperature, the recordings' own rasterisation), the ROI's mean excess in
//   units of that contrast, averaged over the frames. A recording's ROI mean rises by this share
//   of its bed's rise, since the back wall it sees between the discs and above the free surface
//   does not heat (the recordings draw it at its start temperature).
FrameFlow MeasureWindowView(const solver::ThermalWindow& window, const CameraView& view, double drum_radius_m) {
  const thermography::SceneOptions scene = CameraScene(view);
  thermography::BedOptions options;
  options.rotation = view.clockwise ? thermography::RotationSense::kClockwise
                                    : thermography::RotationSense::kCounterClockwise;
  std::vector<std::int32_t> roi_pixels;
  if (view.curve_roi) roi_pixels = thermography::RoiPixelIndices(*view.curve_roi, scene.width, scene.height);
  const std::size_t n = window.particles();
  std::vector<double> x(n), y(n);
  // A contrast far above float's resolution at room temperature (RenderFrame's pixels are float).
  constexpr double kContrastK = 100.0;
  const std::vector<double> warm(n, scene.background_K + kContrastK);
  const auto wall_K = static_cast<float>(scene.background_K);
  std::vector<thermography::BedFlow> frames;
  double share = 0.0;
  for (std::size_t k = 0; k < window.bed.frames(); ++k) {
    const std::span<const float> p = window.bed.Positions(k);
    for (std::size_t i = 0; i < n; ++i) {
      x[i] = p[2 * i];
      y[i] = p[2 * i + 1];
    }
    if (view.flow_observables) {
      frames.push_back(thermography::FlowOf(
          thermography::AnalyseParticleBed(x, y, window.geometry.radius_m, drum_radius_m, scene, options)));
    }
    if (!roi_pixels.empty()) {
      thermography::SceneOptions drawn = scene;
      drawn.particles = thermography::ProjectParticles(x, y, window.geometry.radius_m, warm, drum_radius_m, scene);
      const thermography::RenderedFrame frame = thermography::RenderFrame(drawn, 0.0, scene.background_K, k);
      double excess = 0.0;
      for (std::int32_t q : roi_pixels) excess += frame.true_object_K[static_cast<std::size_t>(q)] - wall_K;
      share += excess / (kContrastK * static_cast<double>(roi_pixels.size()));
    }
  }
  FrameFlow out;
  if (!roi_pixels.empty() && window.bed.frames() > 0) {
    out.roi_share = share / static_cast<double>(window.bed.frames());
    if (!(out.roi_share > 1e-3)) {
      throw RuntimeFailure(fmt::format(
          "the curves' ROI {} sees {:.2g} of the model's bed drawn through the camera's view (drum circle {},{},{} px; "
          "{} bed frames): the ROI's mean cannot be the bed's rise; check the recording manifest's `roi` and `drum`",
          view.curve_roi->ToString(), out.roi_share, view.drum_cx_px, view.drum_cy_px, view.drum_r_px,
          window.bed.frames()));
    }
  }
  if (!view.flow_observables) return out;
  const thermography::FlowSummary summary = thermography::SummariseFlow(frames, options.rotation);
  for (const auto& [name, stat] : summary.observables) {
    if (!std::isfinite(stat.mean) || !std::isfinite(stat.standard_error)) continue;  // absent: the residual says so
    out.observables[name] = stat.mean;
    out.observable_std[name] = stat.standard_error;
  }
  return out;
}

double* ContactField(solver::PairCoefficients& pair, const std::string& name) {
  if (name == "static_friction") return &pair.static_friction;
  if (name == "dynamic_friction") return &pair.dynamic_friction;
  if (name == "rolling_friction") return &pair.rolling_friction;
  if (name == "restitution") return &pair.restitution;
  return nullptr;
}

// A curve at `times`, linear between its points and clamped at the ends.
std::vector<double> AtTimes(const std::vector<double>& t, const std::vector<double>& y,
                            const std::vector<double>& times) {
  std::vector<double> out;
  out.reserve(times.size());
  for (double x : times) out.push_back(InterpolateLinear(t, y, x, OutsideRange::kClamp));
  return out;
}

// The relative variance of one window's mean heat source (the heat the particles absorb per
// second of each block at λ = 1, blocked like the observables). The model curve's scale is this
// one window's realisation of a chaotic flow, so its error goes 1 : 1 into λ. An upper estimate:
// the power oscillates with the avalanches, so blocks of a tenth of the window scatter more than
// whole windows do (1.8-5.7x the spread of four packings' means on data/embedded,
// docs/calibration.md).
double WindowGainVariance(const solver::ThermalWindow& window) {
  std::vector<double> power;
  for (const solver::ThermalWindow::Block& b : window.blocks) {
    if (!(b.covered_s > 0.0)) continue;
    double joules = 0.0;
    for (const auto& per_particle : b.absorbed_J) {
      for (double a : per_particle) joules += a;
    }
    power.push_back(joules / b.covered_s);
  }
  const BlockedMean blocked = BlockedMeanAndError(power);
  const double relative = blocked.mean > 0.0 ? blocked.standard_error / blocked.mean : 0.0;
  return relative * relative;
}

}  // namespace

SolverForwardModel::SolverForwardModel(solver::SimulationConfig base, MechanicsSource* source, std::string mode)
    : base_(std::move(base)), source_(source), mode_(std::move(mode)) {
  if (source_ == nullptr) throw UsageError("SolverForwardModel: no mechanics source");
  if (mode_ != "lumped" && mode_ != "replay") {
    throw UsageError("SolverForwardModel: mode `" + mode_ + "`; expected lumped or replay");
  }
}

solver::SimulationConfig SolverForwardModel::ConfigFor(const solver::SimulationConfig& base,
                                                       const MechanicalParameters& theta, const Condition& condition) {
  solver::SimulationConfig config = base;
  config.drum.rpm = condition.rpm;
  config.particles.count = condition.particles;
  for (const auto& [key, value] : theta.values) {
    // contact.<pair>.<coefficient>
    const std::string prefix = "contact.";
    double* field = nullptr;
    if (key.rfind(prefix, 0) == 0) {
      const std::string rest = key.substr(prefix.size());
      const auto dot = rest.find('.');
      if (dot != std::string::npos) {
        const std::string pair = rest.substr(0, dot), name = rest.substr(dot + 1);
        if (pair == "particle_particle") field = ContactField(config.contact.particle_particle, name);
        if (pair == "particle_wall") field = ContactField(config.contact.particle_wall, name);
      }
    }
    if (field == nullptr) throw UsageError("calibration parameter key `" + key + "` is not a contact coefficient");
    *field = value;
  }
  // Coulomb: the static coefficient is never below the dynamic one.
  for (solver::PairCoefficients* p : {&config.contact.particle_particle, &config.contact.particle_wall}) {
    p->static_friction = std::max(p->static_friction, p->dynamic_friction);
  }
  return config;
}

solver::SimulationConfig SolverForwardModel::PackingConfig(const MechanicalParameters& theta, const Condition& condition,
                                                          int packing) const {
  solver::SimulationConfig config = ConfigFor(base_, theta, condition);
  config.particles.seed += static_cast<std::uint64_t>(packing);
  config.particles.packings = 1;
  return config;
}

double SolverForwardModel::PendingParticleSteps(const MechanicalParameters& theta, const Condition& condition) const {
  double steps = 0.0;
  for (int k = 0; k < Packings(); ++k) steps += source_->PendingParticleSteps(PackingConfig(theta, condition, k));
  return steps;
}

std::shared_ptr<const StoredMechanics> SolverForwardModel::Mechanics(const MechanicalParameters& theta,
                                                                     const Condition& condition, int packing) {
  MechanicsKey key{theta.values, condition.rpm, condition.particles, packing};
  std::promise<std::shared_ptr<const StoredMechanics>> promise;
  std::shared_future<std::shared_ptr<const StoredMechanics>> future;
  bool owner = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = cache_.find(key);
    if (it == cache_.end()) {
      future = promise.get_future().share();
      cache_.emplace(std::move(key), future);
      owner = true;
    } else {
      future = it->second;
    }
  }
  if (owner) {
    // One drum run per key even when several threads ask at once; the others wait on it.
    try {
      auto m = std::make_shared<StoredMechanics>(source_->Get(PackingConfig(theta, condition, packing), theta, condition));
      // Once per window: a lumped evaluation costs microseconds, summing the window is not free.
      m->window_gain_variance = m->window ? WindowGainVariance(*m->window) : 0.0;
      promise.set_value(std::move(m));
    } catch (...) {
      promise.set_exception(std::current_exception());
    }
  }
  return future.get();
}

void SolverForwardModel::Prefetch(const MechanicalParameters& theta, const std::vector<Condition>& conditions,
                                  int slots) {
  std::vector<std::pair<std::size_t, int>> tasks;
  for (std::size_t c = 0; c < conditions.size(); ++c) {
    for (int k = 0; k < Packings(); ++k) tasks.emplace_back(c, k);
  }
  const int n = static_cast<int>(tasks.size());
  std::vector<std::exception_ptr> failed(tasks.size());
  // Every exception is caught inside the parallel region (one escaping it would end the process).
#pragma omp parallel for schedule(dynamic, 1) num_threads(std::max(1, std::min(slots, n))) if (slots > 1 && n > 1)
  for (int t = 0; t < n; ++t) {
    try {
      (void)Mechanics(theta, conditions[tasks[t].first], tasks[t].second);
    } catch (...) {
      failed[t] = std::current_exception();
    }
  }
  for (const std::exception_ptr& e : failed) {
    if (e) std::rethrow_exception(e);
  }
}

ConditionResponse SolverForwardModel::EvaluatePacking(const StoredMechanics& mech, const Condition& condition,
                                                      const solver::EffectsConfig& effects) {
  ConditionResponse r;
  r.time_s = condition.time_s;
  r.observables = mech.observables;
  r.observable_std = mech.observable_std;
  r.dissipated_power_W = mech.lumped.absorbed_power_W;
  r.drive_power_W = mech.drive_power_W;
  r.heat_capacity_J_K = mech.lumped.heat_capacity_J_K;
  r.model_gain_variance = mech.window_gain_variance;
  r.window_gain_variance = mech.window_gain_variance;
  if (condition.camera) {
    if (!mech.window || mech.window->bed.frames() == 0) {
      throw RuntimeFailure(fmt::format(
          "{}: the job's camera sees the model's bed (flow observables or the curves' ROI from frames), but this "
          "stored window keeps no bed frames "
          "(recorded before drumlab kept them, or with thermal.camera_frame_rate_hz = 0); remove the window from the "
          "store to record it anew",
          condition.name));
    }
    std::shared_ptr<const FrameFlow> flow;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (const auto it = frame_flow_.find(FrameFlowKey{mech.window.get(), condition.camera->ToString()});
          it != frame_flow_.end())
        flow = it->second;
    }
    if (!flow) {
      // Measured outside the lock (a few ms a frame); a second thread measuring the same window
      // gets the same numbers, and the first one stored is kept.
      auto computed = std::make_shared<const FrameFlow>(
          MeasureWindowView(*mech.window, *condition.camera, 0.5 * base_.drum.inner_diameter_m));
      std::lock_guard<std::mutex> lock(mutex_);
      flow = frame_flow_.emplace(FrameFlowKey{mech.window.get(), condition.camera->ToString()}, std::move(computed))
                 .first->second;
    }
    for (const auto& [name, value] : flow->observables) r.observables[name] = value;
    for (const auto& [name, value] : flow->observable_std) r.observable_std[name] = value;
    r.roi_share = flow->roi_share;
  }
  solver::ThermalCurve curve;
  if (mode_ == "lumped" || !mech.window) {
    curve = solver::LumpedCurve(mech.lumped, base_.thermal, effects, condition.time_s);
    r.offset_K = curve.mean_rise_ambient_K;
    r.unit_K = curve.mean_rise_source_K;
  } else {
    std::shared_ptr<const solver::ReplayModel> replay;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& slot = replay_[mech.window.get()];
      if (!slot) slot = std::make_shared<solver::ReplayModel>(solver::BuildReplayModel(*mech.window, base_.thermal));
      replay = slot;
    }
    const double duration = condition.time_s.empty() ? 0.0 : condition.time_s.back();
    curve = solver::IntegrateReplay(*mech.window, *replay, base_.thermal, effects, duration);
    r.offset_K = AtTimes(curve.time_s, curve.mean_rise_ambient_K, condition.time_s);
    r.unit_K = AtTimes(curve.time_s, curve.mean_rise_source_K, condition.time_s);
  }
  // The camera sees gain x the true rise (effects.camera_gain), of which its ROI sees roi_share;
  // both linear parts scale.
  for (double& v : r.offset_K) v *= curve.camera_gain * r.roi_share;
  for (double& v : r.unit_K) v *= curve.camera_gain * r.roi_share;
  return r;
}

ConditionResponse SolverForwardModel::Evaluate(const MechanicalParameters& theta, const Condition& condition,
                                               const solver::EffectsConfig& effects) {
  const int k_max = std::max(1, base_.particles.packings);
  ConditionResponse r = EvaluatePacking(*Mechanics(theta, condition, 0), condition, effects);
  if (k_max == 1) return r;
  // The ensemble mean of the K packings (linear parts, power, observables) and its spread.
  const double inv = 1.0 / k_max;
  std::vector<double> final_unit = {r.unit_K.empty() ? 0.0 : r.unit_K.back()};
  std::map<std::string, std::vector<double>> obs, obs_err;
  auto add_observables = [&](const ConditionResponse& x) {
    for (const auto& [name, v] : x.observables) obs[name].push_back(v);
    for (const auto& [name, v] : x.observable_std) obs_err[name].push_back(v);
  };
  add_observables(r);
  for (double& v : r.offset_K) v *= inv;
  for (double& v : r.unit_K) v *= inv;
  r.dissipated_power_W *= inv;
  r.drive_power_W *= inv;
  r.heat_capacity_J_K *= inv;
  r.roi_share *= inv;
  for (int k = 1; k < k_max; ++k) {
    const ConditionResponse x = EvaluatePacking(*Mechanics(theta, condition, k), condition, effects);
    for (std::size_t i = 0; i < r.offset_K.size(); ++i) {
      r.offset_K[i] += inv * x.offset_K[i];
      r.unit_K[i] += inv * x.unit_K[i];
    }
    r.dissipated_power_W += inv * x.dissipated_power_W;
    r.drive_power_W += inv * x.drive_power_W;
    r.heat_capacity_J_K += inv * x.heat_capacity_J_K;
    r.roi_share += inv * x.roi_share;
    final_unit.push_back(x.unit_K.empty() ? 0.0 : x.unit_K.back());
    add_observables(x);
  }
  auto mean_std = [](const std::vector<double>& v) {
    double m = 0.0, ss = 0.0;
    for (double x : v) m += x;
    m /= static_cast<double>(v.size());
    for (double x : v) ss += (x - m) * (x - m);
    return std::pair<double, double>{m, v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0};
  };
  r.packings = k_max;
  const auto [u_mean, u_std] = mean_std(final_unit);
  // The spread of the packings' final rises, which holds each window's own error too. Not floored
  // by the windows' blocked errors as the observables are: the heat source oscillates with the
  // avalanches, and ten blocks of a window overstate its error (docs/calibration.md).
  r.window_gain_variance = u_mean > 0.0 ? u_std * u_std / (u_mean * u_mean) : 0.0;
  r.model_gain_variance = r.window_gain_variance / k_max;
  // An observable's error: the spread of the packings' means (which holds each window's own
  // sampling error too) over sqrt(K), never below the windows' combined sampling error.
  for (const auto& [name, v] : obs) {
    const auto [m, s] = mean_std(v);
    r.observables[name] = m;
    double err2 = 0.0;
    for (double e : obs_err[name]) err2 += e * e;
    r.observable_std[name] = std::max(s / std::sqrt(static_cast<double>(k_max)), std::sqrt(err2) / k_max);
  }
  return r;
}

ConditionResponse SolverForwardModel::EvaluateOnePacking(const MechanicalParameters& theta, const Condition& condition,
                                                         const solver::EffectsConfig& effects, int packing) {
  if (packing < 0) throw UsageError(fmt::format("packing {}: expected 0 or more", packing));
  return EvaluatePacking(*Mechanics(theta, condition, packing), condition, effects);
}

std::string SolverForwardModel::Identity() const {
  solver::SimulationConfig c = base_;
  c.run.threads = 1;  // threads do not change a result's identity
  return "mode = " + mode_ + "\nsource = " + source_->Identity() + "\n" + solver::ToToml(c);
}

std::string SolverForwardModel::Describe() const {
  return "solver " + mode_ + " thermal model on stored mechanics (" + source_->Describe() + ")";
}

JobModel MakeJobModel(const std::filesystem::path& drum_config, const std::vector<std::string>& overrides,
                      const WindowStore& store, const std::string& mode, int threads_per_run) {
  if (drum_config.empty()) throw UsageError("the job names no drum_config; the solver model needs one");
  config::Document doc = config::Document::FromFile(drum_config);
  doc.Override(overrides);
  JobModel m;
  m.base = solver::LoadSimulationConfig(doc, {"calibration", "diagnosis", "synth"});
  std::string use = mode;
  if (use.empty()) use = (m.base.thermal.mode == "lumped" || m.base.thermal.mode == "replay") ? m.base.thermal.mode : "replay";
  m.source = std::make_unique<DemMechanicsSource>(store, threads_per_run, m.base);
  m.model = std::make_unique<SolverForwardModel>(m.base, m.source.get(), use);
  return m;
}

}  // namespace drumlab::calibration
