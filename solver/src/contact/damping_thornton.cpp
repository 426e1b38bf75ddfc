#include "contact/damping_thornton.h"

#include <algorithm>
#include <cmath>

#include "contact_law.h"

namespace drumlab::solver {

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

double contact::ThorntonDamping::Coefficient(double restitution) { return ThorntonGamma(restitution); }

}  // namespace drumlab::solver
