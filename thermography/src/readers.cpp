#include "drumlab/thermography/readers.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <regex>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bytes.h"
#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "fff.h"
#include "metadata.h"
#include "png16.h"

namespace drumlab::thermography {

using detail::ByteView;
using detail::Fail;

namespace {

// A single-frame file is at most an 8192x8192 CSV matrix of a few characters per value; the bound
// stops a wrong path (a whole recording, an image dump) from filling the memory.
constexpr std::uint64_t kMaxSingleFrameFileBytes = std::uint64_t{1} << 30;

void ReadWholeFile(const std::filesystem::path& path, std::vector<std::uint8_t>* out) {
  const InputFile file(path, kMaxSingleFrameFileBytes, "single-frame camera file");
  out->resize(static_cast<std::size_t>(file.size()));
  file.Read(0, out->size(), out->data());
}

// Per-thread buffers reused from frame to frame: a whole single-frame file, and the FFF stream
// reassembled from a JPEG's APP1 chunks.
std::vector<std::uint8_t>& FileBuffer() {
  thread_local std::vector<std::uint8_t> buf;
  return buf;
}
std::vector<std::uint8_t>& FffBuffer() {
  thread_local std::vector<std::uint8_t> buf;
  return buf;
}

// Clears what a single-frame reader may leave from the previous frame in a reused Frame.
void ResetFrame(Frame* f, const std::string& name, PixelKind kind) {
  f->kind = kind;
  f->kelvin_per_count = 0.0;
  f->unix_time_s.reset();
  f->camera.reset();
  f->tools.clear();
  f->near_lossless = 0;
  f->source = name;
  if (kind == PixelKind::kTemperature) f->counts.clear();
  else f->temperature_K.clear();
}

bool HasMagic(std::span<const std::uint8_t> b, std::initializer_list<std::uint8_t> m) {
  if (b.size() < m.size()) return false;
  return std::equal(m.begin(), m.end(), b.begin());
}

}  // namespace

const char* ToString(FileFormat f) {
  switch (f) {
    case FileFormat::kFlirJpeg: return "flir_jpeg";
    case FileFormat::kSeq: return "seq";
    case FileFormat::kCsq: return "csq";
    case FileFormat::kTiff: return "tiff";
    case FileFormat::kPng: return "png";
    case FileFormat::kCsv: return "csv";
  }
  return "?";
}

FileFormat DetectFormat(const std::filesystem::path& path) {
  // Multi-frame recordings may be of any size: they are read frame by frame.
  const InputFile file(path, std::numeric_limits<std::uint64_t>::max(), "camera file");
  std::uint8_t head[64] = {};
  const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(file.size(), sizeof head));
  file.Read(0, n, head);
  std::span<const std::uint8_t> b(head, n);
  if (HasMagic(b, {'F', 'F', 'F', 0})) {
    return (n >= 8 && std::memcmp(head + 4, "RTP", 3) == 0) ? FileFormat::kCsq : FileFormat::kSeq;
  }
  if (HasMagic(b, {0xff, 0xd8, 0xff})) return FileFormat::kFlirJpeg;
  if (HasMagic(b, {'I', 'I', 42, 0}) || HasMagic(b, {'M', 'M', 0, 42})) return FileFormat::kTiff;
  if (HasMagic(b, {0x89, 'P', 'N', 'G'})) return FileFormat::kPng;
  if (n == 0) throw InputError(path.string() + ": offset 0: empty file, expected a thermal image");
  bool text = true;
  for (std::size_t i = 0; i < n; ++i)
    if (head[i] == 0 || (head[i] < 0x09) || (head[i] > 0x0d && head[i] < 0x20)) text = false;
  if (text) return FileFormat::kCsv;
  throw InputError(path.string() + ": offset 0: unknown format; expected FLIR JPEG (FF D8 FF), SEQ/CSQ (\"FFF\\0\"), "
                   "TIFF, PNG or a CSV matrix");
}

// ---------------------------------------------------------------- FLIR JPEG

void DecodeFlirJpeg(std::span<const std::uint8_t> bytes, const std::string& name, Frame* frame, bool pixels) {
  ByteView v(bytes, name, 0, /*big_endian=*/true);  // JPEG marker lengths are big-endian
  if (v.size() < 4 || v.data()[0] != 0xff || v.data()[1] != 0xd8)
    Fail(name, 0, "expected JPEG start-of-image FF D8");
  std::map<int, std::pair<std::size_t, std::size_t>> chunks;  // chunk number -> (offset, length)
  int last_chunk = -1;
  std::size_t pos = 2;
  while (pos < v.size()) {
    if (v.U8(pos, "JPEG marker") != 0xff) Fail(name, pos, "expected a JPEG marker (FF xx)");
    std::size_t m = pos + 1;
    while (m < v.size() && v.data()[m] == 0xff) ++m;  // fill bytes
    const std::uint8_t marker = v.U8(m, "JPEG marker code");
    pos = m + 1;
    if (marker == 0xd9 || marker == 0xda) break;  // EOI / start of scan: FLIR segments come before
    if ((marker >= 0xd0 && marker <= 0xd7) || marker == 0x01) continue;
    const std::size_t len = v.U16(pos, "JPEG segment length");
    if (len < 2) Fail(name, pos, "JPEG segment length must be >= 2");
    v.Require(pos, len, "JPEG segment");
    if (marker == 0xe1 && len >= 2 + 8 && std::memcmp(v.data() + pos + 2, "FLIR\0", 5) == 0) {
      const int number = v.data()[pos + 2 + 6];
      const int last = v.data()[pos + 2 + 7];
      if (last_chunk >= 0 && last != last_chunk)
        Fail(name, pos + 2 + 7, "FLIR APP1 chunk " + std::to_string(number) + " says the last chunk is " +
                                    std::to_string(last) + ", earlier chunks said " + std::to_string(last_chunk));
      last_chunk = last;
      if (!chunks.emplace(number, std::make_pair(pos + 2 + 8, len - 2 - 8)).second)
        Fail(name, pos + 2 + 6, "duplicate FLIR APP1 chunk " + std::to_string(number));
    }
    pos += len;
  }
  if (chunks.empty()) Fail(name, 0, "no FLIR APP1 segment: not a FLIR radiometric JPEG");
  std::vector<std::uint8_t>& fff = FffBuffer();
  fff.clear();
  for (int k = 0; k <= last_chunk; ++k) {
    auto it = chunks.find(k);
    if (it == chunks.end())
      Fail(name, v.size(), "FLIR APP1 chunk " + std::to_string(k) + " of 0.." + std::to_string(last_chunk) +
                               " is missing (truncated file?)");
    fff.insert(fff.end(), bytes.begin() + static_cast<std::ptrdiff_t>(it->second.first),
               bytes.begin() + static_cast<std::ptrdiff_t>(it->second.first + it->second.second));
  }
  detail::DecodeFffFrame(ByteView(fff, name + " [FFF stream reassembled from APP1]"), frame, pixels);
  frame->source = name;
}

Frame DecodeFlirJpeg(std::span<const std::uint8_t> bytes, const std::string& name, bool pixels) {
  Frame frame;
  DecodeFlirJpeg(bytes, name, &frame, pixels);
  return frame;
}

Frame ReadFlirJpeg(const std::filesystem::path& path) {
  std::vector<std::uint8_t>& bytes = FileBuffer();
  ReadWholeFile(path, &bytes);
  return DecodeFlirJpeg(bytes, path.string());
}

// ---------------------------------------------------------------- TLinear TIFF / PNG

namespace {

constexpr std::uint64_t kMaxPixels = 8192ull * 8192ull;

const char* TiffTagName(std::uint16_t tag) {
  switch (tag) {
    case 256: return "ImageWidth";
    case 257: return "ImageLength";
    case 258: return "BitsPerSample";
    case 270: return "ImageDescription";
    case 277: return "SamplesPerPixel";
    case 322: return "TileWidth";
    case 323: return "TileLength";
    default: return "tag";
  }
}

// ImageDescription (tag 270) of the first IFD, or "". Checks, before any decoder allocates, that
// the image is single-channel 16-bit with at most kMaxPixels pixels (and tiles). Each tag must
// appear once: libtiff keeps the first of two copies, so a check that read another copy would
// bound a value the decoder never uses.
std::string TiffDescription(const ByteView& v0) {
  ByteView v = v0;
  v.set_big_endian(v.data()[0] == 'M');
  const std::uint32_t ifd = v.U32(4, "TIFF first IFD offset");
  const std::uint16_t n = v.U16(ifd, "TIFF IFD entry count");
  std::map<std::uint16_t, std::size_t> entry;  // tag -> offset of its IFD entry
  for (std::uint16_t i = 0; i < n; ++i) {
    const std::size_t e = ifd + 2 + 12u * i;
    const std::uint16_t tag = v.U16(e, "TIFF tag");
    if (const auto [first, added] = entry.emplace(tag, e); !added)
      Fail(v.file(), v.base() + e,
           fmt::format("duplicate TIFF tag {} ({}), first at offset {}", tag, TiffTagName(tag), v.base() + first->second));
  }
  // The single SHORT or LONG value of `tag`, or `absent` (TIFF's default) when it is not there.
  auto value = [&](std::uint16_t tag, std::optional<std::uint32_t> absent) -> std::uint64_t {
    const auto it = entry.find(tag);
    if (it == entry.end()) {
      if (!absent) Fail(v.file(), ifd, fmt::format("no TIFF tag {} ({})", tag, TiffTagName(tag)));
      return *absent;
    }
    const std::size_t e = it->second;
    const std::uint16_t type = v.U16(e + 2, "TIFF type");
    const std::uint32_t count = v.U32(e + 4, "TIFF count");
    if ((type != 3 && type != 4) || count != 1)
      Fail(v.file(), v.base() + e,
           fmt::format("TIFF tag {} ({}): expected one SHORT or LONG value, got type {} count {}", tag,
                       TiffTagName(tag), type, count));
    return type == 3 ? v.U16(e + 8, "TIFF value") : v.U32(e + 8, "TIFF value");
  };
  const std::uint64_t width = value(256, std::nullopt), height = value(257, std::nullopt);
  if (width * height > kMaxPixels)
    Fail(v.file(), ifd, fmt::format("TIFF image of {}x{} pixels exceeds the 8192x8192 limit", width, height));
  if (entry.count(322) || entry.count(323)) {
    const std::uint64_t tile_w = value(322, std::nullopt), tile_h = value(323, std::nullopt);
    if (tile_w * tile_h > kMaxPixels)
      Fail(v.file(), ifd, fmt::format("TIFF tile of {}x{} pixels exceeds the 8192x8192 limit", tile_w, tile_h));
  }
  // More samples or bits per pixel would multiply what the decoder allocates.
  const std::uint64_t samples = value(277, 1);
  const std::uint64_t bits = samples == 1 ? value(258, 1) : 0;
  if (samples != 1 || bits != 16)
    Fail(v.file(), ifd,
         fmt::format("expected a single-channel 16-bit temperature-linear TIFF, got {} samples per pixel{}", samples,
                     samples == 1 ? fmt::format(" of {} bits", bits) : std::string()));
  if (const auto it = entry.find(270); it != entry.end()) {
    const std::size_t e = it->second;
    const std::uint32_t count = v.U32(e + 4, "TIFF ImageDescription count");
    const std::uint32_t off = count <= 4 ? static_cast<std::uint32_t>(e + 8) : v.U32(e + 8, "TIFF ImageDescription offset");
    return v.Str(off, count, "TIFF ImageDescription");
  }
  return {};
}

}  // namespace

void DecodeTLinearImage(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                        Frame* frame, bool pixels) {
  ByteView v(bytes, name);
  ResetFrame(frame, name, PixelKind::kTemperatureLinear);
  frame->kelvin_per_count = options.tlinear_kelvin_per_count;
  const bool tiff = HasMagic(bytes, {'I', 'I', 42, 0}) || HasMagic(bytes, {'M', 'M', 0, 42});
  const bool png = HasMagic(bytes, {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'});
  if (!tiff && !png) Fail(name, 0, "expected a TIFF (II*\\0 / MM\\0*) or PNG signature");
  std::string text;
  if (png) {
    const detail::PngInfo info =
        pixels ? detail::DecodePng16(v, kMaxPixels, detail::PngSampleOrder::kBigEndian, &frame->counts, "drumlab")
               : detail::ParsePng16(v, kMaxPixels, "drumlab");
    frame->width = info.width;
    frame->height = info.height;
    text = info.text;
  } else {
    text = TiffDescription(v);
  }
  if (text.find(detail::kTLinearMetadataKey) != std::string::npos) detail::DecodeTLinearMetadata(text, name, frame);
  if (!pixels || png) return;
  cv::Mat img;
  try {
    img = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<std::uint8_t*>(bytes.data())),
                       cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    Fail(name, 0, std::string("corrupt image: ") + e.what());
  }
  if (img.empty()) Fail(name, 0, "corrupt or truncated image: OpenCV could not decode it");
  if (img.type() != CV_16UC1)
    Fail(name, 0, "expected a single-channel 16-bit temperature-linear image, got OpenCV type " +
                      std::to_string(img.type()) + " (" + std::to_string(img.channels()) + " channels)");
  frame->width = img.cols;
  frame->height = img.rows;
  frame->counts.resize(frame->pixels());
  for (int y = 0; y < img.rows; ++y)
    std::memcpy(frame->counts.data() + static_cast<std::size_t>(y) * img.cols, img.ptr<std::uint16_t>(y),
                static_cast<std::size_t>(img.cols) * 2);
}

Frame DecodeTLinearImage(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                         bool pixels) {
  Frame frame;
  DecodeTLinearImage(bytes, name, options, &frame, pixels);
  return frame;
}

Frame ReadTLinearImage(const std::filesystem::path& path, const ReadOptions& options) {
  std::vector<std::uint8_t>& bytes = FileBuffer();
  ReadWholeFile(path, &bytes);
  return DecodeTLinearImage(bytes, path.string(), options);
}

// ---------------------------------------------------------------- CSV

namespace {

constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                             1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

// Appends the digits at p to `mantissa` (stops at the line's terminator). Byte by byte on
// purpose: the branch predictor learns an export's fixed digit counts, so the scan runs ahead
// without waiting for each load (a word-wise scan makes every field's end depend on a load and
// was slower).
struct Digits {
  const char* end;
  std::uint64_t mantissa;
};
inline Digits ScanDigits(const char* p, std::uint64_t mantissa) {
  for (; static_cast<unsigned>(*p - '0') < 10; ++p) mantissa = mantissa * 10 + static_cast<unsigned>(*p - '0');
  return {p, mantissa};
}

// [-]digits[.digits] (or `decimal` for the point) with at most 19 digits whose integer mantissa
// is below 2^53 and at most 22 of them after the point: mantissa / 10^k is then one correctly
// rounded division of two exact doubles, the same double std::from_chars gives (Clinger's fast
// path). `end` nullptr where from_chars has to decide (exponents, inf/nan, long mantissas, no
// digits).
struct Number {
  const char* end;
  double value;
};
inline Number ParsePlainDecimal(const char* p, char decimal) {
  const bool negative = *p == '-';
  if (negative) ++p;
  Digits d = ScanDigits(p, 0);
  std::ptrdiff_t digits = d.end - p, fraction = 0;
  if (*d.end == '.' || *d.end == decimal) {
    const char* const point = d.end + 1;
    d = ScanDigits(point, d.mantissa);
    fraction = d.end - point;
    digits += fraction;
  }
  // 1..15 digits (one compare, the usual case) cannot reach 2^53; otherwise check the limits.
  if (static_cast<std::uint64_t>(digits - 1) >= 15 &&
      (digits == 0 || digits > 19 || fraction > 22 || d.mantissa > (std::uint64_t{1} << 53)))
    return {nullptr, 0};
  if ((*d.end | 0x20) == 'e') return {nullptr, 0};
  const double v = static_cast<double>(d.mantissa) / kPow10[fraction];
  return {d.end, negative ? -v : v};
}

// Rare forms (exponents, long mantissas, inf/nan): std::from_chars on the field as written; the
// caller's range check refuses inf and nan.
Number ParseWithFromChars(const char* p, const char* end, char sep, char decimal) {
  const char* f_end = static_cast<const char*>(std::memchr(p, sep, static_cast<std::size_t>(end - p)));
  if (!f_end) f_end = end;
  while (f_end > p && (f_end[-1] == ' ' || f_end[-1] == '"')) --f_end;
  std::string token(p, f_end);
  std::replace(token.begin(), token.end(), decimal, '.');
  double value = 0;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (ec != std::errc() || ptr != token.data() + token.size()) return {nullptr, 0};
  return {f_end, value};
}

// Temperatures a camera export can hold: above absolute zero and below what any radiometer
// reads; anything else is a unit mistake or a corrupt value, and 1e308 would overflow the float.
constexpr double kMaxCsvKelvin = 1e4;

// One line's values into dst (room for (end - line) / 2 + 1 of them). Returns how many, or the
// start of the first field that is not a number in *bad; *unphysical says when that field is a
// number outside (0, kMaxCsvKelvin) K. *end must be readable and '\n' or '\r': no scan here
// checks for the end, every one stops at that byte.
std::size_t ParseCsvRow(const char* line, const char* end, char sep, double offset, float* dst, const char** bad,
                        bool* unphysical) {
  const char decimal = sep == ',' ? '.' : ',';  // decimal commas only where ',' does not separate
  std::size_t n = 0;
  const char* p = line;
  // Blanks and quotes around values: both sort at or below '"', digits and signs above it, so
  // one compare skips the skipping loops for the usual unquoted value.
  auto blank_or_quote = [](char c) { return c == ' ' || c == '"'; };
  for (;;) {
    if (static_cast<unsigned char>(*p) <= '"')
      while (blank_or_quote(*p)) ++p;
    if (p == end) return n;  // trailing separator (or a line of quotes only)
    const char* const field = p;
    if (*p == sep) break;
    if (*p == '+') ++p;
    Number v = ParsePlainDecimal(p, decimal);
    if (!v.end) v = ParseWithFromChars(p, end, sep, decimal);
    const char* q = v.end;
    if (!q) {
      *bad = field;
      return n;
    }
    if (static_cast<unsigned char>(*q) <= '"')
      while (blank_or_quote(*q)) ++q;
    if (q != end && *q != sep) {
      *bad = field;
      return n;
    }
    const double kelvin = v.value + offset;
    if (!(kelvin > 0.0 && kelvin < kMaxCsvKelvin)) {
      *bad = field;
      *unphysical = true;
      return n;
    }
    dst[n++] = static_cast<float>(kelvin);
    if (q == end) return n;
    p = q + 1;
  }
  *bad = p;  // an empty field before a separator
  return n;
}

}  // namespace

void ParseCsvMatrix(std::string_view text, const std::string& name, const ReadOptions& options, Frame* frame) {
  ResetFrame(frame, name, PixelKind::kTemperature);
  // Values go to out[0, count): grown a row's worth at a time (no capacity check per value) and
  // cut to `count` at the end, so a reused frame's buffer is neither cleared nor refilled.
  std::vector<float>& out = frame->temperature_K;
  std::size_t count = 0;
  const double offset = options.csv_celsius ? kCelsiusOffsetK : 0.0;
  const char* const text_end = text.data() + text.size();
  const char* line = text.data();
  int line_no = 0;
  std::size_t cols = 0;  // 0 until the first numeric row
  int rows = 0;
  auto where = [&name](int number, const char* start, const char* at) {
    return name + ":" + std::to_string(number) + ":" + std::to_string(at - start + 1);
  };
  while (line <= text_end) {
    const char* nl = static_cast<const char*>(std::memchr(line, '\n', static_cast<std::size_t>(text_end - line)));
    const char* end = nl ? nl : text_end;
    ++line_no;
    const char* next = end + 1;
    if (end > line && end[-1] == '\r') --end;
    const std::string_view l(line, static_cast<std::size_t>(end - line));
    if (l.find_first_not_of(" \t;,") == std::string_view::npos) {
      line = next;
      continue;
    }
    const char sep = l.find(';') != std::string_view::npos ? ';' : l.find('\t') != std::string_view::npos ? '\t' : ',';
    if (out.size() < count + l.size() / 2 + 1) out.resize(count + l.size() / 2 + 1);  // >= 2 characters a value but the last
    const char* bad = nullptr;
    bool unphysical = false;
    std::size_t n = 0;
    if (end < text_end) {
      n = ParseCsvRow(line, end, sep, offset, out.data() + count, &bad, &unphysical);
    } else {  // the last line has no terminator in the buffer: parse a terminated copy
      thread_local std::string last;
      last.assign(l).push_back('\n');
      n = ParseCsvRow(last.data(), last.data() + l.size(), sep, offset, out.data() + count, &bad, &unphysical);
      if (bad) bad = line + (bad - last.data());
    }
    if (unphysical) {  // also before the first row: skipping it as a header would shift the image
      const char* bad_end = bad;
      while (bad_end < end && *bad_end != sep) ++bad_end;
      throw InputError(where(line_no, line, bad) + ": value '" + std::string(bad, bad_end) + "' " +
                       (options.csv_celsius ? "°C" : "K") + " is not a temperature above 0 K and below " +
                       fmt::format("{:g}", kMaxCsvKelvin) + " K");
    }
    if (bad) {
      if (cols == 0) {  // export header line before the matrix
        line = next;
        continue;
      }
      const char* bad_end = bad;
      while (bad_end < end && *bad_end != sep) ++bad_end;
      throw InputError(where(line_no, line, bad) + ": expected a number, got '" + std::string(bad, bad_end) + "'");
    }
    if (n > 0) {  // else only quotes and separators
      if (cols == 0) cols = n;
      if (n != cols)
        throw InputError(where(line_no, line, end) + ": expected " + std::to_string(cols) +
                         " values (as in the first row), got " + std::to_string(n));
      count += n;
      ++rows;
    }
    line = next;
  }
  out.resize(count);
  if (rows == 0) throw InputError(name + ":" + std::to_string(line_no) + ": no numeric matrix found");
  frame->width = static_cast<int>(cols);
  frame->height = rows;
}

Frame ParseCsvMatrix(std::string_view text, const std::string& name, const ReadOptions& options) {
  Frame frame;
  ParseCsvMatrix(text, name, options, &frame);
  return frame;
}

Frame ReadCsvMatrix(const std::filesystem::path& path, const ReadOptions& options) {
  std::vector<std::uint8_t>& bytes = FileBuffer();
  ReadWholeFile(path, &bytes);
  return ParseCsvMatrix(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), path.string(),
                        options);
}

// ---------------------------------------------------------------- SEQ / CSQ

struct MultiFrameFile::Source {
  std::unique_ptr<InputFile> file;  // file source
  std::vector<std::uint8_t> mem;    // or an in-memory buffer
  std::uint64_t size = 0;
  std::string name;
  void Read(std::uint64_t off, std::size_t n, std::uint8_t* dst) const {
    if (off > size || n > size - off)
      Fail(name, off, "truncated: expected " + std::to_string(n) + " bytes, file has " + std::to_string(size));
    if (file) file->Read(off, n, dst);
    else std::memcpy(dst, mem.data() + off, n);
  }
};

MultiFrameFile::MultiFrameFile(MultiFrameFile&&) noexcept = default;
MultiFrameFile& MultiFrameFile::operator=(MultiFrameFile&&) noexcept = default;
MultiFrameFile::~MultiFrameFile() = default;

MultiFrameFile MultiFrameFile::Open(const std::filesystem::path& path) {
  MultiFrameFile f;
  f.name_ = path.string();
  f.source_ = std::make_unique<Source>();
  f.source_->name = f.name_;
  f.source_->file = std::make_unique<InputFile>(path, std::numeric_limits<std::uint64_t>::max(), "recording");
  f.source_->size = f.source_->file->size();
  f.Index();
  return f;
}

MultiFrameFile MultiFrameFile::FromBuffer(std::vector<std::uint8_t> bytes, std::string name) {
  MultiFrameFile f;
  f.name_ = std::move(name);
  f.source_ = std::make_unique<Source>();
  f.source_->name = f.name_;
  f.source_->size = bytes.size();
  f.source_->mem = std::move(bytes);
  f.Index();
  return f;
}

void MultiFrameFile::Index() {
  const std::uint64_t size = source_->size;
  if (size == 0) Fail(name_, 0, "empty file, expected an FFF frame");
  std::vector<std::uint8_t> head;
  bool& ends_with_eoi = ends_with_eoi_;
  if (size >= 2) {
    std::uint8_t tail[2];
    source_->Read(size - 2, 2, tail);
    ends_with_eoi = tail[0] == 0xff && tail[1] == 0xd9;
  }
  // Validates a frame candidate at `p`; on success stores it. Returns false with the reason.
  auto try_frame = [&](std::uint64_t p, std::string* why, std::uint64_t* why_off, detail::FffHeader* h) {
    const std::uint64_t avail = size - p;
    head.resize(static_cast<std::size_t>(std::min<std::uint64_t>(avail, detail::kFffHeaderSize)));
    source_->Read(p, head.size(), head.data());
    ByteView hv(head, name_, p);
    if (head.size() == detail::kFffHeaderSize && std::memcmp(head.data(), "FFF", 4) == 0) {
      // Read the directory as well (bounded by the file), then validate everything.
      ByteView t = hv;
      std::uint32_t dir = t.U32(0x18, "dir"), cnt = t.U32(0x1c, "count");
      if (t.U32(0x14, "version") >= 200 || t.U32(0x14, "version") < 100) {
        t.set_big_endian(true);
        dir = t.U32(0x18, "dir");
        cnt = t.U32(0x1c, "count");
      }
      const std::uint64_t need = std::uint64_t{dir} + std::uint64_t{std::min<std::uint32_t>(cnt, 4096)} * 32;
      if (need > detail::kFffHeaderSize && need <= avail) {
        head.resize(static_cast<std::size_t>(need));
        source_->Read(p, head.size(), head.data());
      }
    }
    return detail::TryParseFffHeader(ByteView(head, name_, p), h, why, why_off, avail, ends_with_eoi);
  };
  std::uint64_t p = 0;
  std::string why;
  std::uint64_t why_off = 0;
  detail::FffHeader h;
  std::vector<std::uint8_t> scan;
  while (p < size) {
    if (try_frame(p, &why, &why_off, &h)) {
      if (offsets_.empty()) format_ = (h.origin.rfind("RTP", 0) == 0 || h.version == 101) ? FileFormat::kCsq : FileFormat::kSeq;
      offsets_.push_back(p);
      extents_.push_back(h.extent);
      p += h.extent;
      continue;
    }
    // A frame must start here if the magic is here (first frame, or right after the previous
    // frame's last record): its failure is the file's failure (truncated or corrupt frame).
    const bool magic_here = head.size() >= 4 && std::memcmp(head.data(), "FFF", 4) == 0;
    if (offsets_.empty() || magic_here) Fail(name_, why_off, why + " (frame " + std::to_string(offsets_.size()) + ")");
    // Otherwise look for the next valid frame header (padding between frames); a spurious
    // "FFF\0" inside pixel data fails validation and is skipped.
    std::uint64_t q = p;
    bool found = false;
    bool nonzero = false;
    const std::size_t kChunk = 1 << 16;
    while (q < size && !found) {
      scan.resize(static_cast<std::size_t>(std::min<std::uint64_t>(kChunk + 3, size - q)));
      source_->Read(q, scan.size(), scan.data());
      for (std::size_t i = 0; i + 4 <= scan.size() && i < kChunk; ++i) {
        if (scan[i] != 0) nonzero = true;
        if (scan[i] == 'F' && std::memcmp(scan.data() + i, "FFF", 4) == 0) {
          std::string w2;
          std::uint64_t o2 = 0;
          detail::FffHeader h2;
          if (try_frame(q + i, &w2, &o2, &h2)) {
            p = q + i;
            found = true;
            break;
          }
        }
      }
      for (std::size_t i = std::min(scan.size(), kChunk); i < scan.size(); ++i) nonzero |= scan[i] != 0;
      if (!found) q += kChunk;
    }
    if (!found) {
      if (nonzero) Fail(name_, p, "expected another FFF frame header: " + std::to_string(size - p) +
                                      " bytes after the last frame are not a frame (truncated or corrupt?)");
      break;  // zero padding at the end
    }
  }
}

void MultiFrameFile::Read(std::size_t i, Frame* frame, bool pixels) const {
  if (i >= offsets_.size()) throw std::out_of_range(name_ + ": frame index " + std::to_string(i) + " out of range");
  thread_local std::vector<std::uint8_t> buffer;
  buffer.resize(static_cast<std::size_t>(extents_[i]));
  source_->Read(offsets_[i], buffer.size(), buffer.data());
  detail::DecodeFffFrame(ByteView(buffer, name_, offsets_[i]), frame, pixels,
                         ends_with_eoi_ && i + 1 == offsets_.size());
  frame->source.assign(name_).append("#").append(std::to_string(i));  // reuses the string's capacity
}

// ---------------------------------------------------------------- Recording

TimeSource ParseTimeSource(const std::string& s) {
  if (s == "auto") return TimeSource::kAuto;
  if (s == "metadata") return TimeSource::kMetadata;
  if (s == "filename") return TimeSource::kFileName;
  if (s == "framerate") return TimeSource::kFrameRate;
  throw UsageError("unknown time source '" + s + "' (expected auto, metadata, filename or framerate)");
}

namespace {

bool Supported(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e == ".jpg" || e == ".jpeg" || e == ".seq" || e == ".csq" || e == ".tif" || e == ".tiff" || e == ".png" ||
         e == ".csv";
}

std::optional<double> NumberInName(const std::filesystem::path& p) {
  static const std::regex kNumber(R"((\d+(?:\.\d+)?))");
  const std::string stem = p.stem().string();
  std::optional<double> last;
  for (auto it = std::sregex_iterator(stem.begin(), stem.end(), kNumber); it != std::sregex_iterator(); ++it)
    last = std::stod((*it)[1].str());
  return last;
}

}  // namespace

FileFormat Recording::format(std::size_t i) const { return formats_.at(items_.at(i).file); }
const std::filesystem::path& Recording::file(std::size_t i) const { return files_.at(items_.at(i).file); }

Recording Recording::Open(const std::vector<std::filesystem::path>& inputs, const SequenceOptions& options) {
  Recording r;
  r.options_ = options;
  if (inputs.empty()) throw UsageError("no input files given");
  for (const auto& in : inputs) {
    std::error_code ec;
    if (std::filesystem::is_directory(in, ec)) {
      std::vector<std::filesystem::path> found;
      for (const auto& e : std::filesystem::directory_iterator(in))
        if (e.is_regular_file() && Supported(e.path())) found.push_back(e.path());
      std::sort(found.begin(), found.end());
      if (found.empty()) throw InputError(in.string() + ": folder holds no supported thermal files");
      r.files_.insert(r.files_.end(), found.begin(), found.end());
    } else if (std::filesystem::exists(in, ec)) {
      r.files_.push_back(in);
    } else {
      throw InputError(in.string() + ": no such file or folder");
    }
  }
  std::vector<std::optional<double>> stamps;
  const bool want_meta = options.time_source == TimeSource::kAuto || options.time_source == TimeSource::kMetadata;
  Frame meta;
  for (std::size_t f = 0; f < r.files_.size(); ++f) {
    const FileFormat fmt = DetectFormat(r.files_[f]);
    r.formats_.push_back(fmt);
    if (fmt == FileFormat::kSeq || fmt == FileFormat::kCsq) {
      auto m = std::make_shared<MultiFrameFile>(MultiFrameFile::Open(r.files_[f]));
      for (std::size_t k = 0; k < m->size(); ++k) {
        r.items_.push_back({f, k});
        if (want_meta) {
          m->Read(k, &meta, false);
          stamps.push_back(meta.unix_time_s);
        } else {
          stamps.push_back(std::nullopt);
        }
      }
      r.multi_.push_back(std::move(m));
      continue;
    }
    r.multi_.push_back(nullptr);
    r.items_.push_back({f, 0});
    std::optional<double> stamp;
    if (want_meta && fmt != FileFormat::kCsv) {
      std::vector<std::uint8_t>& bytes = FileBuffer();
      ReadWholeFile(r.files_[f], &bytes);
      if (fmt == FileFormat::kFlirJpeg) DecodeFlirJpeg(bytes, r.files_[f].string(), &meta, false);
      else DecodeTLinearImage(bytes, r.files_[f].string(), options.read, &meta, false);
      stamp = meta.unix_time_s;
    }
    stamps.push_back(stamp);
  }
  const std::size_t n = r.items_.size();
  auto all_stamped = [&] { return std::all_of(stamps.begin(), stamps.end(), [](const auto& s) { return s.has_value(); }); };
  auto names_ok = [&] {
    for (std::size_t i = 0; i < n; ++i)
      if (r.multi_[r.items_[i].file] || !NumberInName(r.files_[r.items_[i].file])) return false;
    return true;
  };
  TimeSource src = options.time_source;
  if (src == TimeSource::kAuto) {
    if (all_stamped()) src = TimeSource::kMetadata;
    else if (names_ok()) src = TimeSource::kFileName;
    else if (options.frame_rate_hz > 0) src = TimeSource::kFrameRate;
    else
      throw UsageError("cannot determine frame times: some frames carry no time stamp, some file names no number, "
                       "and no frame rate was given (--frame-rate)");
  }
  r.time_source_ = src;
  r.times_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    switch (src) {
      case TimeSource::kMetadata:
        if (!stamps[i])
          throw UsageError(r.files_[r.items_[i].file].string() + ": frame " + std::to_string(r.items_[i].frame) +
                           " has no time stamp (use --time-source filename or framerate)");
        r.times_[i] = *stamps[i] - *stamps[0];
        break;
      case TimeSource::kFileName: {
        if (r.multi_[r.items_[i].file])
          throw UsageError(r.files_[r.items_[i].file].string() + ": file-name times need single-frame files");
        auto t = NumberInName(r.files_[r.items_[i].file]);
        if (!t) throw UsageError(r.files_[r.items_[i].file].string() + ": no number in the file name to take a time from");
        r.times_[i] = *t * options.file_name_time_unit_s;
        break;
      }
      case TimeSource::kFrameRate:
        if (!(options.frame_rate_hz > 0)) throw UsageError("time source 'framerate' needs --frame-rate > 0");
        r.times_[i] = static_cast<double>(i) / options.frame_rate_hz;
        break;
      case TimeSource::kAuto: break;
    }
  }
  return r;
}

void Recording::Read(std::size_t i, Frame* frame) const {
  const Item& it = items_.at(i);
  const auto& path = files_[it.file];
  if (multi_[it.file]) {
    multi_[it.file]->Read(it.frame, frame);
  } else {
    std::vector<std::uint8_t>& bytes = FileBuffer();
    ReadWholeFile(path, &bytes);
    switch (formats_[it.file]) {
      case FileFormat::kFlirJpeg: DecodeFlirJpeg(bytes, path.string(), frame); break;
      case FileFormat::kCsv:
        ParseCsvMatrix(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), path.string(),
                       options_.read, frame);
        break;
      default: DecodeTLinearImage(bytes, path.string(), options_.read, frame); break;  // TIFF, PNG
    }
  }
  frame->time_s = times_[i];
}

}  // namespace drumlab::thermography
