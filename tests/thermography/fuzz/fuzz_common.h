// Shared body of the thermography fuzz targets: decode, convert to kelvin, take ROI statistics.
#ifndef DRUMLAB_TESTS_THERMOGRAPHY_FUZZ_FUZZ_COMMON_H_
#define DRUMLAB_TESTS_THERMOGRAPHY_FUZZ_FUZZ_COMMON_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "drumlab/core/errors.h"
#include "drumlab/thermography/convert.h"
#include "drumlab/thermography/roi.h"

namespace drumlab::thermography::fuzz {

// Converts and measures a decoded frame; conversion of absurd metadata may refuse with
// InputError/UsageError, which is fine.
inline void Exercise(const Frame& f) {
  try {
    TemperatureConverter conv;
    std::vector<float> k;
    conv.Convert(f, &k);
    if (f.width >= 2 && f.height >= 2) (void)ComputeRoiStats(k, RoiPixelIndices(Roi::Rect(0, 0, 2, 2), f.width, f.height));
  } catch (const InputError&) {
  } catch (const UsageError&) {
  }
}

}  // namespace drumlab::thermography::fuzz

#endif
