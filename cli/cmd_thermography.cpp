// drumlab thermography: ISO 18434-1 field helpers on a recorded frame.
//   reflected  INPUT --roi X,Y,W,H                 reflector method (e = 1, distance 0)
//   emissivity INPUT --reference-roi ... --reference-emissivity 0.95 --roi ... [--reflected-K]
#include <iostream>

#include <fmt/format.h>

#include "commands.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/run_info.h"
#include "drumlab/thermography/iso18434.h"
#include "drumlab/thermography/readers.h"

namespace drumlab::cli {

namespace {

namespace th = drumlab::thermography;

struct IsoArgs {
  std::string input;
  std::size_t frame = 0;
  std::string roi, reference_roi;
  double reference_emissivity = 0.95;
  std::optional<double> reflected_K, atmosphere_K, window_K, window_transmission, distance_m, humidity;
  std::string model = "flir";
  std::string out_dir;
};

th::ConversionOptions Settings(const IsoArgs& a);

th::Frame ReadFrame(const IsoArgs& a) {
  // The settings given on the command line are checked before the file is read, as import does.
  if (const std::string why = Settings(a).overrides.Validate(); !why.empty())
    throw UsageError("object parameters: " + why);
  th::SequenceOptions so;
  so.time_source = th::TimeSource::kFrameRate;
  so.frame_rate_hz = 1.0;  // times are irrelevant here
  const th::Recording rec = th::Recording::Open({a.input}, so);
  if (a.frame >= rec.size())
    throw UsageError(fmt::format("{}: --frame {} out of range (the file holds {} frames)", a.input, a.frame, rec.size()));
  th::Frame f;
  rec.Read(a.frame, &f);
  return f;
}

th::ConversionOptions Settings(const IsoArgs& a) {
  th::ConversionOptions o;
  o.model = th::ParseObjectModel(a.model);
  o.overrides.reflected_K = a.reflected_K;
  o.overrides.atmosphere_K = a.atmosphere_K;
  o.overrides.window_K = a.window_K;
  o.overrides.window_transmission = a.window_transmission;
  o.overrides.distance_m = a.distance_m;
  if (a.humidity) o.overrides.relative_humidity = *a.humidity > 1 ? *a.humidity / 100 : *a.humidity;
  return o;
}

void WriteSummary(const IsoArgs& a, nlohmann::json result) {
  if (a.out_dir.empty()) return;
  nlohmann::json s;
  s["run"] = RunMetadata();
  s["input"] = a.input;
  s["frame"] = a.frame;
  s["result"] = std::move(result);
  WriteJsonAtomically(std::filesystem::path(a.out_dir) / "summary.json", s);
}

void CommonOptions(CLI::App* app, IsoArgs& a) {
  app->add_option("input", a.input, "FLIR JPEG, SEQ, CSQ (or TLinear image with stated settings)")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_option("--frame", a.frame, "frame index in a multi-frame file");
  app->add_option("--atmosphere-K", a.atmosphere_K, "atmospheric temperature [K]");
  app->add_option("--window-K", a.window_K, "window (mesh) temperature [K]");
  app->add_option("--window-transmission", a.window_transmission, "window (mesh) transmission");
  app->add_option("--humidity", a.humidity, "relative humidity (fraction, or percent if > 1)");
  app->add_option("--model", a.model, "flir (default) or thermimage");
  app->add_option("--out", a.out_dir, "write DIR/summary.json");
}

}  // namespace

void AddThermography(CLI::App& root, Action& action) {
  auto* app = root.add_subcommand("thermography", "ISO 18434-1 helpers: reflected temperature and emissivity");
  app->require_subcommand(1);

  auto r = std::make_shared<IsoArgs>();
  auto* refl = app->add_subcommand("reflected", "reflected apparent temperature from a reflector (foil) ROI at e = 1");
  CommonOptions(refl, *r);
  refl->add_option("--roi", r->roi, "reflector ROI X,Y,W,H or poly:...")->required();
  refl->callback([&action, r] {
    action = [r] {
      const th::Frame f = ReadFrame(*r);
      const th::ReflectorResult res = th::ReflectedTemperatureFromReflector(f, th::Roi::Parse(r->roi), Settings(*r));
      std::cout << fmt::format("reflected apparent temperature: {:.3f} K ({:.3f} C), std {:.3f} K over {} pixels\n",
                               res.reflected_K, res.reflected_K - th::kCelsiusOffsetK, res.std_K, res.pixels);
      WriteSummary(*r, {{"method", "ISO 18434-1 reflector"}, {"roi", r->roi}, {"reflected_K", res.reflected_K},
                        {"std_K", res.std_K}, {"pixels", res.pixels}});
      return 0;
    };
  });

  auto e = std::make_shared<IsoArgs>();
  auto* emis = app->add_subcommand("emissivity", "emissivity of a surface from a reference patch of known emissivity");
  CommonOptions(emis, *e);
  emis->add_option("--roi", e->roi, "target (bare surface) ROI")->required();
  emis->add_option("--reference-roi", e->reference_roi, "reference patch (tape, paint) ROI")->required();
  emis->add_option("--reference-emissivity", e->reference_emissivity, "emissivity of the reference patch");
  emis->add_option("--reflected-K", e->reflected_K, "reflected apparent temperature [K] (reflector method)");
  emis->add_option("--distance-m", e->distance_m, "object distance [m]");
  emis->callback([&action, e] {
    action = [e] {
      const th::Frame f = ReadFrame(*e);
      const th::EmissivityResult res = th::EmissivityFromReference(
          f, th::Roi::Parse(e->reference_roi), e->reference_emissivity, th::Roi::Parse(e->roi), Settings(*e));
      std::cout << fmt::format("emissivity: {:.4f} (reference patch {:.3f} K at e = {:.3f}; target {:.3f} K)\n",
                               res.emissivity, res.reference_temperature_K, e->reference_emissivity,
                               res.target_temperature_K);
      WriteSummary(*e, {{"method", "ISO 18434-1 reference emissivity"}, {"roi", e->roi},
                        {"reference_roi", e->reference_roi}, {"reference_emissivity", e->reference_emissivity},
                        {"emissivity", res.emissivity}, {"reference_temperature_K", res.reference_temperature_K},
                        {"target_temperature_K", res.target_temperature_K}});
      return 0;
    };
  });
}

}  // namespace drumlab::cli
