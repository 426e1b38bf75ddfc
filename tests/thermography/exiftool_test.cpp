// Metadata equals what exiftool (Debian libimage-exiftool-perl) prints with -j -n, for the real
// sample files and for the files our writers produce. Skipped where exiftool is not installed.
#include <cstdio>
#include <cstdlib>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/synth.h"
#include "drumlab/thermography/writers.h"
#include "test_data.h"

namespace drumlab::thermography {
namespace {

bool HaveExiftool() { return std::system("command -v exiftool > /dev/null 2>&1") == 0; }

nlohmann::json Exiftool(const std::filesystem::path& p) {
  const std::string cmd = "exiftool -j -n '" + p.string() + "' 2>/dev/null";
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  pclose(pipe);
  return nlohmann::json::parse(out).at(0);
}

std::string AsString(const nlohmann::json& j) { return j.is_string() ? j.get<std::string>() : j.dump(); }

void ExpectSame(const Frame& f, const nlohmann::json& e, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_TRUE(f.camera);
  const CameraInfo& c = *f.camera;
  const double C = kCelsiusOffsetK;
  // exiftool's JSON writes some small numbers as strings ("0.00656899996101856").
  auto num = [&](const char* key) {
    const auto& v = e.at(key);
    return v.is_string() ? std::stod(v.get<std::string>()) : v.get<double>();
  };
  EXPECT_NEAR(c.object.emissivity, num("Emissivity"), 1e-12);
  EXPECT_NEAR(c.object.distance_m, num("ObjectDistance"), 1e-12);
  EXPECT_NEAR(c.object.reflected_K - C, num("ReflectedApparentTemperature"), 1e-9);
  EXPECT_NEAR(c.object.atmosphere_K - C, num("AtmosphericTemperature"), 1e-9);
  EXPECT_NEAR(c.object.window_K - C, num("IRWindowTemperature"), 1e-9);
  EXPECT_NEAR(c.object.window_transmission, num("IRWindowTransmission"), 1e-12);
  EXPECT_NEAR(c.object.relative_humidity, num("RelativeHumidity"), 1e-12);
  EXPECT_NEAR(c.planck.R1, num("PlanckR1"), 1e-9);
  EXPECT_NEAR(c.planck.B, num("PlanckB"), 1e-9);
  EXPECT_NEAR(c.planck.F, num("PlanckF"), 1e-12);
  EXPECT_NEAR(c.planck.O, num("PlanckO"), 0);
  EXPECT_NEAR(c.planck.R2, num("PlanckR2"), 1e-15);
  EXPECT_NEAR(c.atmosphere.alpha1, num("AtmosphericTransAlpha1"), 1e-15);
  EXPECT_NEAR(c.atmosphere.alpha2, num("AtmosphericTransAlpha2"), 1e-15);
  EXPECT_NEAR(c.atmosphere.beta1, num("AtmosphericTransBeta1"), 1e-15);
  EXPECT_NEAR(c.atmosphere.beta2, num("AtmosphericTransBeta2"), 1e-15);
  EXPECT_NEAR(c.atmosphere.X, num("AtmosphericTransX"), 1e-12);
  EXPECT_NEAR(c.range_max_K - C, num("CameraTemperatureRangeMax"), 1e-9);
  EXPECT_NEAR(c.min_saturated_K - C, num("CameraTemperatureMinSaturated"), 1e-9);
  EXPECT_EQ(c.camera_model, AsString(e.at("CameraModel")));
  EXPECT_EQ(c.lens_model, AsString(e.at("LensModel")));
  if (e.contains("CameraSerialNumber")) {
    EXPECT_EQ(c.camera_serial_number, AsString(e.at("CameraSerialNumber")));
  }
  if (e.contains("CameraPartNumber")) {
    EXPECT_EQ(c.camera_part_number, AsString(e.at("CameraPartNumber")));
  }
  EXPECT_NEAR(c.field_of_view_deg, num("FieldOfView"), 1e-9);
  EXPECT_EQ(c.raw_value_range_min, e.at("RawValueRangeMin").get<int>());
  EXPECT_EQ(c.raw_value_range_max, e.at("RawValueRangeMax").get<int>());
  EXPECT_EQ(c.raw_value_median, e.at("RawValueMedian").get<int>());
  EXPECT_EQ(c.raw_value_range, e.at("RawValueRange").get<int>());
  EXPECT_EQ(c.DateTimeOriginal(), e.at("DateTimeOriginal").get<std::string>());
  EXPECT_NEAR(c.focus_distance_m, num("FocusDistance"), 1e-9);
  EXPECT_EQ(c.frame_rate_hz, e.at("FrameRate").get<int>());
  EXPECT_EQ(f.width, e.at("RawThermalImageWidth").get<int>());
  EXPECT_EQ(f.height, e.at("RawThermalImageHeight").get<int>());
  for (std::size_t k = 0; k < f.tools.size(); ++k) {
    const std::string pre = "Meas" + std::to_string(k + 1);
    ASSERT_TRUE(e.contains(pre + "Type"));
    EXPECT_EQ(f.tools[k].type, e.at(pre + "Type").get<int>());
    std::string params;
    for (int v : f.tools[k].params) {
      if (!params.empty()) params.push_back(' ');
      params.append(std::to_string(v));
    }
    EXPECT_EQ(params, AsString(e.at(pre + "Params")));
  }
}

TEST(Exiftool, RealFilesMetadataMatches) {
  if (!HaveExiftool()) GTEST_SKIP() << "exiftool not installed";
  for (const char* name : {"IR_2412.jpg", "SampleSEQ.seq", "SampleCSQ.csq"}) {
    if (!testing::HaveSample(name)) GTEST_SKIP() << name << " not present";
    const auto path = testing::Sample(name);
    const Frame f = DetectFormat(path) == "flir_jpeg" ? ReadFlirJpeg(path) : MultiFrameFile::Open(path).Read(0);
    ExpectSame(f, Exiftool(path), name);
  }
}

TEST(Exiftool, OurWritersAreReadByExiftool) {
  if (!HaveExiftool()) GTEST_SKIP() << "exiftool not installed";
  SceneOptions s;
  s.width = 80;
  s.height = 60;
  s.drum = {40, 30, 25};
  s.scene.reflected_K = 296.5;
  s.scene.window_transmission = 0.8;
  s.scene.relative_humidity = 0.42;
  Frame f = RenderFrame(s, 12.345, 305.0).frame;
  f.tools.push_back({MeasurementTool::kArea, {10, 12, 30, 20}, "bed"});
  f.camera->field_of_view_deg = 24.0;
  f.camera->tz_offset_min = -120;
  const auto dir = testing::TempDir("exiftool");
  WriteFlirJpeg(dir / "a.jpg", f, RawEncoding::kLittleEndian);
  WriteFlirJpeg(dir / "b.jpg", f, RawEncoding::kPng);
  const std::vector<Frame> one = {f};
  WriteSeq(dir / "c.seq", one);
  WriteCsq(dir / "d.csq", one);
  for (const char* name : {"a.jpg", "b.jpg", "c.seq", "d.csq"}) {
    const auto path = dir / name;
    const Frame back = DetectFormat(path) == "flir_jpeg" ? ReadFlirJpeg(path) : MultiFrameFile::Open(path).Read(0);
    EXPECT_EQ(back.counts, f.counts) << name;
    const nlohmann::json e = Exiftool(path);
    ExpectSame(back, e, name);
    const std::string type = e.at("RawThermalImageType").get<std::string>();
    EXPECT_EQ(type, std::string(name) == "b.jpg" ? "PNG" : std::string(name) == "d.csq" ? "JPG" : "TIFF") << name;
  }
}

}  // namespace
}  // namespace drumlab::thermography
