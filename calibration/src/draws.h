// Random draws with the same values on every standard library (std::*_distribution's are
// implementation-defined), for the seeded emulator fits and the ensemble sampler.
#ifndef DRUMLAB_CALIBRATION_SRC_DRAWS_H_
#define DRUMLAB_CALIBRATION_SRC_DRAWS_H_

#include <cmath>
#include <numbers>
#include <random>

namespace drumlab::calibration {

// Uniform in [0, 1) from the top 53 bits.
inline double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// Standard normal (Box–Muller, one of the pair).
inline double Normal(std::mt19937_64& rng) {
  const double u1 = Uniform(rng), u2 = Uniform(rng);
  return std::sqrt(-2.0 * std::log1p(-u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_SRC_DRAWS_H_
