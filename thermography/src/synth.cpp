#include "drumlab/thermography/synth.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/thermography/formats.h"
#include "fff.h"
#include "formats/format_table.h"

namespace drumlab::thermography {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Signed distance h of the free surface from the drum centre along the downward normal such that
// the segment beyond it holds `fill` of the circle: R^2 acos(h/R) - h sqrt(R^2 - h^2) = fill pi R^2.
double SegmentOffset(double R, double fill) {
  double lo = -R, hi = R;
  for (int i = 0; i < 100; ++i) {
    const double h = 0.5 * (lo + hi);
    const double a = R * R * std::acos(h / R) - h * std::sqrt(std::max(0.0, R * R - h * h));
    if (a > fill * kPi * R * R) lo = h;
    else hi = h;
  }
  return 0.5 * (lo + hi);
}

enum Surface : std::uint8_t { kBackground = 0, kBed = 1, kRing = 2 };

// Static per-scene maps (mesh transmission, reflected radiance, surfaces), built once per recording.
struct SceneCache {
  std::vector<float> tw;        // window (mesh) transmission per pixel
  std::vector<double> w_refl;   // W(T_r) per pixel
  std::vector<std::uint8_t> surface;
  std::vector<std::int32_t> particle;  // index of the particle covering the pixel, -1 = none
};

double W(const PlanckConstants& p, double T) { return p.R1 / (p.R2 * (std::exp(p.B / T) - p.F)); }
double DWdT(const PlanckConstants& p, double T) {
  const double x = std::exp(p.B / T);
  const double d = x - p.F;
  return p.R1 / p.R2 * x * p.B / (T * T) / (d * d);
}

SceneCache BuildCache(const SceneOptions& s) {
  SceneCache c;
  const std::size_t n = static_cast<std::size_t>(s.width) * s.height;
  c.tw.assign(n, static_cast<float>(s.scene.window_transmission));
  c.w_refl.assign(n, W(s.planck, s.scene.reflected_K));
  c.surface.assign(n, kBackground);
  c.particle.assign(n, -1);
  const double R = s.drum.radius_px, cx = s.drum.center_x_px, cy = s.drum.center_y_px;
  const double th = s.angle_of_repose_deg * kPi / 180.0;
  const double nx = std::sin(th), ny = std::cos(th);  // downward normal of the free surface (image coords)
  const double h = SegmentOffset(R, s.fill_fraction);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * s.width + x;
      const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
      const double r = std::hypot(dx, dy);
      if (r >= R && r < R + s.ring_width_px) c.surface[i] = kRing;
      else if (r < R && s.particles.empty() && dx * nx + dy * ny > h) c.surface[i] = kBed;
    }
  for (std::size_t k = 0; k < s.particles.size(); ++k) {
    const Particle& p = s.particles[k];
    const int x0 = std::max(0, static_cast<int>(std::floor(p.x_px - p.radius_px)));
    const int x1 = std::min(s.width - 1, static_cast<int>(std::ceil(p.x_px + p.radius_px)));
    const int y0 = std::max(0, static_cast<int>(std::floor(p.y_px - p.radius_px)));
    const int y1 = std::min(s.height - 1, static_cast<int>(std::ceil(p.y_px + p.radius_px)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double dx = x + 0.5 - p.x_px, dy = y + 0.5 - p.y_px;
        const std::size_t i = static_cast<std::size_t>(y) * s.width + x;
        if (dx * dx + dy * dy <= p.radius_px * p.radius_px && std::hypot(x + 0.5 - cx, y + 0.5 - cy) < R) {
          c.surface[i] = kBed;
          c.particle[i] = static_cast<std::int32_t>(k);
        }
      }
  }
  if (s.mesh_pattern) {
    // Square wire grid, open fraction (1 - w)^2 = transmission, 4x4 supersampling per pixel.
    const double wire = 1.0 - std::sqrt(s.scene.window_transmission);
    const double a = s.mesh_angle_deg * kPi / 180.0, ca = std::cos(a), sa = std::sin(a);
    for (int y = 0; y < s.height; ++y)
      for (int x = 0; x < s.width; ++x) {
        int open = 0;
        for (int j = 0; j < 4; ++j)
          for (int k = 0; k < 4; ++k) {
            const double px = x + (k + 0.5) / 4, py = y + (j + 0.5) / 4;
            double u = (ca * px + sa * py) / s.mesh_pitch_px, v = (-sa * px + ca * py) / s.mesh_pitch_px;
            u -= std::floor(u);
            v -= std::floor(v);
            open += (u >= wire && v >= wire);
          }
        c.tw[static_cast<std::size_t>(y) * s.width + x] = static_cast<float>(open / 16.0);
      }
  }
  if (s.reflection_K != 0.0) {
    for (int y = 0; y < s.height; ++y)
      for (int x = 0; x < s.width; ++x) {
        const double d2 = std::pow(x + 0.5 - s.reflection_x_px, 2) + std::pow(y + 0.5 - s.reflection_y_px, 2);
        const double tr = s.scene.reflected_K + s.reflection_K * std::exp(-0.5 * d2 / (s.reflection_sigma_px * s.reflection_sigma_px));
        c.w_refl[static_cast<std::size_t>(y) * s.width + x] = W(s.planck, tr);
      }
  }
  return c;
}

RenderedFrame Render(const SceneOptions& s, const SceneCache& c, double t, double bed_K, std::uint64_t index) {
  RenderedFrame out;
  const std::size_t n = static_cast<std::size_t>(s.width) * s.height;
  const PlanckConstants& p = s.planck;
  const ObjectParameters& o = s.scene;
  const double tau = AtmosphericTransmission(s.atmosphere, o.distance_m, o.relative_humidity, o.atmosphere_K);
  const double w_atm = W(p, o.atmosphere_K), w_mesh = W(p, o.window_K);
  const double rw = o.window_reflectance;
  const double w_r0 = W(p, o.reflected_K);
  std::mt19937_64 rng(s.seed * 0x9e3779b97f4a7c15ull + index);
  std::normal_distribution<double> gauss(0.0, 1.0);
  out.true_object_K.resize(n);
  out.bed_mask.resize(n);
  Frame& f = out.frame;
  f.width = s.width;
  f.height = s.height;
  f.kind = PixelKind::kRadiometric;
  f.counts.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    double T, e;
    switch (c.surface[i]) {
      case kBed:
        T = c.particle[i] >= 0 ? s.particles[static_cast<std::size_t>(c.particle[i])].temperature_K : bed_K;
        e = s.bed_emissivity;
        break;
      case kRing:
        T = s.ring_K;
        e = s.ring_emissivity;
        break;
      default:
        T = s.background_K;
        e = s.background_emissivity;
    }
    out.true_object_K[i] = static_cast<float>(T);
    out.bed_mask[i] = c.surface[i] == kBed;
    const double tw = c.tw[i];
    const double w_cam = tw * (tau * (e * W(p, T) + (1 - e) * c.w_refl[i]) + (1 - tau) * w_atm) +
                         (1 - tw - rw) * w_mesh + rw * w_r0;
    double raw = w_cam - p.O;
    if (s.netd_K > 0) {
      // Scene-referred noise: NETD at the pixel's apparent black-body temperature.
      const double t_app = RawToBlackBodyTemperature(p, raw);
      raw += s.netd_K * (std::isfinite(t_app) ? DWdT(p, t_app) : DWdT(p, T)) * gauss(rng);
    }
    f.counts[i] = static_cast<std::uint16_t>(std::clamp(std::lround(raw), 0L, 65535L));
  }
  CameraInfo cam;
  cam.planck = p;
  cam.atmosphere = s.atmosphere;
  cam.object = s.StatedParameters();
  cam.camera_model = s.camera_model;
  cam.lens_model = "synthetic";
  const long long ms = std::llround(t * 1000.0);
  cam.unix_time_s = s.start_unix_time_s + ms / 1000;
  cam.subsec_ms = static_cast<int>(ms % 1000);
  cam.frame_rate_hz = s.frame_rate_hz;
  cam.range_min_K = 233.15;
  cam.range_max_K = 393.15;
  const auto [lo, hi] = std::minmax_element(f.counts.begin(), f.counts.end());
  cam.raw_value_range_min = *lo;
  cam.raw_value_range_max = *hi;
  cam.raw_value_range = static_cast<std::uint16_t>(*hi - *lo);
  std::vector<std::uint32_t> hist(65536, 0);
  for (auto v : f.counts) ++hist[v];
  std::size_t acc = 0;
  for (std::size_t v = 0; v < hist.size(); ++v) {
    acc += hist[v];
    if (acc * 2 >= n) {
      cam.raw_value_median = static_cast<std::uint16_t>(v);
      break;
    }
  }
  f.camera = cam;
  f.unix_time_s = cam.UnixTime();
  f.time_s = t;
  f.source = "synthetic";
  return out;
}


}  // namespace

std::string SceneOptions::Validate() const {
  if (width < 8 || height < 8 || width > 16384 || height > 16384)
    return fmt::format("image size (--width, --height) must be 8..16384 px, got {} x {}", width, height);
  if (!(drum.radius_px > 2)) return "drum radius must be > 2 px";
  if (!(fill_fraction > 0 && fill_fraction < 1)) return "fill fraction must be in (0, 1)";
  if (!(std::abs(angle_of_repose_deg) < 90)) return "angle of repose must be in (-90, 90) degrees";
  for (double e : {bed_emissivity, background_emissivity, ring_emissivity})
    if (!(e > 0 && e <= 1)) return "surface emissivities must be in (0, 1]";
  ObjectParameters sc = scene;
  sc.emissivity = bed_emissivity;
  if (auto why = sc.Validate(); !why.empty()) return "scene: " + why;
  if (auto why = StatedParameters().Validate(); !why.empty()) return "stated parameters: " + why;
  if (auto why = planck.Validate(); !why.empty()) return why;
  if (!(netd_K >= 0)) return "NETD must be >= 0 K";
  if (!(mesh_pitch_px > 0.1)) return "mesh pitch must be > 0.1 px";
  if (!(tlinear_kelvin_per_count > 0)) return "temperature-linear resolution must be > 0 K";
  return {};
}

ObjectParameters SceneOptions::StatedParameters() const {
  if (stated) return *stated;
  ObjectParameters o = scene;
  o.emissivity = bed_emissivity;
  return o;
}

RenderedFrame RenderFrame(const SceneOptions& scene, double time_s, double bed_K, std::uint64_t frame_index) {
  if (auto why = scene.Validate(); !why.empty()) throw UsageError("synthetic scene: " + why);
  return Render(scene, BuildCache(scene), time_s, bed_K, frame_index);
}

Frame ToTemperatureLinear(const Frame& f, double kpc) {
  if (f.kind != PixelKind::kRadiometric || !f.camera) throw UsageError("ToTemperatureLinear: needs a radiometric frame");
  const ObjectTemperatureModel m(f.camera->planck, f.camera->atmosphere, f.camera->object, ObjectModel::kFlir);
  const CountsToKelvinTable table(m);
  Frame t = f;
  t.kind = PixelKind::kTemperatureLinear;
  t.kelvin_per_count = kpc;
  for (std::size_t i = 0; i < f.counts.size(); ++i) {
    const double k = table[f.counts[i]];
    t.counts[i] = std::isfinite(k) ? static_cast<std::uint16_t>(std::clamp(std::lround(k / kpc), 0L, 65535L)) : 0;
  }
  return t;
}

SynthFormat::SynthFormat(std::string_view name) : name_(name) {
  for (const auto& f : detail::FormatTable())
    for (const auto& w : f.synth)
      if (w.name == name) return;
  throw UsageError(fmt::format("unknown synthetic format '{}' (expected {})", name, fmt::join(SynthFormatNames(), ", ")));
}

const char* ToString(const SynthFormat& f) { return f.name().c_str(); }

std::vector<SynthFormat> AllSynthFormats() {
  std::vector<SynthFormat> all;
  for (const std::string& n : SynthFormatNames()) all.emplace_back(n);
  return all;
}

SynthFormat ParseSynthFormat(const std::string& name) { return SynthFormat(name); }

namespace {

std::unique_ptr<detail::SynthSink> OpenSink(const SceneOptions& scene, const SynthFormat& format,
                                            const std::filesystem::path& dir) {
  for (const auto& f : detail::FormatTable())
    for (const auto& w : f.synth)
      if (w.name == format.name()) return w.open(scene, dir);
  throw UsageError("unknown synthetic format '" + format.name() + "'");  // SynthFormat checked it
}

}  // namespace

RecordingFiles RenderRecording(const SceneOptions& scene, const std::vector<double>& times,
                               const std::function<double(double)>& bed_K, const SynthFormat& format,
                               const std::filesystem::path& dir) {
  if (auto why = scene.Validate(); !why.empty()) throw UsageError("synthetic scene: " + why);
  std::filesystem::create_directories(dir);
  const SceneCache cache = BuildCache(scene);
  RecordingFiles files;
  files.format = format;
  const auto sink = OpenSink(scene, format, dir);
  for (std::size_t i = 0; i < times.size(); ++i) {
    const RenderedFrame r = Render(scene, cache, times[i], bed_K(times[i]), i);
    sink->Add(r.frame, i);
  }
  sink->Finish(&files);
  return files;
}

RecordingFiles RenderParticleRecording(const SceneOptions& scene, const std::vector<double>& times,
                                       const std::function<std::vector<Particle>(std::size_t)>& particles,
                                       const SynthFormat& format, const std::filesystem::path& dir) {
  if (auto why = scene.Validate(); !why.empty()) throw UsageError("synthetic scene: " + why);
  std::filesystem::create_directories(dir);
  RecordingFiles files;
  files.format = format;
  const auto sink = OpenSink(scene, format, dir);
  SceneOptions frame_scene = scene;
  for (std::size_t i = 0; i < times.size(); ++i) {
    frame_scene.particles = particles(i);
    if (frame_scene.particles.empty())
      throw UsageError(fmt::format("RenderParticleRecording: frame {} has no particles", i));
    const RenderedFrame r = Render(frame_scene, BuildCache(frame_scene), times[i], 0.0, i);
    sink->Add(r.frame, i);
  }
  sink->Finish(&files);
  return files;
}

RecordingFiles WriteRecording(const SceneOptions& scene, std::span<const Frame> frames, const SynthFormat& format,
                              const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  RecordingFiles files;
  files.format = format;
  const auto sink = OpenSink(scene, format, dir);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].kind != PixelKind::kRadiometric || !frames[i].camera)
      throw UsageError("WriteRecording: frames must be radiometric with camera info");
    sink->Add(frames[i], i);
  }
  sink->Finish(&files);
  return files;
}

Roi SuggestedBedRoi(const SceneOptions& s, int size) {
  SceneOptions plain = s;
  plain.particles.clear();
  plain.mesh_pattern = false;
  plain.reflection_K = 0;
  const SceneCache c = BuildCache(plain);
  double sx = 0, sy = 0, n = 0;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x)
      if (c.surface[static_cast<std::size_t>(y) * s.width + x] == kBed) {
        sx += x + 0.5;
        sy += y + 0.5;
        n += 1;
      }
  if (n == 0) throw UsageError("synthetic scene has no bed");
  for (int sz = size; sz >= 2; --sz) {
    const int x0 = static_cast<int>(std::lround(sx / n - sz / 2.0)), y0 = static_cast<int>(std::lround(sy / n - sz / 2.0));
    bool inside = x0 >= 0 && y0 >= 0 && x0 + sz <= s.width && y0 + sz <= s.height;
    for (int y = y0; inside && y < y0 + sz; ++y)
      for (int x = x0; inside && x < x0 + sz; ++x) inside = c.surface[static_cast<std::size_t>(y) * s.width + x] == kBed;
    if (inside) return Roi::Rect(x0, y0, sz, sz, "bed");
  }
  throw UsageError("synthetic bed too thin for an ROI");
}

std::vector<Particle> ProjectParticles(std::span<const double> x_m, std::span<const double> y_m,
                                       std::span<const double> radius_m, std::span<const double> temperature_K,
                                       double drum_radius_m, const SceneOptions& s) {
  if (x_m.size() != y_m.size() || x_m.size() != radius_m.size() || x_m.size() != temperature_K.size())
    throw UsageError("ProjectParticles: arrays differ in length");
  if (!(drum_radius_m > 0)) throw UsageError("ProjectParticles: drum radius must be > 0 m");
  const double k = s.drum.radius_px / drum_radius_m;
  std::vector<Particle> out(x_m.size());
  for (std::size_t i = 0; i < x_m.size(); ++i)
    out[i] = {s.drum.center_x_px + k * x_m[i], s.drum.center_y_px - k * y_m[i], k * radius_m[i], temperature_K[i]};
  return out;
}

}  // namespace drumlab::thermography
