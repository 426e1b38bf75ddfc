// CSV matrix exports (ThermaCAM ',' with 0.1 °C, R&D Max ';' with 0.001 °C, decimal commas;
// notes §3.3): one image row per line, temperatures in °C (or kelvin).
#include <cstring>
#include <string>

#include <fmt/format.h>

#include "csv_numbers.h"
#include "drumlab/core/errors.h"
#include "drumlab/thermography/convert.h"
#include "drumlab/thermography/radiometry.h"
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/writers.h"
#include "formats/format_table.h"
#include "single_frame_file.h"
#include "synth_files.h"

namespace drumlab::thermography {

void ParseCsvMatrix(std::string_view text, const std::string& name, const ReadOptions& options, Frame* frame) {
  detail::ResetFrame(frame, name, PixelKind::kTemperature);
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
      n = detail::ParseCsvRow(line, end, sep, offset, out.data() + count, &bad, &unphysical);
    } else {  // the last line has no terminator in the buffer: parse a terminated copy
      thread_local std::string last;
      last.assign(l).push_back('\n');
      n = detail::ParseCsvRow(last.data(), last.data() + l.size(), sep, offset, out.data() + count, &bad, &unphysical);
      if (bad) bad = line + (bad - last.data());
    }
    if (unphysical) {  // also before the first row: skipping it as a header would shift the image
      const char* bad_end = bad;
      while (bad_end < end && *bad_end != sep) ++bad_end;
      throw InputError(where(line_no, line, bad) + ": value '" + std::string(bad, bad_end) + "' " +
                       (options.csv_celsius ? "°C" : "K") + " is not a temperature above 0 K and below " +
                       fmt::format("{:g}", detail::kMaxCsvKelvin) + " K");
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
  std::vector<std::uint8_t>& bytes = detail::FileBuffer();
  detail::ReadWholeFile(path, &bytes);
  return ParseCsvMatrix(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), path.string(),
                        options);
}

namespace detail {
namespace {

void Decode(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options, Frame* frame,
            bool) {
  ParseCsvMatrix(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), name, options, frame);
}

// Text: no NUL and no control character but tab, line feed, vertical tab, form feed, return.
bool LooksLikeText(std::span<const std::uint8_t> head) {
  for (const std::uint8_t c : head)
    if (c == 0 || c < 0x09 || (c > 0x0d && c < 0x20)) return false;
  return true;
}

}  // namespace

FormatSpec CsvFormat() {
  return {
      .name = "csv",
      .description = "CSV temperature matrix",
      .extensions = {".csv"},
      .matches = [](std::span<const std::uint8_t> head, const std::filesystem::path&) { return LooksLikeText(head); },
      .open = [](const std::filesystem::path& path, const ReadOptions& options) {
        return OpenSingleFrameFile(path, options, Decode, /*has_time_stamp=*/false);
      },
      .fuzz_target = "csv",
      .fuzz = [](std::span<const std::uint8_t> data, const std::function<void(const Frame&)>& use) {
        use(ParseCsvMatrix(std::string_view(reinterpret_cast<const char*>(data.data()), data.size()), "fuzz.csv"));
      },
      .synth = {{"csv",
                 [](const SceneOptions& s, const std::filesystem::path& dir) {
                   const CsvWriteOptions csv = s.csv;
                   return PerFrameSink(dir, "csv", [csv](const std::filesystem::path& p, const Frame& f) {
                     const ObjectTemperatureModel m(f.camera->planck, f.camera->atmosphere, f.camera->object,
                                                    ObjectModel::kFlir);
                     const CountsToKelvinTable table(m);
                     std::vector<float> k(f.pixels());
                     table.Apply(f.counts, k);
                     WriteCsvMatrix(p, f.width, f.height, k, csv);
                   });
                 }}},
  };
}

}  // namespace detail
}  // namespace drumlab::thermography
