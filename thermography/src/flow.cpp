#include "drumlab/thermography/flow.h"

#include <vector>

#include <fmt/format.h>

#include "drumlab/core/blocking.h"
#include "drumlab/core/errors.h"

namespace drumlab::thermography {

namespace {

constexpr double kModelContrastK = 10.0;  // any contrast well above min_contrast_K: Otsu scales with it

double NumberOrNan(const nlohmann::json& j, const std::string& key, const std::string& source) {
  if (!j.contains(key)) throw InputError(fmt::format("{}: key `{}` missing", source, key));
  const nlohmann::json& v = j.at(key);
  if (v.is_null()) return std::nan("");
  if (!v.is_number()) throw InputError(fmt::format("{}: key `{}` must be a number or null", source, key));
  return v.get<double>();
}

nlohmann::json NullIfNan(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

BedFlow FlowOf(const BedAnalysis& bed) { return {bed.found, bed.reason, bed.flow}; }

FlowSummary SummariseFlow(std::span<const BedFlow> frames, RotationSense rotation) {
  FlowSummary s;
  s.frames = frames.size();
  s.rotation = rotation;
  for (const BedFlow& f : frames) {
    if (f.found) ++s.frames_used;
    else ++s.excluded[f.reason];
  }
  std::vector<double> series;
  for (const BedFlowField& field : BedFlowFields()) {
    series.clear();
    for (const BedFlow& f : frames)
      if (f.found) series.push_back(f.observables.*field.member);
    FlowStatistic& stat = s.observables[field.name];
    if (series.empty()) continue;
    const BlockedMean blocked = BlockedMeanAndError(series);
    stat.mean = blocked.mean;
    if (series.size() >= 2) {
      double ss = 0.0;
      for (double v : series) ss += (v - blocked.mean) * (v - blocked.mean);
      stat.frame_std = std::sqrt(ss / static_cast<double>(series.size() - 1));
    }
    if (series.size() >= 4) stat.standard_error = blocked.standard_error;
  }
  return s;
}

nlohmann::json FlowSummary::ToJson() const {
  nlohmann::json j;
  j["frames"] = frames;
  j["frames_used"] = frames_used;
  j["excluded"] = nlohmann::json::object();
  for (const auto& [reason, n] : excluded) j["excluded"][reason] = n;
  j["rotation"] = ToString(rotation);
  j["standard_error"] = "blocked (Flyvbjerg & Petersen 1989) over the frames used, in order";
  j["observables"] = nlohmann::json::object();
  for (const BedFlowField& field : BedFlowFields()) {
    const auto it = observables.find(field.name);
    const FlowStatistic stat = it == observables.end() ? FlowStatistic{} : it->second;
    j["observables"][field.name] = {{"mean", NullIfNan(stat.mean)},
                                    {"frame_std", NullIfNan(stat.frame_std)},
                                    {"standard_error", NullIfNan(stat.standard_error)}};
  }
  return j;
}

FlowSummary FlowSummary::FromJson(const nlohmann::json& j, const std::string& source) {
  FlowSummary s;
  try {
    s.frames = j.at("frames").get<std::size_t>();
    s.frames_used = j.at("frames_used").get<std::size_t>();
    for (const auto& [reason, n] : j.at("excluded").items()) s.excluded[reason] = n.get<std::size_t>();
    s.rotation = ParseRotationSense(j.at("rotation").get<std::string>());
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: frames, frames_used, excluded and rotation expected: {}", source, e.what()));
  }
  if (!j.contains("observables") || !j.at("observables").is_object())
    throw InputError(fmt::format("{}: key `observables` missing", source));
  for (const BedFlowField& field : BedFlowFields()) {
    const std::string where = fmt::format("{}: observables.{}", source, field.name);
    if (!j.at("observables").contains(field.name)) throw InputError(where + ": missing");
    const nlohmann::json& o = j.at("observables").at(field.name);
    s.observables[field.name] = {NumberOrNan(o, "mean", where), NumberOrNan(o, "frame_std", where),
                                 NumberOrNan(o, "standard_error", where)};
  }
  return s;
}

BedAnalysis AnalyseParticleBed(std::span<const double> x_m, std::span<const double> y_m,
                               std::span<const double> radius_m, double drum_radius_m, const SceneOptions& scene,
                               const BedOptions& options) {
  if (x_m.empty()) {
    BedAnalysis none;
    none.reason = "no particles";
    return none;
  }
  SceneOptions model = scene;
  const std::vector<double> temperature_K(
      x_m.size(), scene.background_K + (options.bed_warmer ? kModelContrastK : -kModelContrastK));
  model.particles = ProjectParticles(x_m, y_m, radius_m, temperature_K, drum_radius_m, scene);
  model.netd_K = 0.0;
  model.mesh_pattern = false;
  model.reflection_K = 0.0;
  const RenderedFrame frame = RenderFrame(model, 0.0, model.background_K);
  return AnalyseBed(frame.true_object_K, model.width, model.height, model.drum, options);
}

}  // namespace drumlab::thermography
