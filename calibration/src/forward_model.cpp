#include "drumlab/calibration/forward_model.h"

#include <cmath>
#include <cstring>
#include <sstream>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "hash.h"
#include "internal.h"

namespace drumlab::calibration {

std::uint64_t MechanicalParameters::Hash() const {
  Fnv1a h;
  for (const auto& [key, value] : values) {
    h.Add(key);
    h.Add(value);
  }
  return h.value();
}

std::string MechanicalParameters::ToString() const {
  std::ostringstream out;
  out.precision(6);
  bool first = true;
  for (const auto& [key, value] : values) {
    if (!first) out << ", ";
    first = false;
    out << key << '=' << value;
  }
  return out.str();
}

std::string CameraView::ToString() const {
  std::ostringstream out;
  out.precision(17);
  out << "drum " << drum_cx_px << ',' << drum_cy_px << ',' << drum_r_px << (clockwise ? " cw" : " ccw")
      << (flow_observables ? " flow" : "") << " roi " << (curve_roi ? curve_roi->ToString() : "none");
  return out.str();
}

const std::vector<FlowObservableField>& FlowObservableFields() {
  static const std::vector<FlowObservableField> fields = {
      {"dynamic_angle_deg", &solver::FlowObservables::dynamic_angle_of_repose_deg},
      {"fraction_in_flight", &solver::FlowObservables::fraction_in_flight},
      {"centre_of_mass_angle_deg", &solver::FlowObservables::centre_of_mass_angle_deg},
      {"surface_curvature_deg", &solver::FlowObservables::surface_curvature_deg}};
  return fields;
}

const std::vector<std::string>& FlowObservableNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const FlowObservableField& f : FlowObservableFields()) n.emplace_back(f.name);
    return n;
  }();
  return names;
}

const std::vector<std::string>& JobObservableNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = FlowObservableNames();
    n.emplace_back("area_in_flight");
    return n;
  }();
  return names;
}

ConditionResponse ForwardModel::EvaluateOnePacking(const MechanicalParameters& theta, const Condition& condition,
                                                   const solver::EffectsConfig& effects, int packing) {
  if (packing == 0 && Packings() == 1) return Evaluate(theta, condition, effects);
  throw UsageError(fmt::format("{}: no packing {} of its own (a deterministic model has one bed)", Describe(), packing));
}

std::vector<double> ConditionResponse::RiseAt(double lambda) const {
  std::vector<double> rise(unit_K.size());
  for (std::size_t k = 0; k < rise.size(); ++k) rise[k] = offset_K[k] + lambda * unit_K[k];
  return rise;
}

std::string ConditionResponse::Validate(const Condition& condition) const {
  const std::size_t n = condition.time_s.size();
  if (time_s.size() != n || offset_K.size() != n || unit_K.size() != n) {
    std::ostringstream out;
    out << "response of " << condition.name << " has " << time_s.size() << " times, "
        << offset_K.size() << " offsets and " << unit_K.size() << " unit values; expected " << n;
    return out.str();
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(offset_K[k]) || !std::isfinite(unit_K[k])) {
      std::ostringstream out;
      out << "response of " << condition.name << " is not finite at t = " << condition.time_s[k] << " s";
      return out.str();
    }
  }
  if (!(roi_share > 0.0 && roi_share <= 1.0)) {
    std::ostringstream out;
    out << "response of " << condition.name << ": the ROI sees " << roi_share
        << " of the bed's rise; expected a share in (0, 1] (does the ROI cover the bed?)";
    return out.str();
  }
  return {};
}

}  // namespace drumlab::calibration
