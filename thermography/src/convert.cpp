#include "drumlab/thermography/convert.h"

#include <cmath>
#include <cstring>

#include "drumlab/core/errors.h"

namespace drumlab::thermography {

bool ObjectOverrides::any() const {
  return emissivity || reflected_K || atmosphere_K || window_K || window_transmission || window_reflectance ||
         distance_m || relative_humidity;
}

ObjectParameters ObjectOverrides::ApplyTo(ObjectParameters p) const {
  if (emissivity) p.emissivity = *emissivity;
  if (reflected_K) p.reflected_K = *reflected_K;
  if (atmosphere_K) p.atmosphere_K = *atmosphere_K;
  if (window_K) p.window_K = *window_K;
  if (window_transmission) p.window_transmission = *window_transmission;
  if (window_reflectance) p.window_reflectance = *window_reflectance;
  if (distance_m) p.distance_m = *distance_m;
  if (relative_humidity) p.relative_humidity = *relative_humidity;
  return p;
}

std::string ObjectOverrides::Validate() const {
  // The defaults are valid, so any reason names an overridden value.
  return ApplyTo(ObjectParameters{}).Validate();
}

TemperatureConverter::TemperatureConverter(ConversionOptions options) : options_(std::move(options)) {}

std::optional<ObjectParameters> TemperatureConverter::EffectiveParameters(const Frame& f) const {
  const CameraInfo* cam = f.camera ? &*f.camera : options_.fallback_camera ? &*options_.fallback_camera : nullptr;
  if (!cam) return std::nullopt;
  return options_.overrides.ApplyTo(cam->object);
}

namespace {

// Camera settings read from a file are data: a bad value is the file's fault (exit 1, file named),
// not the user's, and the user can replace it with its option.
void CheckFileParameters(const Frame& f, const ObjectParameters& p, const char* what) {
  if (auto why = p.Validate(); !why.empty())
    throw InputError(f.source + ": " + what + ": " + why +
                     "; state the value with its option (--emissivity, --reflected-K, --atmosphere-K, --window-K, "
                     "--window-transmission, --window-reflectance, --distance-m, --humidity)");
}

[[noreturn]] void RefuseOverrides(const Frame& f) {
  throw UsageError(f.source + ": " + ToString(f.kind) +
                   " data holds temperatures the camera already computed, and the file states no camera settings "
                   "(Planck constants and object parameters) to undo them; new object parameters (--emissivity, "
                   "--reflected-K, --window-transmission, ...) cannot be applied. Record radiometric data, or set "
                   "them in the camera.");
}

}  // namespace

const CountsToKelvinTable& TemperatureConverter::Table(const Frame& f) {
  const CameraInfo* cam = f.camera ? &*f.camera : options_.fallback_camera ? &*options_.fallback_camera : nullptr;
  const bool overrides = options_.overrides.any();
  if (f.kind == PixelKind::kRadiometric && !cam)
    throw InputError(f.source + ": radiometric frame without CameraInfo (Planck constants) cannot be converted");
  if (f.kind == PixelKind::kTemperatureLinear && !(f.kelvin_per_count > 0))
    throw InputError(f.source + ": temperature-linear frame without a kelvin-per-count resolution");
  if (f.kind != PixelKind::kRadiometric && overrides && !cam) RefuseOverrides(f);
  const ObjectParameters p = cam ? options_.overrides.ApplyTo(cam->object) : ObjectParameters{};
  if (cam) {
    if (auto why = cam->planck.Validate(); !why.empty())
      throw InputError(f.source + ": the Planck constants stated in the file: " + why);
    if (auto why = cam->atmosphere.Validate(); !why.empty()) throw InputError(f.source + ": " + why);
    CheckFileParameters(f, p, "the camera settings stated in the file (after overrides)");
  }
  TableKey key{f.kind, f.kelvin_per_count, options_.model, cam != nullptr, {}, {}, {}, p};
  if (cam) {
    key.planck = cam->planck;
    key.atmosphere = cam->atmosphere;
    key.stated = cam->object;
  }
  if (key_ == key && !table_.empty()) return table_;
  if (f.kind == PixelKind::kRadiometric) {
    table_ = CountsToKelvinTable(ObjectTemperatureModel(cam->planck, cam->atmosphere, p, options_.model));
  } else if (!overrides) {
    const double k = f.kelvin_per_count;
    // A count of 0 is no measurement (0 K), as in the re-corrected branch below: excluded, never averaged.
    table_ = CountsToKelvinTable::FromFunction([k](int c) { return c == 0 ? std::nan("") : c * k; });
  } else {
    // Undo the camera's stated correction, then apply the new parameters (same model form).
    CheckFileParameters(f, cam->object, "the camera settings the file's temperatures were computed with");
    const ObjectTemperatureModel stated(cam->planck, cam->atmosphere, cam->object, options_.model);
    const ObjectTemperatureModel wanted(cam->planck, cam->atmosphere, p, options_.model);
    const double k = f.kelvin_per_count;
    table_ = CountsToKelvinTable::FromFunction(
        [&](int c) { return c == 0 ? std::nan("") : wanted.Temperature_K(stated.Raw(c * k)); });
  }
  key_ = key;
  return table_;
}

void TemperatureConverter::Convert(const Frame& f, std::vector<float>* kelvin) {
  kelvin->resize(f.pixels());
  if (f.kind == PixelKind::kTemperature) {
    if (f.temperature_K.size() != f.pixels()) throw InputError(f.source + ": temperature matrix size mismatch");
    if (!options_.overrides.any()) {
      if (f.pixels() > 0) std::memcpy(kelvin->data(), f.temperature_K.data(), f.pixels() * sizeof(float));
      return;
    }
    const CameraInfo* cam = f.camera ? &*f.camera : options_.fallback_camera ? &*options_.fallback_camera : nullptr;
    if (!cam) RefuseOverrides(f);
    const ObjectTemperatureModel stated(cam->planck, cam->atmosphere, cam->object, options_.model);
    const ObjectTemperatureModel wanted(cam->planck, cam->atmosphere, options_.overrides.ApplyTo(cam->object),
                                        options_.model);
    for (std::size_t i = 0; i < f.pixels(); ++i)
      (*kelvin)[i] = static_cast<float>(wanted.Temperature_K(stated.Raw(f.temperature_K[i])));
    return;
  }
  if (f.counts.size() != f.pixels()) throw InputError(f.source + ": pixel buffer size mismatch");
  Table(f).Apply(f.counts, *kelvin);
}

}  // namespace drumlab::thermography
