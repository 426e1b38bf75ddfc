// Frames -> kelvin with the file's own object parameters or user overrides (the paper: emissivity
// 0.38 raw or 0.47 mesh-adjusted, reflected temperature by the reflector method, mesh as window).
#ifndef DRUMLAB_THERMOGRAPHY_CONVERT_H_
#define DRUMLAB_THERMOGRAPHY_CONVERT_H_

#include <optional>
#include <string>
#include <vector>

#include "drumlab/thermography/frame.h"
#include "drumlab/thermography/radiometry.h"

namespace drumlab::thermography {

struct ObjectOverrides {
  std::optional<double> emissivity;
  std::optional<double> reflected_K;
  std::optional<double> atmosphere_K;
  std::optional<double> window_K;
  std::optional<double> window_transmission;
  std::optional<double> window_reflectance;
  std::optional<double> distance_m;
  std::optional<double> relative_humidity;  // fraction
  bool any() const;
  std::string Validate() const;  // empty when every given value is usable
  ObjectParameters ApplyTo(ObjectParameters p) const;
};

struct ConversionOptions {
  ObjectModel model = ObjectModel::kFlir;  // FLIR external-optics form (notes §2.4 decision)
  ObjectOverrides overrides;
  // Used for radiometric frames that carry no CameraInfo (none of the supported formats today).
  std::optional<CameraInfo> fallback_camera;
};

// Converts frames to kelvin through a cached 65536-entry table per parameter set.
//  - radiometric counts: the object model with the frame's parameters plus overrides;
//  - temperature-linear counts: counts * kelvin_per_count; with overrides only when the frame
//    states the camera's settings (Planck constants and object parameters): the camera's
//    temperature is inverted to a raw signal and re-corrected. Otherwise UsageError: those
//    temperatures were computed in the camera and cannot be re-corrected;
//  - CSV temperatures: as read; overrides refused the same way.
class TemperatureConverter {
 public:
  explicit TemperatureConverter(ConversionOptions options = {});
  void Convert(const Frame& frame, std::vector<float>* kelvin);
  // The object parameters that apply to `frame` (camera's + overrides); nullopt for data without
  // stated settings.
  std::optional<ObjectParameters> EffectiveParameters(const Frame& frame) const;
  const ConversionOptions& options() const { return options_; }

 private:
  // Everything the cached table depends on; compared per frame (a few dozen doubles) to decide
  // whether the table of the previous frame still applies.
  struct TableKey {
    PixelKind kind = PixelKind::kRadiometric;
    double kelvin_per_count = 0.0;
    ObjectModel model = ObjectModel::kFlir;
    bool has_camera = false;
    PlanckConstants planck;
    AtmosphereConstants atmosphere;
    ObjectParameters stated;
    ObjectParameters wanted;
    bool operator==(const TableKey&) const = default;
  };
  const CountsToKelvinTable& Table(const Frame& frame);
  ConversionOptions options_;
  std::optional<TableKey> key_;
  CountsToKelvinTable table_;
};

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_CONVERT_H_
