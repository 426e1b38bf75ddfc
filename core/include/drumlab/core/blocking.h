// The mean of a correlated series and its standard error by blocking (Flyvbjerg & Petersen,
// J. Chem. Phys. 91 (1989) 461): one implementation for the DEM window's observables and heat
// source (calibration) and the camera's frame series (thermography).
#ifndef DRUMLAB_CORE_BLOCKING_H_
#define DRUMLAB_CORE_BLOCKING_H_

#include <cstddef>
#include <span>

namespace drumlab {

struct BlockedMean {
  double mean = 0.0;            // 0 for an empty series
  double standard_error = 0.0;  // 0 with fewer than 4 samples: blocking has no level to use
  std::size_t samples = 0;
};

// Samples of a chaotic flow are correlated over an avalanche or a cataract, so the plain s/√n is
// optimistic. Blocking averages pairs of consecutive samples repeatedly (an odd last sample is
// dropped at that level) and takes the largest standard error of the block means, s/√n_b with the
// sample std (ddof 1), over the levels that keep at least 4 blocks; level 0 is the plain s/√n, so
// the result is never below it.
BlockedMean BlockedMeanAndError(std::span<const double> series);

}  // namespace drumlab

#endif  // DRUMLAB_CORE_BLOCKING_H_
