// Hand-made geometries and frames for the thermal tests (no DEM needed).
#ifndef DRUMLAB_TESTS_SOLVER_THERMAL_TEST_UTIL_H_
#define DRUMLAB_TESTS_SOLVER_THERMAL_TEST_UTIL_H_

#include <cmath>
#include <numbers>

#include "drumlab/solver/thermal.h"

namespace drumlab::solver::testing {

// The paper's steel spheres (d = 6.35 mm) and its three wall materials (Table 1).
inline ThermalGeometry PaperGeometry(int particles) {
  ThermalGeometry g;
  const double r = 0.00635 / 2.0;
  const double m = 7750.0 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  g.radius_m.assign(particles, r);
  g.mass_kg.assign(particles, m);
  g.material.assign(particles, 0);
  g.materials = {{"steel", 40e6, 200e9, 0.24, 24.9, 460.0},
                 {"acrylic", 0.66e6, 3300e6, 0.37, 0.19, 1470.0},
                 {"mesh", 0.66e6, 3300e6, 0.37, 10.0, 500.0},
                 {"wood_sandpaper", 2.0e6, 10000e6, 0.30, 0.20, 1700.0}};
  g.walls = {{"ring", 3}, {"back_wall", 1}, {"front_wall", 2}};
  return g;
}

inline ContactFrame EmptyFrame(const ThermalGeometry& g, double time_s, double interval_s) {
  ContactFrame f;
  f.time_s = time_s;
  f.interval_s = interval_s;
  for (auto& a : f.absorbed_J) a.assign(g.radius_m.size(), 0.0f);
  f.speed_m_s.assign(g.radius_m.size(), 0.0f);
  return f;
}

inline ContactSample Contact(int i, int j, double overlap_m) {
  ContactSample c;
  c.i = i;
  c.j = j;
  c.overlap_m = static_cast<float>(overlap_m);
  c.normal_force_N = 0.0f;
  return c;
}

inline ContactSample WallContact(int i, int wall, double overlap_m) { return Contact(i, -1 - wall, overlap_m); }

// A window of `blocks` identical blocks recorded from `frame` with `frames_per_block` frames each.
inline ThermalWindow RepeatedWindow(const ThermalGeometry& g, const ContactFrame& frame, int blocks,
                                    int frames_per_block = 1) {
  WindowRecorder rec(g, frames_per_block, frame.interval_s);
  ContactFrame f = frame;
  for (int b = 0; b < blocks * frames_per_block; ++b) {
    f.time_s = (b + 1) * frame.interval_s;
    rec.Add(f);
  }
  return rec.Finish();
}

}  // namespace drumlab::solver::testing

#endif  // DRUMLAB_TESTS_SOLVER_THERMAL_TEST_UTIL_H_
