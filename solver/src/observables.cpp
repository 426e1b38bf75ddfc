#include "drumlab/solver/observables.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

namespace drumlab::solver {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

// Least-squares slope of y(x).
bool FitSlope(const std::vector<std::pair<double, double>>& pts, std::size_t lo, std::size_t hi, double* slope) {
  if (hi <= lo + 1) return false;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(hi - lo);
  for (std::size_t k = lo; k < hi; ++k) {
    sx += pts[k].first;
    sy += pts[k].second;
    sxx += pts[k].first * pts[k].first;
    sxy += pts[k].first * pts[k].second;
  }
  const double den = n * sxx - sx * sx;
  if (std::abs(den) < 1e-30) return false;
  *slope = (n * sxy - sx * sy) / den;
  return true;
}

}  // namespace

std::string ClassifyRegime(const RegimeInputs& in, const RegimeThresholds& t) {
  if (in.froude_number >= 1.0) return "centrifuging";
  if (in.fraction_in_flight >= t.cataract_flight) return "cataracting";
  if (std::abs(in.centre_of_mass_angle_deg) < t.slip_com_deg) return "slipping";
  if (in.angle_of_repose_std_deg >= t.slump_std_deg) return "slumping";
  if (in.surface_curvature_deg >= t.cascade_curvature_deg) return "cascading";
  return "rolling";
}

FlowObservables ComputeFlowObservables(std::span<const Vec3> position, std::span<const double> radius,
                                       std::span<const double> mass, const std::vector<bool>& in_flight,
                                       double omega_rad_s, double drum_radius_m, double gravity_m_s2,
                                       double time_s) {
  FlowObservables o;
  o.time_s = time_s;
  const std::size_t n = position.size();
  o.froude_number = omega_rad_s * omega_rad_s * drum_radius_m / gravity_m_s2;
  if (n == 0) return o;
  const double sign = omega_rad_s < 0 ? -1.0 : 1.0;
  double mt = 0.0;
  Vec3 com;
  std::size_t flying = 0;
  double mean_r = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    com += mass[i] * position[i];
    mt += mass[i];
    mean_r += radius[i];
    if (in_flight[i]) ++flying;
  }
  com *= 1.0 / mt;
  mean_r /= static_cast<double>(n);
  o.centre_of_mass_m = com;
  // Angle of the COM from the downward vertical, positive in the direction the ring moves at the
  // bottom (+x for counter-clockwise rotation).
  o.centre_of_mass_angle_deg = sign * std::atan2(com.x, -com.y) * kDeg;
  o.fraction_in_flight = static_cast<double>(flying) / static_cast<double>(n);
  // Free surface: the top of the highest supported particle in columns one diameter wide.
  const double width = 2.0 * mean_r;
  std::map<long, double> top;
  for (std::size_t i = 0; i < n; ++i) {
    if (in_flight[i]) continue;
    const long col = static_cast<long>(std::floor(position[i].x / width));
    const double y = position[i].y + radius[i];
    auto it = top.find(col);
    if (it == top.end() || y > it->second) top[col] = y;
  }
  std::vector<std::pair<double, double>> pts;
  for (const auto& [col, y] : top) pts.emplace_back(sign * (col + 0.5) * width, y);
  std::sort(pts.begin(), pts.end());
  // Central band: drop the outer 20 % of the columns on each side, where the surface meets the ring.
  const std::size_t drop = pts.size() / 5;
  const std::size_t lo = drop, hi = pts.size() - drop;
  double slope = 0.0;
  if (FitSlope(pts, lo, hi, &slope)) o.dynamic_angle_of_repose_deg = std::atan(slope) * kDeg;
  const std::size_t mid = (lo + hi) / 2;
  double s_low = 0.0, s_high = 0.0;
  if (FitSlope(pts, lo, mid, &s_low) && FitSlope(pts, mid, hi, &s_high)) {
    // Upper part (downstream of the drag direction) minus lower part, positive for a kidney shape.
    o.surface_curvature_deg = (std::atan(s_high) - std::atan(s_low)) * kDeg;
  }
  RegimeInputs in;
  in.froude_number = o.froude_number;
  in.fraction_in_flight = o.fraction_in_flight;
  in.centre_of_mass_angle_deg = o.centre_of_mass_angle_deg;
  in.surface_curvature_deg = o.surface_curvature_deg;
  o.regime = ClassifyRegime(in);
  return o;
}

}  // namespace drumlab::solver
