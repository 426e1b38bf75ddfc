#include "metadata.h"

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/text.h"

namespace drumlab::thermography::detail {

using nlohmann::json;

json ToJson(const ObjectParameters& o) {
  return json{{"emissivity", o.emissivity},
              {"distance_m", o.distance_m},
              {"reflected_K", o.reflected_K},
              {"atmosphere_K", o.atmosphere_K},
              {"window_K", o.window_K},
              {"window_transmission", o.window_transmission},
              {"window_reflectance", o.window_reflectance},
              {"relative_humidity", o.relative_humidity}};
}

json ToJson(const CameraInfo& c) {
  return json{{"planck", {{"R1", c.planck.R1}, {"R2", c.planck.R2}, {"B", c.planck.B}, {"F", c.planck.F}, {"O", c.planck.O}}},
              {"atmosphere",
               {{"alpha1", c.atmosphere.alpha1},
                {"alpha2", c.atmosphere.alpha2},
                {"beta1", c.atmosphere.beta1},
                {"beta2", c.atmosphere.beta2},
                {"X", c.atmosphere.X}}},
              {"object", ToJson(c.object)},
              {"camera_model", c.camera_model},
              {"camera_serial_number", c.camera_serial_number},
              {"lens_model", c.lens_model},
              {"unix_time_s", c.unix_time_s},
              {"subsec_ms", c.subsec_ms},
              {"tz_offset_min", c.tz_offset_min},
              {"date_time_original", c.DateTimeOriginal()},
              {"frame_rate_hz", c.frame_rate_hz}};
}

CameraInfo CameraInfoFromJson(const json& j) {
  CameraInfo c;
  const json& p = j.at("planck");
  c.planck = {p.at("R1").get<double>(), p.at("R2").get<double>(), p.at("B").get<double>(), p.at("F").get<double>(),
              p.at("O").get<double>()};
  const json& a = j.at("atmosphere");
  c.atmosphere = {a.at("alpha1").get<double>(), a.at("alpha2").get<double>(), a.at("beta1").get<double>(),
                  a.at("beta2").get<double>(), a.at("X").get<double>()};
  const json& o = j.at("object");
  c.object.emissivity = o.at("emissivity").get<double>();
  c.object.distance_m = o.at("distance_m").get<double>();
  c.object.reflected_K = o.at("reflected_K").get<double>();
  c.object.atmosphere_K = o.at("atmosphere_K").get<double>();
  c.object.window_K = o.at("window_K").get<double>();
  c.object.window_transmission = o.at("window_transmission").get<double>();
  c.object.window_reflectance = o.value("window_reflectance", 0.0);
  c.object.relative_humidity = o.at("relative_humidity").get<double>();
  c.camera_model = j.value("camera_model", "");
  c.camera_serial_number = j.value("camera_serial_number", "");
  c.lens_model = j.value("lens_model", "");
  c.unix_time_s = j.value("unix_time_s", std::int64_t{0});
  c.subsec_ms = j.value("subsec_ms", 0);
  c.tz_offset_min = j.value("tz_offset_min", 0);
  c.frame_rate_hz = j.value("frame_rate_hz", 0);
  return c;
}

std::string EncodeTLinearMetadata(const Frame& f) {
  json j{{"format", kTLinearMetadataKey}, {"version", 1}, {"kelvin_per_count", f.kelvin_per_count}};
  if (f.unix_time_s) j["unix_time_s"] = *f.unix_time_s;
  if (f.camera) j["camera"] = ToJson(*f.camera);
  return DumpJson(j);
}

void DecodeTLinearMetadata(const std::string& text, const std::string& name, Frame* f) {
  try {
    const json j = ParseJson(text, name);
    if (j.value("format", "") != kTLinearMetadataKey) return;  // someone else's description
    f->kelvin_per_count = j.at("kelvin_per_count").get<double>();
    if (!(f->kelvin_per_count > 0 && f->kelvin_per_count < 10))
      throw InputError(name + ": drumlab metadata: kelvin_per_count must be in (0, 10)");
    if (j.contains("unix_time_s")) f->unix_time_s = j.at("unix_time_s").get<double>();
    if (j.contains("camera")) f->camera = CameraInfoFromJson(j.at("camera"));
  } catch (const json::exception& e) {
    throw InputError(name + ": drumlab metadata text: " + e.what());
  }
}

}  // namespace drumlab::thermography::detail
