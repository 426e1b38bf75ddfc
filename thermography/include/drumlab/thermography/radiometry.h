// Radiometric model of a FLIR camera: raw counts <-> black-body signal <-> object temperature.
//
// Planck-type calibration (file form, exiftool FLIR.pm CameraInfo):
//   S(T) = R1 / (R2 (exp(B/T) - F)) - O        raw value of a black body at T [K]      (eq. P1)
//   T    = B / ln(R1 / (R2 (S + O)) + F)                                                (eq. P2)
// Two object-temperature equations are offered (thermography-notes §2.2, §2.3):
//   kFlir:       FLIR's measurement formula with external optics (camera-side code for A-series
//                cameras): single-path atmospheric transmission over the full distance, window
//                between atmosphere and camera. Reproduces ThermaCAM to its 0.05 K rounding.
//   kThermimage: Thermimage raw2temp: window at half the distance, two atmospheric paths of
//                OD/2 each, emissivity division applied to the raw value without the O offset.
// Both are affine in the raw value once the parameters are fixed:
//   objSig = a * raw + c,   T = B / ln(R1 / (R2 objSig) + F)
// which is what ObjectTemperatureModel precomputes.
#ifndef DRUMLAB_THERMOGRAPHY_RADIOMETRY_H_
#define DRUMLAB_THERMOGRAPHY_RADIOMETRY_H_

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace drumlab::thermography {

inline constexpr double kCelsiusOffsetK = 273.15;  // exiftool / Thermimage convention

struct PlanckConstants {
  double R1 = 21106.77;  // SC660 defaults (IR_2412.jpg)
  double R2 = 0.012545258;
  double B = 1501.0;
  double F = 1.0;
  double O = -7340.0;
  std::string Validate() const;  // empty when usable
  bool operator==(const PlanckConstants&) const = default;
};

// GenICam streaming constants (R, B, F, J0 offset, J1 gain) mapped exactly onto the file form:
// R1 = R, R2 = 1/J1, O = -J0 (pixel = J1 Sig + J0 with Sig = R / (exp(B/T) - F)).
PlanckConstants FromGenICam(double R, double B, double F, double J0, double J1);

struct AtmosphereConstants {
  double alpha1 = 0.006569;
  double alpha2 = 0.01262;
  double beta1 = -0.002276;
  double beta2 = -0.00667;
  double X = 1.9;
  std::string Validate() const;  // empty when every constant is finite
  bool operator==(const AtmosphereConstants&) const = default;
};

// What the camera (or the user) states about the scene. Temperatures in kelvin, humidity as a
// fraction (0.5 = 50 %).
struct ObjectParameters {
  double emissivity = 0.95;
  double distance_m = 1.0;
  double reflected_K = 293.15;    // reflected apparent temperature (reflector method)
  double atmosphere_K = 293.15;
  double window_K = 293.15;       // external window / protective mesh temperature
  double window_transmission = 1.0;
  double window_reflectance = 0.0;  // window reflects the camera-side surroundings (at reflected_K)
  double relative_humidity = 0.5;
  std::string Validate() const;
  bool operator==(const ObjectParameters&) const = default;
};

enum class ObjectModel { kFlir, kThermimage };
const char* ToString(ObjectModel model);
ObjectModel ParseObjectModel(const std::string& name);  // "flir" | "thermimage"; UsageError otherwise

// eq. P1 and eq. P2.
double BlackBodyRaw(const PlanckConstants& planck, double temperature_K);
double RawToBlackBodyTemperature(const PlanckConstants& planck, double raw);

// Water vapour content [mmHg] at relative humidity `rh` (fraction) and air temperature (notes §2.5).
double WaterVapourMmHg(double relative_humidity, double air_temperature_K);
// FLIR two-band atmospheric transmission over one path of `path_m` metres.
double AtmosphericTransmission(const AtmosphereConstants& atm, double path_m,
                               double relative_humidity, double air_temperature_K);

class ObjectTemperatureModel {
 public:
  ObjectTemperatureModel() = default;
  ObjectTemperatureModel(const PlanckConstants& planck, const AtmosphereConstants& atm,
                         const ObjectParameters& object, ObjectModel model);
  // Object temperature [K] for a raw value; NaN where the corrected signal is not positive.
  double Temperature_K(double raw) const;
  // Raw value the camera would record for an object at `temperature_K` (forward model).
  double Raw(double temperature_K) const;
  // d raw / d T at `temperature_K` (to turn NETD into raw noise).
  double RawPerKelvin(double temperature_K) const;
  double transmission() const { return tau_; }  // atmospheric transmission used (total)
  const PlanckConstants& planck() const { return planck_; }

 private:
  PlanckConstants planck_;
  double a_ = 1.0;  // objSig = a * raw + c  (objSig in S + O units)
  double c_ = 0.0;
  double tau_ = 1.0;
};

// 65536-entry table counts -> kelvin (float); cv::LUT is 8-bit only, and the table fits L2.
class CountsToKelvinTable {
 public:
  CountsToKelvinTable() = default;
  explicit CountsToKelvinTable(const ObjectTemperatureModel& model);
  // Any per-count map, e.g. temperature-linear counts re-corrected through the camera's settings.
  template <class F>
  static CountsToKelvinTable FromFunction(F&& f) {
    CountsToKelvinTable t;
    t.table_.resize(65536);
    for (int i = 0; i < 65536; ++i) t.table_[i] = static_cast<float>(f(i));
    return t;
  }
  void Apply(std::span<const std::uint16_t> counts, std::span<float> kelvin) const;
  float operator[](std::uint16_t count) const { return table_[count]; }
  bool empty() const { return table_.empty(); }

 private:
  std::vector<float> table_;
};

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_RADIOMETRY_H_
