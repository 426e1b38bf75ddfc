// ISO 18434-1:2008 field procedures (as in ASTM E1862 / E1933; notes §5):
//  - reflector method: crumpled-and-flattened aluminium foil in the object plane, camera set to
//    emissivity 1 and distance 0; the foil's mean apparent temperature is the reflected apparent
//    temperature;
//  - reference-emissivity method: a patch of known emissivity (tape, paint) at the surface's
//    temperature; with the reflected temperature set, the bare surface's emissivity is the one
//    that makes its mean temperature equal the patch's.
#ifndef DRUMLAB_THERMOGRAPHY_ISO18434_H_
#define DRUMLAB_THERMOGRAPHY_ISO18434_H_

#include <cstdint>

#include "drumlab/thermography/convert.h"
#include "drumlab/thermography/frame.h"
#include "drumlab/thermography/roi.h"

namespace drumlab::thermography {

struct ReflectorResult {
  double reflected_K = 0.0;
  double std_K = 0.0;
  std::int64_t pixels = 0;
};
// `settings` may state the atmosphere/window; emissivity is forced to 1 and distance to 0.
ReflectorResult ReflectedTemperatureFromReflector(const Frame& frame, const Roi& foil,
                                                  ConversionOptions settings = {});

struct EmissivityResult {
  double emissivity = 0.0;
  double reference_temperature_K = 0.0;  // mean of the reference patch at its known emissivity
  double target_temperature_K = 0.0;     // mean of the target at the found emissivity
  int iterations = 0;
};
// Bisection over emissivity in [0.01, 1] to 1e-5. UsageError when no emissivity in that range
// reproduces the reference temperature (e.g. surface not warmer than its surroundings).
EmissivityResult EmissivityFromReference(const Frame& frame, const Roi& reference, double reference_emissivity,
                                         const Roi& target, ConversionOptions settings = {});

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_ISO18434_H_
