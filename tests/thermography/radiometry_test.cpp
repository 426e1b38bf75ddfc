// Radiometric model against the Thermimage README reference scalars (thermography-notes §2.2) and
// the FLIR atmospheric transmission table (§2.3).
#include "drumlab/thermography/radiometry.h"

#include <cmath>

#include <gtest/gtest.h>

#include "drumlab/core/errors.h"

namespace drumlab::thermography {
namespace {

constexpr double C = kCelsiusOffsetK;

ObjectParameters Params(double e, double od, double irt, double t_c = 20.0) {
  ObjectParameters o;
  o.emissivity = e;
  o.distance_m = od;
  o.reflected_K = o.atmosphere_K = o.window_K = t_c + C;
  o.window_transmission = irt;
  o.relative_humidity = 0.5;
  return o;
}

TEST(Radiometry, ThermimageReferenceScalars) {
  const PlanckConstants p;  // SC660 defaults
  const AtmosphereConstants a;
  ObjectTemperatureModel bb(p, a, Params(1.0, 0.0, 1.0), ObjectModel::kThermimage);
  EXPECT_NEAR(bb.Raw(23.0 + C), 17994.06, 0.01);
  ObjectTemperatureModel m(p, a, Params(0.95, 1.0, 0.96), ObjectModel::kThermimage);
  EXPECT_NEAR(m.Temperature_K(17994.06) - C, 23.31223, 1e-5);
  ObjectTemperatureModel s(p, a, Params(0.95, 1.0, 1.0), ObjectModel::kThermimage);
  // README reads its table at position-1, so these are T(17171), T(18272), T(24931) (notes §2.2).
  EXPECT_NEAR(s.Temperature_K(17171) - C, 18.30355, 1e-5);
  EXPECT_NEAR(s.Temperature_K(18272) - C, 24.77367, 1e-5);
  EXPECT_NEAR(s.Temperature_K(24931) - C, 57.07398, 1e-5);
  EXPECT_NEAR(s.Temperature_K(17172) - C, 18.30964, 1e-5);
}

TEST(Radiometry, InverseRoundTrip) {
  const PlanckConstants p;
  for (ObjectModel model : {ObjectModel::kFlir, ObjectModel::kThermimage}) {
    ObjectParameters o = Params(0.38, 0.5, 0.7, 25.0);
    o.window_K = 310.0;
    o.window_reflectance = 0.05;
    ObjectTemperatureModel m(p, {}, o, model);
    for (double raw : {19000.0, 25000.0, 40000.0}) EXPECT_NEAR(m.Raw(m.Temperature_K(raw)), raw, 1e-6);
    for (double t : {280.0, 300.0, 330.0}) {
      EXPECT_NEAR(m.Temperature_K(m.Raw(t)), t, 1e-9);
      const double h = 1e-3;
      EXPECT_NEAR(m.RawPerKelvin(t), (m.Raw(t + h) - m.Raw(t - h)) / (2 * h), 1e-4 * m.RawPerKelvin(t));
    }
  }
}

TEST(Radiometry, BlackBodyEquationsInvert) {
  const PlanckConstants p;
  EXPECT_NEAR(RawToBlackBodyTemperature(p, BlackBodyRaw(p, 301.5)), 301.5, 1e-9);
  EXPECT_TRUE(std::isnan(RawToBlackBodyTemperature(p, -p.O - 1)));  // non-positive signal
}

TEST(Radiometry, AtmosphericTransmissionTable) {
  const AtmosphereConstants a;
  const double t = 20.0 + C;
  const double d[] = {0.3, 0.5, 1.0, 2.0};
  const double flir[] = {0.99669, 0.99572, 0.99394, 0.99142};
  const double thermimage[] = {0.99532, 0.99396, 0.99146, 0.98792};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(AtmosphericTransmission(a, d[i], 0.5, t), flir[i], 1e-5);
    EXPECT_NEAR(std::pow(AtmosphericTransmission(a, d[i] / 2, 0.5, t), 2), thermimage[i], 1e-5);
    ObjectTemperatureModel mf(PlanckConstants{}, a, Params(0.9, d[i], 1.0), ObjectModel::kFlir);
    ObjectTemperatureModel mt(PlanckConstants{}, a, Params(0.9, d[i], 1.0), ObjectModel::kThermimage);
    EXPECT_NEAR(mf.transmission(), flir[i], 1e-5);
    EXPECT_NEAR(mt.transmission(), thermimage[i], 1e-5);
  }
  // Saturation vapour pressure at 20 C: 17.13 mmHg from FLIR's polynomial (notes §2.5).
  EXPECT_NEAR(WaterVapourMmHg(1.0, t), 17.13, 0.01);
}

TEST(Radiometry, FormsAgreeWithoutAtmosphereAndWindow) {
  const PlanckConstants p;
  ObjectTemperatureModel f(p, {}, Params(0.6, 0.0, 1.0), ObjectModel::kFlir);
  ObjectTemperatureModel t(p, {}, Params(0.6, 0.0, 1.0), ObjectModel::kThermimage);
  // With tau = 1 and no window: raw/e - (1-e)/e S_r + O = (raw + O)/e - (1-e)/e Sig_r, the
  // same algebra; the forms differ only through the atmosphere and window paths.
  for (double raw : {15000.0, 20000.0, 30000.0}) EXPECT_NEAR(f.Temperature_K(raw), t.Temperature_K(raw), 1e-6);
}

TEST(Radiometry, WindowBalanceMatchesDirectRadiance) {
  // W_cam = tw [e W(To) + (1-e) W(Tr)] + (1-tw-rw) W(Tw) + rw W(Tr), at tau = 1 (notes §5).
  const PlanckConstants p;
  ObjectParameters o = Params(0.38, 0.0, 0.6, 22.0);
  o.window_K = 318.0;
  o.window_reflectance = 0.1;
  ObjectTemperatureModel m(p, {}, o, ObjectModel::kFlir);
  auto W = [&](double T) { return BlackBodyRaw(p, T) + p.O; };
  const double to = 335.0;
  const double w_cam = 0.6 * (0.38 * W(to) + 0.62 * W(o.reflected_K)) + 0.3 * W(o.window_K) + 0.1 * W(o.reflected_K);
  EXPECT_NEAR(m.Temperature_K(w_cam - p.O), to, 1e-9);
}

TEST(Radiometry, GenICamConstantsMapOntoFileForm) {
  const double R = 16671.0, B = 1428.0, F = 1.0, J0 = 3600.0, J1 = 52.1;
  const PlanckConstants p = FromGenICam(R, B, F, J0, J1);
  // Camera-side: pixel = J1 * R/(exp(B/T)-F) + J0.
  const double T = 305.0;
  const double pixel = J1 * R / (std::exp(B / T) - F) + J0;
  EXPECT_NEAR(BlackBodyRaw(p, T), pixel, 1e-9 * pixel);
  EXPECT_NEAR(RawToBlackBodyTemperature(p, pixel), T, 1e-9);
}

TEST(Radiometry, TableMatchesModel) {
  ObjectTemperatureModel m(PlanckConstants{}, {}, Params(0.47, 0.5, 1.0), ObjectModel::kFlir);
  CountsToKelvinTable t(m);
  for (int c : {18090, 22000, 30000}) EXPECT_NEAR(t[static_cast<std::uint16_t>(c)], m.Temperature_K(c), 1e-4);
  EXPECT_TRUE(std::isnan(t[0]));  // below the offset: no temperature
}

TEST(Radiometry, InvalidParametersRejected) {
  EXPECT_THROW(ObjectTemperatureModel(PlanckConstants{}, {}, Params(0.0, 1, 1), ObjectModel::kFlir), UsageError);
  EXPECT_THROW(ObjectTemperatureModel(PlanckConstants{}, {}, Params(0.9, 1, 1.2), ObjectModel::kFlir), UsageError);
  PlanckConstants bad;
  bad.R1 = -1;
  EXPECT_THROW(ObjectTemperatureModel(bad, {}, Params(0.9, 1, 1), ObjectModel::kFlir), InputError);
  EXPECT_EQ(ParseObjectModel("thermimage"), ObjectModel::kThermimage);
  EXPECT_THROW(ParseObjectModel("planck"), UsageError);
}

}  // namespace
}  // namespace drumlab::thermography
