#include "drumlab/thermography/iso18434.h"

#include <cmath>
#include <fmt/format.h>

#include "drumlab/core/errors.h"

namespace drumlab::thermography {

ReflectorResult ReflectedTemperatureFromReflector(const Frame& frame, const Roi& foil, ConversionOptions settings) {
  settings.overrides.emissivity = 1.0;
  settings.overrides.distance_m = 0.0;
  TemperatureConverter conv(settings);
  std::vector<float> k;
  conv.Convert(frame, &k);
  const RoiStats s = ComputeRoiStats(k, RoiPixelIndices(foil, frame.width, frame.height));
  if (s.pixels == 0) throw InputError(frame.source + ": reflector ROI has no valid pixels");
  return {s.mean_K, s.std_K, s.pixels};
}

EmissivityResult EmissivityFromReference(const Frame& frame, const Roi& reference, double reference_emissivity,
                                         const Roi& target, ConversionOptions settings) {
  if (!(reference_emissivity > 0 && reference_emissivity <= 1))
    throw UsageError("reference emissivity must be in (0, 1]");
  const auto ref_px = RoiPixelIndices(reference, frame.width, frame.height);
  const auto tgt_px = RoiPixelIndices(target, frame.width, frame.height);
  std::vector<float> k;
  auto mean_at = [&](double e, const std::vector<std::int32_t>& px) {
    ConversionOptions o = settings;
    o.overrides.emissivity = e;
    TemperatureConverter conv(o);
    conv.Convert(frame, &k);
    return ComputeRoiStats(k, px).mean_K;
  };
  EmissivityResult r;
  r.reference_temperature_K = mean_at(reference_emissivity, ref_px);
  double lo = 0.01, hi = 1.0;
  double f_lo = mean_at(lo, tgt_px) - r.reference_temperature_K;
  const double f_hi = mean_at(hi, tgt_px) - r.reference_temperature_K;
  if (!std::isfinite(f_lo) || !std::isfinite(f_hi) || (f_lo > 0) == (f_hi > 0))
    throw UsageError(fmt::format(
        "no emissivity in [0.01, 1] makes the target's mean ({:.3f} K at e=1) equal the reference patch's {:.3f} K: "
        "the surface must differ from its reflected surroundings (ISO 18434-1: heat it >= ~20 K above ambient)",
        f_hi + r.reference_temperature_K, r.reference_temperature_K));
  while (hi - lo > 1e-5 && r.iterations < 60) {
    const double mid = 0.5 * (lo + hi);
    const double f = mean_at(mid, tgt_px) - r.reference_temperature_K;
    if ((f > 0) == (f_lo > 0)) {
      lo = mid;
      f_lo = f;
    } else {
      hi = mid;
    }
    ++r.iterations;
  }
  r.emissivity = 0.5 * (lo + hi);
  r.target_temperature_K = mean_at(r.emissivity, tgt_px);
  return r;
}

}  // namespace drumlab::thermography
