#include "drumlab/solver/contact_law.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace drumlab::solver {

double EffectiveYoung(double e1, double nu1, double e2, double nu2) {
  return 1.0 / ((1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2);
}

double EffectiveShear(double e1, double nu1, double e2, double nu2) {
  const double g1 = e1 / (2.0 * (1.0 + nu1));
  const double g2 = e2 / (2.0 * (1.0 + nu2));
  return 1.0 / ((2.0 - nu1) / g1 + (2.0 - nu2) / g2);
}

double ThorntonGamma(double restitution) {
  // Coefficients h_1..h_10 of Thornton et al. 2013 (as in Kratos GammaForHertzThornton and Yade).
  static constexpr double kH[10] = {-6.918798, -16.41105, 146.8049, -796.4559, 2928.711,
                                    -7206.864, 11494.29,  -11342.18, 6276.757, -1489.915};
  if (restitution > 0.999) return 0.0;
  const double e = std::max(restitution, 0.001);
  double alpha = 0.0;
  double power = e;
  for (double h : kH) {
    alpha += h * power;
    power *= e;
  }
  const double one_plus_e = 1.0 + e;
  return std::sqrt(1.0 / (1.0 - one_plus_e * one_plus_e * std::exp(alpha)) - 1.0);
}

double TsujiEta(double restitution) {
  if (restitution >= 1.0) return 0.0;
  const double ln_e = std::log(std::max(restitution, 1e-6));
  return -2.2664 * ln_e / std::sqrt(ln_e * ln_e + 10.1354);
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

}  // namespace drumlab::solver
