#include "drumlab/thermography/radiometry.h"

#include <cmath>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "drumlab/core/errors.h"

namespace drumlab::thermography {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

std::string PlanckConstants::Validate() const {
  if (!(std::isfinite(R1) && R1 > 0)) return "PlanckR1 must be positive and finite";
  if (!(std::isfinite(R2) && R2 > 0)) return "PlanckR2 must be positive and finite";
  if (!(std::isfinite(B) && B > 0)) return "PlanckB must be positive and finite";
  if (!(std::isfinite(F) && F >= 0)) return "PlanckF must be non-negative and finite";
  if (!std::isfinite(O)) return "PlanckO must be finite";
  return {};
}

PlanckConstants FromGenICam(double R, double B, double F, double J0, double J1) {
  PlanckConstants p;
  p.R1 = R;
  p.R2 = 1.0 / J1;
  p.B = B;
  p.F = F;
  p.O = -J0;
  return p;
}

std::string AtmosphereConstants::Validate() const {
  for (double v : {alpha1, alpha2, beta1, beta2, X})
    if (!std::isfinite(v)) return fmt::format("atmospheric transmission constants must be finite, got {}", v);
  return {};
}

std::string ObjectParameters::Validate() const {
  std::ostringstream s;
  if (!(emissivity > 0 && emissivity <= 1)) s << "emissivity must be in (0, 1], got " << emissivity;
  // Beyond 10 km the atmospheric transmission (eq. A1) underflows to 0 and every pixel to NaN.
  else if (!(distance_m >= 0 && distance_m <= 1e4)) s << "object distance must be in [0, 10000] m, got " << distance_m;
  else if (!(reflected_K > 0 && std::isfinite(reflected_K))) s << "reflected temperature must be > 0 K, got " << reflected_K;
  else if (!(atmosphere_K > 0 && std::isfinite(atmosphere_K))) s << "atmospheric temperature must be > 0 K, got " << atmosphere_K;
  else if (!(window_K > 0 && std::isfinite(window_K))) s << "window temperature must be > 0 K, got " << window_K;
  else if (!(window_transmission > 0 && window_transmission <= 1))
    s << "window transmission must be in (0, 1], got " << window_transmission;
  else if (!(window_reflectance >= 0 && window_transmission + window_reflectance <= 1))
    s << "window reflectance must be >= 0 with transmission + reflectance <= 1, got " << window_reflectance;
  else if (!(relative_humidity >= 0 && relative_humidity <= 1))
    s << "relative humidity must be a fraction in [0, 1], got " << relative_humidity;
  return s.str();
}

const char* ToString(ObjectModel model) { return model == ObjectModel::kFlir ? "flir" : "thermimage"; }

ObjectModel ParseObjectModel(const std::string& name) {
  if (name == "flir") return ObjectModel::kFlir;
  if (name == "thermimage") return ObjectModel::kThermimage;
  throw UsageError("unknown object-temperature model '" + name + "' (expected 'flir' or 'thermimage')");
}

double BlackBodyRaw(const PlanckConstants& p, double temperature_K) {
  return p.R1 / (p.R2 * (std::exp(p.B / temperature_K) - p.F)) - p.O;  // eq. P1
}

double RawToBlackBodyTemperature(const PlanckConstants& p, double raw) {
  const double sig = raw + p.O;
  if (!(sig > 0)) return kNaN;
  const double arg = p.R1 / (p.R2 * sig) + p.F;  // eq. P2
  if (!(arg > 1)) return kNaN;
  return p.B / std::log(arg);
}

double WaterVapourMmHg(double rh, double air_temperature_K) {
  const double t = air_temperature_K - kCelsiusOffsetK;
  return rh * std::exp(1.5587 + 0.06939 * t - 0.00027816 * t * t + 0.00000068455 * t * t * t);
}

double AtmosphericTransmission(const AtmosphereConstants& a, double path_m, double rh,
                               double air_temperature_K) {
  const double sq = std::sqrt(WaterVapourMmHg(rh, air_temperature_K));
  const double sd = std::sqrt(path_m);
  return a.X * std::exp(-sd * (a.alpha1 + a.beta1 * sq)) +
         (1.0 - a.X) * std::exp(-sd * (a.alpha2 + a.beta2 * sq));
}

ObjectTemperatureModel::ObjectTemperatureModel(const PlanckConstants& planck,
                                               const AtmosphereConstants& atm,
                                               const ObjectParameters& o, ObjectModel model)
    : planck_(planck) {
  if (auto why = planck.Validate(); !why.empty()) throw InputError("Planck constants: " + why);
  if (auto why = o.Validate(); !why.empty()) throw UsageError("object parameters: " + why);
  const double e = o.emissivity;
  const double tw = o.window_transmission;
  const double rw = o.window_reflectance;
  const double ew = 1.0 - tw - rw;  // window emittance (opaque part of the mesh)
  if (model == ObjectModel::kThermimage) {
    // Thermimage raw2temp: window at OD/2, tau2 = tau1 (notes §2.2), generalised to rho_w >= 0.
    const double t1 = AtmosphericTransmission(atm, o.distance_m / 2.0, o.relative_humidity, o.atmosphere_K);
    const double t2 = t1;
    const double s_refl = BlackBodyRaw(planck, o.reflected_K);
    const double s_atm = BlackBodyRaw(planck, o.atmosphere_K);
    const double s_win = BlackBodyRaw(planck, o.window_K);
    const double refl1 = (1 - e) / e * s_refl;
    const double atm1 = (1 - t1) / (e * t1) * s_atm;
    const double wind = ew / (e * t1 * tw) * s_win;
    const double refl2 = rw / (e * t1 * tw) * s_refl;
    const double atm2 = (1 - t2) / (e * t1 * tw * t2) * s_atm;
    a_ = 1.0 / (e * t1 * tw * t2);
    c_ = planck.O - (atm1 + atm2 + wind + refl1 + refl2);
    tau_ = t1 * t2;
  } else {
    // FLIR measurement formula with external optics (notes §2.3, §5):
    // W_cam = tw [e tau W_obj + (1-e) tau W_refl + (1-tau) W_atm] + ew W_win + rw W_refl,
    // W = Sig = S + O (no offset); the camera's signal is raw + O.
    const double tau = AtmosphericTransmission(atm, o.distance_m, o.relative_humidity, o.atmosphere_K);
    const double w_refl = BlackBodyRaw(planck, o.reflected_K) + planck.O;
    const double w_atm = BlackBodyRaw(planck, o.atmosphere_K) + planck.O;
    const double w_win = BlackBodyRaw(planck, o.window_K) + planck.O;
    const double k1 = 1.0 / (tw * e * tau);
    const double k2 = (1 - e) / e * w_refl + (1 - tau) / (e * tau) * w_atm +
                      (ew * w_win + rw * w_refl) / (tw * e * tau);
    a_ = k1;
    c_ = k1 * planck.O - k2;
    tau_ = tau;
  }
}

double ObjectTemperatureModel::Temperature_K(double raw) const {
  const double sig = a_ * raw + c_;
  if (!(sig > 0)) return kNaN;
  const double arg = planck_.R1 / (planck_.R2 * sig) + planck_.F;
  if (!(arg > 1)) return kNaN;
  return planck_.B / std::log(arg);
}

double ObjectTemperatureModel::Raw(double temperature_K) const {
  const double sig = planck_.R1 / (planck_.R2 * (std::exp(planck_.B / temperature_K) - planck_.F));
  return (sig - c_) / a_;
}

double ObjectTemperatureModel::RawPerKelvin(double temperature_K) const {
  const double x = std::exp(planck_.B / temperature_K);
  const double d = x - planck_.F;
  const double dsig = planck_.R1 / planck_.R2 * x * planck_.B / (temperature_K * temperature_K) / (d * d);
  return dsig / a_;
}

CountsToKelvinTable::CountsToKelvinTable(const ObjectTemperatureModel& model) {
  table_.resize(65536);
  for (int i = 0; i < 65536; ++i) table_[i] = static_cast<float>(model.Temperature_K(i));
}

void CountsToKelvinTable::Apply(std::span<const std::uint16_t> counts, std::span<float> kelvin) const {
  const float* t = table_.data();
  const std::size_t n = counts.size() < kelvin.size() ? counts.size() : kelvin.size();
  for (std::size_t i = 0; i < n; ++i) kelvin[i] = t[counts[i]];
}

}  // namespace drumlab::thermography
