#include "drumlab/calibration/bed_render.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <fmt/format.h>

#include "drumlab/core/errors.h"

namespace drumlab::calibration {

std::vector<thermography::Particle> ProjectBedFrame(const solver::ThermalWindow& window, std::size_t frame,
                                                    std::span<const double> temperature_K, double drum_radius_m,
                                                    const thermography::SceneOptions& scene) {
  const solver::BedFrames& bed = window.bed;
  const std::size_t n = window.particles();
  if (frame >= bed.frames())
    throw UsageError(fmt::format("bed frame {} of a window with {} bed frames{}", frame, bed.frames(),
                                 bed.frames() == 0 ? " (recorded without them, or before drumlab kept them)" : ""));
  if (temperature_K.size() != n)
    throw UsageError(fmt::format("ProjectBedFrame: {} temperatures for {} particles", temperature_K.size(), n));
  const std::span<const float> xy = bed.Positions(frame);
  const std::span<const float> z = bed.Axial(frame);
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return z[a] < z[b]; });
  std::vector<double> x(n), y(n), r(n), t(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = order[k];
    x[k] = xy[2 * i];
    y[k] = xy[2 * i + 1];
    r[k] = window.geometry.radius_m[i];
    t[k] = temperature_K[i];
  }
  return thermography::ProjectParticles(x, y, r, t, drum_radius_m, scene);
}

thermography::SceneOptions BedScene(const thermography::SceneOptions& scene, const solver::ThermalWindow& window,
                                    std::size_t frame, std::span<const double> temperature_K,
                                    double drum_radius_m) {
  thermography::SceneOptions s = scene;
  s.particles = ProjectBedFrame(window, frame, temperature_K, drum_radius_m, scene);
  return s;
}

std::vector<std::vector<double>> ReplayParticleRises(const solver::ThermalWindow& window,
                                                     const solver::ThermalConfig& thermal,
                                                     const solver::EffectsConfig& effects, double lambda,
                                                     const std::vector<double>& times_s) {
  if (times_s.empty()) return {};
  const std::size_t n = window.particles();
  std::vector<double> row_time;
  std::vector<std::vector<double>> rows;
  const solver::ReplayModel model = solver::BuildReplayModel(window, thermal);
  const solver::ThermalCurve curve = solver::IntegrateReplay(
      window, model, thermal, effects, times_s.back(), 20221121, [&](const solver::ThermalNetwork& net) {
        row_time.push_back(net.time_s());
        std::vector<double>& rise = rows.emplace_back(n);
        for (std::size_t i = 0; i < n; ++i) rise[i] = net.Temperature_K(i, lambda) - thermal.initial_temperature_K;
      });
  std::vector<std::vector<double>> out;
  for (double t : times_s) {
    std::size_t best = 0;
    for (std::size_t k = 1; k < row_time.size(); ++k)
      if (std::abs(row_time[k] - t) < std::abs(row_time[best] - t)) best = k;
    std::vector<double> rise = rows[best];
    for (double& v : rise) v *= curve.camera_gain;  // the camera sees gain x the true rise
    out.push_back(std::move(rise));
  }
  return out;
}

thermography::ConditionBed WindowConditionBed(std::shared_ptr<const solver::ThermalWindow> window,
                                              std::vector<std::vector<double>> deviation_K, double drum_radius_m,
                                              const thermography::SceneOptions& scene) {
  if (!window) throw UsageError("WindowConditionBed: no window");
  const std::size_t n = window->particles();
  for (const auto& d : deviation_K)
    if (d.size() != n) throw UsageError(fmt::format("WindowConditionBed: {} deviations for {} particles", d.size(), n));
  thermography::ConditionBed bed;
  bed.frames = window->bed.frames();
  bed.frame_rate_hz = window->bed.frame_rate_hz;
  bed.particles = [window, deviation = std::move(deviation_K), drum_radius_m, scene](
                      std::size_t frame, std::size_t reading, double bed_K) {
    std::vector<double> t(window->particles(), bed_K);
    if (!deviation.empty()) {
      const std::vector<double>& d = deviation[std::min(reading, deviation.size() - 1)];
      for (std::size_t i = 0; i < t.size(); ++i) t[i] += d[i];
    }
    return ProjectBedFrame(*window, frame, t, drum_radius_m, scene);
  };
  return bed;
}

}  // namespace drumlab::calibration
