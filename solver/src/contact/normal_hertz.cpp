#include "contact/normal_hertz.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "contact_law.h"
#include "drumlab/solver/dem.h"

namespace drumlab::solver {

double EffectiveYoung(double e1, double nu1, double e2, double nu2) {
  return 1.0 / ((1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2);
}

double EffectiveShear(double e1, double nu1, double e2, double nu2) {
  const double g1 = e1 / (2.0 * (1.0 + nu1));
  const double g2 = e2 / (2.0 * (1.0 + nu2));
  return 1.0 / ((2.0 - nu1) / g1 + (2.0 - nu2) / g2);
}

double RayleighTimeStep(double radius_m, double density_kg_m3, double youngs_Pa, double poisson) {
  const double shear = youngs_Pa / (2.0 * (1.0 + poisson));
  return std::numbers::pi * radius_m * std::sqrt(density_kg_m3 / shear) / (0.1631 * poisson + 0.8766);
}

HertzImpact HertzImpactOf(double effective_young_Pa, double effective_radius_m, double effective_mass_kg,
                          double speed_m_s) {
  HertzImpact out;
  const double kh = 4.0 / 3.0 * effective_young_Pa * std::sqrt(effective_radius_m);
  // 1/2 m* v^2 = (2/5) kh delta^(5/2)
  out.max_overlap_m = std::pow(1.25 * effective_mass_kg * speed_m_s * speed_m_s / kh, 0.4);
  out.max_force_N = kh * std::pow(out.max_overlap_m, 1.5);
  out.duration_s = 2.87 * std::pow(effective_mass_kg * effective_mass_kg /
                                       (effective_radius_m * effective_young_Pa * effective_young_Pa * speed_m_s),
                                   0.2);
  const double kn = 2.0 * effective_young_Pa * std::sqrt(effective_radius_m * out.max_overlap_m);
  out.stable_step_s = 2.0 * std::sqrt(effective_mass_kg / kn);
  return out;
}

namespace contact {

TimeStepLimits HertzNormal::Limits(const TimeStepInput& in) {
  const Material& p = in.particle;
  const double r = in.radius_m;
  TimeStepLimits lim;
  lim.reference_speed_m_s = in.reference_speed_m_s;
  lim.rayleigh_s = RayleighTimeStep(r, p.density_kg_m3, p.youngs_modulus_Pa, p.poisson_ratio);
  const double m = p.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  // Two equal particles: R* = R / 2, m* = m / 2; a particle at a wall: R* = R, m* = m.
  double hertz = HertzImpactOf(EffectiveYoung(p.youngs_modulus_Pa, p.poisson_ratio, p.youngs_modulus_Pa,
                                              p.poisson_ratio),
                               0.5 * r, 0.5 * m, in.reference_speed_m_s)
                     .stable_step_s;
  for (const Material& w : in.wall_materials) {
    hertz = std::min(hertz, HertzImpactOf(EffectiveYoung(p.youngs_modulus_Pa, p.poisson_ratio, w.youngs_modulus_Pa,
                                                         w.poisson_ratio),
                                          r, m, in.reference_speed_m_s)
                                .stable_step_s);
  }
  lim.hertz_s = hertz;
  return lim;
}

}  // namespace contact
}  // namespace drumlab::solver
