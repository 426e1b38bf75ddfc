// Thermimage raw export (R package Thermimage, writeFlirBin with a temperature look-up): headerless
// 32-bit little-endian floats in degrees Celsius, frame after frame, each row-major from the first
// row of the camera's buffer. The geometry lives in the file name only:
//   <stem>_W<width>_H<height>_F<frames>_I<interval s>.raw   (I may be empty: one frame)
// e.g. FLIRjpg_W640_H480_F1_I.raw, SampleSEQ_W640_H480_F2_I3.97.raw (notes §1.2, §1.4). The
// values are temperatures already converted with the source file's own calibration and object
// parameters: no Planck constants travel with them, so, as for CSV exports, new object parameters
// cannot be applied. The same export without a look-up (16-bit raw counts, 2 bytes a pixel) has
// no calibration at all and is refused with a message saying so.
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <regex>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/thermography/convert.h"
#include "drumlab/thermography/radiometry.h"
#include "formats/format_table.h"
#include "single_frame_file.h"
#include "synth_files.h"

namespace drumlab::thermography::detail {

namespace {

constexpr std::uint64_t kBytesPerValue = 4;                 // float32
constexpr std::uint64_t kMaxFrames = std::uint64_t{1} << 24;  // a day at 200 Hz

struct RawGeometry {
  int width = 0, height = 0;
  std::uint64_t frames = 0;
  std::optional<double> interval_s;
  std::uint64_t frame_bytes() const { return static_cast<std::uint64_t>(width) * height * kBytesPerValue; }
};

std::uint64_t ParseCount(const std::string& digits, const std::string& file, const char* what, std::uint64_t max) {
  std::uint64_t v = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  if (ec != std::errc() || end != digits.data() + digits.size() || v < 1 || v > max)
    throw InputError(fmt::format("{}: file name: {} '{}' must be a whole number in 1..{}", file, what, digits, max));
  return v;
}

// Geometry from the name; strict: every field present, in range, the interval a finite number > 0.
RawGeometry ParseName(const std::filesystem::path& path) {
  static const std::regex kName(R"(^.*_W([0-9]+)_H([0-9]+)_F([0-9]+)_I([^_]*)\.[Rr][Aa][Ww]$)");
  const std::string file = path.string();
  const std::string name = path.filename().string();
  std::smatch m;
  if (!std::regex_match(name, m, kName))
    throw InputError(file + ": file name: expected <stem>_W<width>_H<height>_F<frames>_I<interval s>.raw "
                            "(Thermimage raw export; the geometry is in the name only)");
  RawGeometry g;
  g.width = static_cast<int>(ParseCount(m[1].str(), file, "width W", 65535));
  g.height = static_cast<int>(ParseCount(m[2].str(), file, "height H", 65535));
  if (static_cast<std::uint64_t>(g.width) * g.height > kMaxPixels)
    throw InputError(fmt::format("{}: file name: {}x{} pixels exceed the 8192x8192 limit", file, g.width, g.height));
  g.frames = ParseCount(m[3].str(), file, "frame count F", kMaxFrames);
  const std::string interval = m[4].str();
  if (!interval.empty()) {
    double v = 0;
    const auto [end, ec] = std::from_chars(interval.data(), interval.data() + interval.size(), v);
    if (ec != std::errc() || end != interval.data() + interval.size() || !std::isfinite(v) || !(v > 0))
      throw InputError(fmt::format("{}: file name: interval I '{}' must be a number of seconds > 0 (or empty)", file,
                                   interval));
    g.interval_s = v;
  }
  return g;
}

// The byte size the name promises, checked before anything is allocated.
void CheckSize(const RawGeometry& g, std::uint64_t size, const std::string& file) {
  const std::uint64_t values = g.frame_bytes() / kBytesPerValue * g.frames;
  if (size == values * kBytesPerValue) return;
  if (size == values * 2)
    throw InputError(fmt::format("{}: {} bytes = {}x{}x{} 16-bit values: raw counts (Thermimage writeFlirBin without "
                                 "a temperature look-up) carry no calibration; read the source JPEG/SEQ instead, or "
                                 "export temperatures (32-bit)",
                                 file, size, g.width, g.height, g.frames));
  throw InputError(fmt::format("{}: {} bytes, expected {} ({}x{} pixels x {} frames x 4-byte float) from the file name",
                               file, size, values * kBytesPerValue, g.width, g.height, g.frames));
}

void DecodeFrame(const std::uint8_t* bytes, const RawGeometry& g, const std::string& source, Frame* frame) {
  ResetFrame(frame, source, PixelKind::kTemperature);
  frame->width = g.width;
  frame->height = g.height;
  frame->temperature_K.resize(frame->pixels());
  for (std::size_t i = 0; i < frame->pixels(); ++i) {
    const std::uint8_t* p = bytes + 4 * i;
    const std::uint32_t u = std::uint32_t{p[3]} << 24 | std::uint32_t{p[2]} << 16 | std::uint32_t{p[1]} << 8 | p[0];
    float celsius;
    std::memcpy(&celsius, &u, 4);
    // NaN stays NaN (ROI statistics exclude it); the offset in double as for CSV values.
    frame->temperature_K[i] = static_cast<float>(static_cast<double>(celsius) + kCelsiusOffsetK);
  }
}

class RawFile final : public FrameSource {
 public:
  explicit RawFile(const std::filesystem::path& path)
      : name_(path.string()),
        geometry_(ParseName(path)),
        file_(path, std::numeric_limits<std::uint64_t>::max(), "Thermimage raw export") {
    CheckSize(geometry_, file_.size(), name_);
  }
  std::size_t size() const override { return static_cast<std::size_t>(geometry_.frames); }
  bool single_frame() const override { return false; }
  std::optional<double> frame_interval_s() const override { return geometry_.interval_s; }
  void Read(std::size_t i, Frame* frame, bool pixels) const override {
    if (i >= size()) throw std::out_of_range(name_ + ": frame index " + std::to_string(i) + " out of range");
    const std::string source = name_ + "#" + std::to_string(i);
    if (!pixels) {
      ResetFrame(frame, source, PixelKind::kTemperature);
      return;
    }
    thread_local std::vector<std::uint8_t> buffer;
    buffer.resize(static_cast<std::size_t>(geometry_.frame_bytes()));
    file_.Read(i * geometry_.frame_bytes(), buffer.size(), buffer.data());
    DecodeFrame(buffer.data(), geometry_, source, frame);
  }

 private:
  std::string name_;
  RawGeometry geometry_;
  InputFile file_;
};

// Fuzz input: the file name on the first line, then the payload.
void Fuzz(std::span<const std::uint8_t> data, const std::function<void(const Frame&)>& use) {
  const auto* nl = static_cast<const std::uint8_t*>(std::memchr(data.data(), '\n', data.size()));
  if (!nl) return;
  const std::string name(reinterpret_cast<const char*>(data.data()), static_cast<std::size_t>(nl - data.data()));
  const std::span<const std::uint8_t> payload = data.subspan(static_cast<std::size_t>(nl - data.data()) + 1);
  const RawGeometry g = ParseName(name);
  CheckSize(g, payload.size(), name);
  Frame f;
  for (std::uint64_t k = 0; k < g.frames && k < 4; ++k) {
    DecodeFrame(payload.data() + k * g.frame_bytes(), g, name, &f);
    use(f);
  }
}

// Synthetic writer: the camera's view converted with its own parameters (FLIR form), as a
// temperature export from Thermimage; evenly spaced frames (the name holds one interval).
class RawSink final : public SynthSink {
 public:
  explicit RawSink(std::filesystem::path dir) : dir_(std::move(dir)), writer_(dir_ / "recording.raw") {}
  void Add(const Frame& f, std::size_t index) override {
    if (index == 0) {
      width_ = f.width;
      height_ = f.height;
    } else if (f.width != width_ || f.height != height_) {
      throw UsageError("thermimage-raw: all frames of a recording must have one size");
    }
    times_.push_back(f.time_s);
    const ObjectTemperatureModel m(f.camera->planck, f.camera->atmosphere, f.camera->object, ObjectModel::kFlir);
    const CountsToKelvinTable table(m);
    std::vector<float> k(f.pixels());
    table.Apply(f.counts, k);
    std::string bytes(4 * k.size(), '\0');
    for (std::size_t i = 0; i < k.size(); ++i) {
      const float celsius = static_cast<float>(static_cast<double>(k[i]) - kCelsiusOffsetK);
      std::uint32_t u;
      std::memcpy(&u, &celsius, 4);
      for (int b = 0; b < 4; ++b) bytes[4 * i + b] = static_cast<char>((u >> (8 * b)) & 0xff);
    }
    writer_.Append(bytes);
  }
  void Finish(RecordingFiles* files) override {
    std::string interval;
    if (times_.size() >= 2) {
      const double dt = times_[1] - times_[0];
      for (std::size_t i = 1; i < times_.size(); ++i)
        if (!(std::abs(times_[i] - times_[0] - static_cast<double>(i) * dt) <= 1e-9 * std::max(1.0, std::abs(times_[i]))))
          throw UsageError("thermimage-raw: frames must be evenly spaced in time (the file name holds one interval)");
      if (!(dt > 0)) throw UsageError("thermimage-raw: frame times must increase");
      interval = fmt::format("{}", dt);
    }
    const auto path = dir_ / fmt::format("recording_W{}_H{}_F{}_I{}.raw", width_, height_, times_.size(), interval);
    writer_.Commit(path);
    files->files = {path};
  }

 private:
  std::filesystem::path dir_;
  StreamWriter writer_;
  int width_ = 0, height_ = 0;
  std::vector<double> times_;
};

}  // namespace

FormatSpec ThermimageRawFormat() {
  return {
      .name = "thermimage_raw",
      .description = "Thermimage raw temperature export",
      .extensions = {".raw"},
      // Headerless: the extension decides; the name's geometry is checked on open.
      .matches = [](std::span<const std::uint8_t>, const std::filesystem::path& path) {
        std::string e = path.extension().string();
        for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        return e == ".raw";
      },
      .open = [](const std::filesystem::path& path, const ReadOptions&) -> std::unique_ptr<FrameSource> {
        return std::make_unique<RawFile>(path);
      },
      .fuzz_target = "thermimage_raw",
      .fuzz = Fuzz,
      .synth = {{"thermimage-raw",
                 [](const SceneOptions&, const std::filesystem::path& dir) -> std::unique_ptr<SynthSink> {
                   return std::make_unique<RawSink>(dir);
                 }}},
  };
}

}  // namespace drumlab::thermography::detail
