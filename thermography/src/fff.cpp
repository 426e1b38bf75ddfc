#include "fff.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <ctime>
#include <memory>

#include <charls/charls.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "png16.h"

namespace drumlab::thermography {

const char* ToString(PixelKind kind) {
  switch (kind) {
    case PixelKind::kRadiometric: return "radiometric";
    case PixelKind::kTemperatureLinear: return "temperature_linear";
    case PixelKind::kTemperature: return "temperature";
  }
  return "?";
}

std::string CameraInfo::DateTimeOriginal() const {
  // exiftool rule: local time = UTC - tz * 60 s, printed with the sign of -tz.
  const std::time_t local = static_cast<std::time_t>(unix_time_s - static_cast<std::int64_t>(tz_offset_min) * 60);
  std::tm tm{};
  gmtime_r(&local, &tm);
  char buf[64];
  const int tz = -tz_offset_min;
  const int atz = tz < 0 ? -tz : tz;
  std::snprintf(buf, sizeof buf, "%04d:%02d:%02d %02d:%02d:%02d.%03d%c%02d:%02d", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, subsec_ms, tz < 0 ? '-' : '+',
                atz / 60, atz % 60);
  return buf;
}

namespace detail {

namespace {

constexpr std::uint8_t kPngMagic[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

bool StartsWith(const ByteView& v, std::size_t off, const std::uint8_t* magic, std::size_t n) {
  return v.size() >= off + n && std::memcmp(v.data() + off, magic, n) == 0;
}

std::string Hex(unsigned v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%02x", v);
  return b;
}

struct CharlsDecoder {
  charls_jpegls_decoder* d = charls_jpegls_decoder_create();
  ~CharlsDecoder() { charls_jpegls_decoder_destroy(d); }
};
struct CharlsEncoder {
  charls_jpegls_encoder* e = charls_jpegls_encoder_create();
  ~CharlsEncoder() { charls_jpegls_encoder_destroy(e); }
};

}  // namespace

bool TryParseFffHeader(const ByteView& v, FffHeader* h, std::string* why, std::uint64_t* why_offset,
                       std::uint64_t available, bool file_ends_with_eoi) {
  if (available == 0) available = v.size();
  auto fail = [&](std::uint64_t off, std::string msg) {
    *why = std::move(msg);
    *why_offset = v.base() + off;
    return false;
  };
  if (v.size() < kFffHeaderSize)
    return fail(0, "truncated FFF header: expected 64 bytes, " + std::to_string(v.size()) + " available");
  static const std::uint8_t kMagic[4] = {'F', 'F', 'F', 0};
  if (!StartsWith(v, 0, kMagic, 4)) return fail(0, "expected FFF magic \"FFF\\0\"");
  ByteView hv = v;
  hv.set_big_endian(false);
  std::uint32_t version = hv.U32(0x14, "FFF version");
  if (version < 100 || version >= 200) {
    hv.set_big_endian(true);
    version = hv.U32(0x14, "FFF version");
    if (version < 100 || version >= 200)
      return fail(0x14, "expected FFF version 100..199 in either byte order");
  }
  const std::uint32_t dir = hv.U32(0x18, "FFF directory offset");
  const std::uint32_t count = hv.U32(0x1c, "FFF directory entry count");
  if (count == 0 || count > 4096) return fail(0x1c, "expected 1..4096 directory entries, got " + std::to_string(count));
  if (dir < kFffHeaderSize || dir > v.size() || (v.size() - dir) / kFffEntrySize < count)
    return fail(0x18, "FFF directory (" + std::to_string(count) + " entries at " + std::to_string(dir) +
                          ") extends past the " + std::to_string(v.size()) + " bytes available");
  FffHeader out;
  out.big_endian = hv.big_endian();
  out.origin = hv.Str(4, 16, "FFF origin");
  out.version = version;
  bool has_raw = false;
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::size_t e = dir + i * kFffEntrySize;
    FffEntry en;
    en.type = hv.U16(e, "directory entry type");
    if (en.type == 0) continue;
    en.subtype = hv.U16(e + 2, "entry subtype");
    en.version = hv.U32(e + 4, "entry version");
    en.id = hv.U32(e + 8, "entry id");
    en.offset = hv.U32(e + 12, "entry offset");
    en.length = hv.U32(e + 16, "entry length");
    if (file_ends_with_eoi && en.type == kRawData && en.offset < available && en.length > available - en.offset &&
        en.length - (available - en.offset) <= 16)
      en.length = static_cast<std::uint32_t>(available - en.offset);
    if (en.offset > available || en.length > available - en.offset)
      return fail(e + 12, "record type " + Hex(en.type) + " at " + std::to_string(en.offset) + " with length " +
                              std::to_string(en.length) + " extends past the " + std::to_string(available) +
                              " bytes available (truncated file?)");
    if (en.length > 0 && en.offset < kFffHeaderSize)
      return fail(e + 12, "record type " + Hex(en.type) + " overlaps the FFF header");
    if (en.type == kRawData) has_raw = true;
    out.extent = std::max<std::uint64_t>(out.extent, std::uint64_t{en.offset} + en.length);
    out.entries.push_back(en);
  }
  if (!has_raw) return fail(dir, "expected a RawData (0x01) record in the FFF directory");
  out.extent = std::max<std::uint64_t>(out.extent, dir + std::uint64_t{count} * kFffEntrySize);
  *h = std::move(out);
  return true;
}

FffHeader ParseFffHeader(const ByteView& v, bool file_ends_with_eoi) {
  FffHeader h;
  std::string why;
  std::uint64_t off = 0;
  if (!TryParseFffHeader(v, &h, &why, &off, 0, file_ends_with_eoi)) Fail(v.file(), off, why);
  return h;
}

CameraInfo ParseCameraInfo(const ByteView& r0) {
  ByteView r = r0;
  r.set_big_endian(false);
  const std::uint16_t order = r.U16(0, "CameraInfo byte-order marker");
  if (order != 2) {
    r.set_big_endian(true);
    if (r.U16(0, "CameraInfo byte-order marker") != 2)
      Fail(r.file(), r.base(), "expected CameraInfo byte-order marker 2, got " + std::to_string(order));
  }
  r.Require(0, 0x466, "CameraInfo record");
  CameraInfo c;
  c.object.emissivity = r.F32(0x20, "Emissivity");
  c.object.distance_m = r.F32(0x24, "ObjectDistance");
  c.object.reflected_K = r.F32(0x28, "ReflectedApparentTemperature");
  c.object.atmosphere_K = r.F32(0x2c, "AtmosphericTemperature");
  c.object.window_K = r.F32(0x30, "IRWindowTemperature");
  c.object.window_transmission = r.F32(0x34, "IRWindowTransmission");
  double rh = r.F32(0x3c, "RelativeHumidity");
  c.object.relative_humidity = rh > 2 ? rh / 100.0 : rh;  // exiftool rule (FLIR.pm 0x3c)
  c.planck.R1 = r.F32(0x58, "PlanckR1");
  c.planck.B = r.F32(0x5c, "PlanckB");
  c.planck.F = r.F32(0x60, "PlanckF");
  c.atmosphere.alpha1 = r.F32(0x70, "AtmosphericTransAlpha1");
  c.atmosphere.alpha2 = r.F32(0x74, "AtmosphericTransAlpha2");
  c.atmosphere.beta1 = r.F32(0x78, "AtmosphericTransBeta1");
  c.atmosphere.beta2 = r.F32(0x7c, "AtmosphericTransBeta2");
  c.atmosphere.X = r.F32(0x80, "AtmosphericTransX");
  c.range_max_K = r.F32(0x90, "range");
  c.range_min_K = r.F32(0x94, "range");
  c.max_clip_K = r.F32(0x98, "clip");
  c.min_clip_K = r.F32(0x9c, "clip");
  c.max_warn_K = r.F32(0xa0, "warn");
  c.min_warn_K = r.F32(0xa4, "warn");
  c.max_saturated_K = r.F32(0xa8, "saturated");
  c.min_saturated_K = r.F32(0xac, "saturated");
  c.camera_model = r.Str(0xd4, 32, "CameraModel");
  c.camera_part_number = r.Str(0xf4, 16, "CameraPartNumber");
  c.camera_serial_number = r.Str(0x104, 16, "CameraSerialNumber");
  c.camera_software = r.Str(0x114, 16, "CameraSoftware");
  c.lens_model = r.Str(0x170, 32, "LensModel");
  c.lens_part_number = r.Str(0x190, 16, "LensPartNumber");
  c.lens_serial_number = r.Str(0x1a0, 16, "LensSerialNumber");
  c.field_of_view_deg = r.F32(0x1b4, "FieldOfView");
  c.filter_model = r.Str(0x1ec, 16, "FilterModel");
  c.filter_part_number = r.Str(0x1fc, 32, "FilterPartNumber");
  c.filter_serial_number = r.Str(0x21c, 32, "FilterSerialNumber");
  c.planck.O = r.I32(0x308, "PlanckO");
  c.planck.R2 = r.F32(0x30c, "PlanckR2");
  c.raw_value_range_min = r.U16(0x310, "RawValueRangeMin");
  c.raw_value_range_max = r.U16(0x312, "RawValueRangeMax");
  c.raw_value_median = r.U16(0x338, "RawValueMedian");
  c.raw_value_range = r.U16(0x33c, "RawValueRange");
  c.unix_time_s = r.U32(0x384, "DateTimeOriginal seconds");
  c.subsec_ms = static_cast<int>(r.U32(0x388, "DateTimeOriginal milliseconds") & 0xffff);
  c.tz_offset_min = r.I16(0x38c, "DateTimeOriginal time zone");
  c.focus_step_count = r.U16(0x390, "FocusStepCount");
  c.focus_distance_m = r.F32(0x45c, "FocusDistance");
  c.frame_rate_hz = r.U16(0x464, "FrameRate");
  return c;
}

std::vector<MeasurementTool> ParseMeasurementInfo(const ByteView& r0) {
  ByteView r = r0;
  std::vector<MeasurementTool> tools;
  if (r.size() < 12) return tools;
  r.set_big_endian(false);
  if (r.U16(0, "MeasurementInfo byte order") >= 0x100) r.set_big_endian(true);
  std::size_t pos = 12;
  while (pos + 2 <= r.size()) {
    const std::size_t len = r.U16(pos, "measurement record length");
    if (len < 0x28 || pos + len > r.size()) break;  // exiftool stops here too
    const std::size_t coord_len = r.U16(pos + 4, "measurement coordinate length");
    MeasurementTool t;
    t.type = r.U16(pos + 0x0a, "measurement type");
    if (0x24 + coord_len > len)
      Fail(r.file(), r.base() + pos + 4, "measurement coordinates (" + std::to_string(coord_len) +
                                             " B) exceed the record length " + std::to_string(len));
    for (std::size_t k = 0; k + 2 <= coord_len; k += 2) t.params.push_back(r.U16(pos + 0x24 + k, "measurement params"));
    for (std::size_t p = 0x24 + coord_len; p + 1 < len; p += 2) {
      const std::uint16_t ch = r.U16(pos + p, "measurement label");
      if (ch < 0x20 || ch > 0x7f) break;
      t.label.push_back(static_cast<char>(ch));
    }
    tools.push_back(std::move(t));
    pos += len;
  }
  return tools;
}

void DecodeRawData(const ByteView& r0, Frame* frame) {
  ByteView r = r0;
  r.set_big_endian(false);
  const std::uint16_t order = r.U16(0, "RawData byte-order marker");
  if (order >= 0x100) r.set_big_endian(true);  // exiftool: toggle when the marker reads >= 0x100
  const int w = r.U16(2, "RawData width");
  const int h = r.U16(4, "RawData height");
  if (w < 1 || h < 1 || w > 16384 || h > 16384)
    Fail(r.file(), r.base() + 2, "expected RawData width and height in 1..16384, got " + std::to_string(w) + "x" +
                                     std::to_string(h));
  const std::size_t n = static_cast<std::size_t>(w) * h;
  r.Require(0, 32, "32-byte RawData header");
  ByteView p = r.Sub(32, r.size() - 32, "RawData payload");
  frame->width = w;
  frame->height = h;
  frame->kind = PixelKind::kRadiometric;
  frame->near_lossless = 0;
  static const std::uint8_t kJpeg[3] = {0xff, 0xd8, 0xff};
  if (StartsWith(p, 0, kPngMagic, 8)) {
    const PngInfo png = DecodePng16(p, static_cast<std::uint64_t>(n), PngSampleOrder::kByteSwapped, &frame->counts);
    if (png.width != w || png.height != h)
      Fail(p.file(), p.base(), "expected a 16-bit grey PNG of " + std::to_string(w) + "x" + std::to_string(h) +
                                   " (RawData header), got " + std::to_string(png.width) + "x" +
                                   std::to_string(png.height));
    return;
  }
  if (StartsWith(p, 0, kJpeg, 3)) {
    CharlsDecoder dec;
    if (!dec.d) Fail(p.file(), p.base(), "cannot create a JPEG-LS decoder");
    auto check = [&](charls_jpegls_errc rc, const char* step) {
      if (static_cast<int>(rc) != 0)
        Fail(p.file(), p.base(), std::string("JPEG-LS ") + step + ": " + charls_get_error_message(rc));
    };
    check(charls_jpegls_decoder_set_source_buffer(dec.d, p.data(), p.size()), "source");
    check(charls_jpegls_decoder_read_header(dec.d), "header");
    charls_frame_info fi{};
    check(charls_jpegls_decoder_get_frame_info(dec.d, &fi), "frame info");
    if (static_cast<int>(fi.width) != w || static_cast<int>(fi.height) != h || fi.component_count != 1 ||
        fi.bits_per_sample <= 8 || fi.bits_per_sample > 16)
      Fail(p.file(), p.base(), "expected a 1-component 9..16-bit JPEG-LS frame of " + std::to_string(w) + "x" +
                                   std::to_string(h) + ", got " + std::to_string(fi.width) + "x" +
                                   std::to_string(fi.height) + "x" + std::to_string(fi.component_count) + " at " +
                                   std::to_string(fi.bits_per_sample) + " bits");
    int32_t near = 0;
    check(charls_jpegls_decoder_get_near_lossless(dec.d, 0, &near), "NEAR");
    size_t need = 0;
    check(charls_jpegls_decoder_get_destination_size(dec.d, 0, &need), "size");
    if (need != n * 2) Fail(p.file(), p.base(), "unexpected JPEG-LS destination size " + std::to_string(need));
    frame->counts.resize(n);
    check(charls_jpegls_decoder_decode_to_buffer(dec.d, frame->counts.data(), n * 2, 0), "decode");
    frame->near_lossless = near;
    return;
  }
  p.Require(0, n * 2, "16-bit raw pixels");
  frame->counts.resize(n);
  if (!r.big_endian() && std::endian::native == std::endian::little) {
    std::memcpy(frame->counts.data(), p.data(), n * 2);
  } else {
    const std::uint8_t* s = p.data();
    const bool be = r.big_endian();
    for (std::size_t i = 0; i < n; ++i)
      frame->counts[i] = be ? static_cast<std::uint16_t>(s[2 * i] << 8 | s[2 * i + 1])
                            : static_cast<std::uint16_t>(s[2 * i + 1] << 8 | s[2 * i]);
  }
}

void DecodeFffFrame(const ByteView& v, Frame* frame, bool pixels, bool file_ends_with_eoi) {
  const FffHeader h = ParseFffHeader(v, file_ends_with_eoi);
  frame->camera.reset();
  frame->tools.clear();
  frame->unix_time_s.reset();
  const FffEntry* raw = nullptr;
  for (const FffEntry& e : h.entries) {
    if (e.type == kCameraInfo && !frame->camera) {
      frame->camera = ParseCameraInfo(v.Sub(e.offset, e.length, "CameraInfo record"));
    } else if (e.type == kMeasurementInfo && frame->tools.empty()) {
      frame->tools = ParseMeasurementInfo(v.Sub(e.offset, e.length, "MeasurementInfo record"));
    } else if (e.type == kRawData && !raw) {
      raw = &e;
    }
  }
  if (frame->camera && frame->camera->unix_time_s > 0) frame->unix_time_s = frame->camera->UnixTime();
  frame->kind = PixelKind::kRadiometric;
  frame->kelvin_per_count = 0.0;
  frame->temperature_K.clear();
  if (pixels) {
    DecodeRawData(v.Sub(raw->offset, raw->length, "RawData record"), frame);
  } else {
    ByteView r = v.Sub(raw->offset, raw->length, "RawData record");
    if (r.U16(0, "RawData byte-order marker") >= 0x100) r.set_big_endian(true);
    frame->width = r.U16(2, "RawData width");
    frame->height = r.U16(4, "RawData height");
  }
}

std::string EncodeCameraInfo(const CameraInfo& c) {
  std::string s(kCameraInfoSize, '\0');
  PutU16(s, 0, 2);
  PutF32(s, 0x20, static_cast<float>(c.object.emissivity));
  PutF32(s, 0x24, static_cast<float>(c.object.distance_m));
  PutF32(s, 0x28, static_cast<float>(c.object.reflected_K));
  PutF32(s, 0x2c, static_cast<float>(c.object.atmosphere_K));
  PutF32(s, 0x30, static_cast<float>(c.object.window_K));
  PutF32(s, 0x34, static_cast<float>(c.object.window_transmission));
  PutF32(s, 0x3c, static_cast<float>(c.object.relative_humidity));
  PutF32(s, 0x58, static_cast<float>(c.planck.R1));
  PutF32(s, 0x5c, static_cast<float>(c.planck.B));
  PutF32(s, 0x60, static_cast<float>(c.planck.F));
  PutF32(s, 0x70, static_cast<float>(c.atmosphere.alpha1));
  PutF32(s, 0x74, static_cast<float>(c.atmosphere.alpha2));
  PutF32(s, 0x78, static_cast<float>(c.atmosphere.beta1));
  PutF32(s, 0x7c, static_cast<float>(c.atmosphere.beta2));
  PutF32(s, 0x80, static_cast<float>(c.atmosphere.X));
  PutF32(s, 0x90, static_cast<float>(c.range_max_K));
  PutF32(s, 0x94, static_cast<float>(c.range_min_K));
  PutF32(s, 0x98, static_cast<float>(c.max_clip_K));
  PutF32(s, 0x9c, static_cast<float>(c.min_clip_K));
  PutF32(s, 0xa0, static_cast<float>(c.max_warn_K));
  PutF32(s, 0xa4, static_cast<float>(c.min_warn_K));
  PutF32(s, 0xa8, static_cast<float>(c.max_saturated_K));
  PutF32(s, 0xac, static_cast<float>(c.min_saturated_K));
  PutStr(s, 0xd4, c.camera_model, 32);
  PutStr(s, 0xf4, c.camera_part_number, 16);
  PutStr(s, 0x104, c.camera_serial_number, 16);
  PutStr(s, 0x114, c.camera_software, 16);
  PutStr(s, 0x170, c.lens_model, 32);
  PutStr(s, 0x190, c.lens_part_number, 16);
  PutStr(s, 0x1a0, c.lens_serial_number, 16);
  PutF32(s, 0x1b4, static_cast<float>(c.field_of_view_deg));
  PutStr(s, 0x1ec, c.filter_model, 16);
  PutStr(s, 0x1fc, c.filter_part_number, 32);
  PutStr(s, 0x21c, c.filter_serial_number, 32);
  PutU32(s, 0x308, static_cast<std::uint32_t>(static_cast<std::int32_t>(std::lround(c.planck.O))));
  PutF32(s, 0x30c, static_cast<float>(c.planck.R2));
  PutU16(s, 0x310, c.raw_value_range_min);
  PutU16(s, 0x312, c.raw_value_range_max);
  PutU16(s, 0x338, c.raw_value_median);
  PutU16(s, 0x33c, c.raw_value_range);
  PutU32(s, 0x384, static_cast<std::uint32_t>(c.unix_time_s));
  PutU32(s, 0x388, static_cast<std::uint32_t>(c.subsec_ms));
  PutU16(s, 0x38c, static_cast<std::uint16_t>(static_cast<std::int16_t>(c.tz_offset_min)));
  PutU16(s, 0x390, static_cast<std::uint16_t>(c.focus_step_count));
  PutF32(s, 0x45c, static_cast<float>(c.focus_distance_m));
  PutU16(s, 0x464, static_cast<std::uint16_t>(c.frame_rate_hz));
  return s;
}

std::string EncodeMeasurementInfo(const std::vector<MeasurementTool>& tools) {
  std::string s(12, '\0');
  PutU16(s, 0, 2);  // byte-order marker: exiftool toggles to little-endian when it reads >= 0x100
  for (const MeasurementTool& t : tools) {
    const std::size_t coord = t.params.size() * 2;
    const std::size_t len = std::max<std::size_t>(0x28, 0x24 + coord + 2 * t.label.size() + 2);
    std::string r(len, '\0');
    PutU16(r, 0, static_cast<std::uint16_t>(len));
    PutU16(r, 4, static_cast<std::uint16_t>(coord));
    PutU16(r, 0x0a, static_cast<std::uint16_t>(t.type));
    for (std::size_t k = 0; k < t.params.size(); ++k) PutU16(r, 0x24 + 2 * k, static_cast<std::uint16_t>(t.params[k]));
    for (std::size_t k = 0; k < t.label.size(); ++k)
      PutU16(r, 0x24 + coord + 2 * k, static_cast<std::uint16_t>(static_cast<unsigned char>(t.label[k])));
    s += r;
  }
  return s;
}

std::string EncodeRawData(int w, int h, const std::vector<std::uint16_t>& counts, RawEncoding enc) {
  const std::size_t n = static_cast<std::size_t>(w) * h;
  if (counts.size() != n) throw std::invalid_argument("EncodeRawData: counts size does not match width*height");
  std::string s(32, '\0');
  PutU16(s, 0, 2);
  PutU16(s, 2, static_cast<std::uint16_t>(w));
  PutU16(s, 4, static_cast<std::uint16_t>(h));
  PutU16(s, 12, static_cast<std::uint16_t>(w - 1));
  PutU16(s, 16, static_cast<std::uint16_t>(h - 1));
  if (enc == RawEncoding::kLittleEndian) {
    s.resize(32 + 2 * n);
    for (std::size_t i = 0; i < n; ++i) PutU16(s, 32 + 2 * i, counts[i]);
  } else if (enc == RawEncoding::kPng) {
    cv::Mat img(h, w, CV_16UC1);
    for (int y = 0; y < h; ++y) {
      std::uint16_t* row = img.ptr<std::uint16_t>(y);
      const std::uint16_t* in = counts.data() + static_cast<std::size_t>(y) * w;
      for (int x = 0; x < w; ++x) row[x] = static_cast<std::uint16_t>(in[x] << 8 | in[x] >> 8);
    }
    std::vector<std::uint8_t> png;
    if (!cv::imencode(".png", img, png, {cv::IMWRITE_PNG_COMPRESSION, kPngZlibLevel})) throw RuntimeFailure("PNG encoding of the raw image failed");
    s.append(reinterpret_cast<const char*>(png.data()), png.size());
  } else {
    CharlsEncoder enc_;
    charls_frame_info fi{static_cast<uint32_t>(w), static_cast<uint32_t>(h), 16, 1};
    auto check = [](charls_jpegls_errc rc) {
      if (static_cast<int>(rc) != 0)
        throw RuntimeFailure(std::string("JPEG-LS encoding failed: ") + charls_get_error_message(rc));
    };
    check(charls_jpegls_encoder_set_frame_info(enc_.e, &fi));
    check(charls_jpegls_encoder_set_near_lossless(enc_.e, 0));
    size_t cap = 0;
    check(charls_jpegls_encoder_get_estimated_destination_size(enc_.e, &cap));
    std::vector<std::uint8_t> out(cap);
    check(charls_jpegls_encoder_set_destination_buffer(enc_.e, out.data(), out.size()));
    check(charls_jpegls_encoder_encode_from_buffer(enc_.e, counts.data(), n * 2, 0));
    size_t written = 0;
    check(charls_jpegls_encoder_get_bytes_written(enc_.e, &written));
    s.append(reinterpret_cast<const char*>(out.data()), written);
  }
  return s;
}

std::string EncodeFffFrame(const Frame& frame, const std::string& origin, std::uint32_t version, bool be,
                           RawEncoding enc) {
  struct Rec {
    std::uint16_t type, subtype;
    std::string data;
  };
  std::vector<Rec> recs;
  if (frame.camera) recs.push_back({kCameraInfo, 1, EncodeCameraInfo(*frame.camera)});
  if (!frame.tools.empty()) recs.push_back({kMeasurementInfo, 1, EncodeMeasurementInfo(frame.tools)});
  const std::uint16_t raw_sub = enc == RawEncoding::kLittleEndian ? 2 : enc == RawEncoding::kPng ? 3 : 4;
  recs.push_back({kRawData, raw_sub, EncodeRawData(frame.width, frame.height, frame.counts, enc)});
  std::string s(kFffHeaderSize + recs.size() * kFffEntrySize, '\0');
  s[0] = 'F';
  s[1] = 'F';
  s[2] = 'F';
  PutStr(s, 4, origin, 16);
  PutU32(s, 0x14, version, be);
  PutU32(s, 0x18, static_cast<std::uint32_t>(kFffHeaderSize), be);
  PutU32(s, 0x1c, static_cast<std::uint32_t>(recs.size()), be);
  PutU32(s, 0x20, static_cast<std::uint32_t>(recs.size() + 1), be);
  std::size_t off = s.size();
  for (std::size_t i = 0; i < recs.size(); ++i) {
    const std::size_t e = kFffHeaderSize + i * kFffEntrySize;
    PutU16(s, e, recs[i].type, be);
    PutU16(s, e + 2, recs[i].subtype, be);
    PutU32(s, e + 4, 100, be);
    PutU32(s, e + 8, static_cast<std::uint32_t>(i + 1), be);
    PutU32(s, e + 12, static_cast<std::uint32_t>(off), be);
    PutU32(s, e + 16, static_cast<std::uint32_t>(recs[i].data.size()), be);
    off += recs[i].data.size();
  }
  for (const Rec& r : recs) s += r.data;
  return s;
}

}  // namespace detail
}  // namespace drumlab::thermography
