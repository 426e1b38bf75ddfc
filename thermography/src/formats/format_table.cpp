#include "formats/format_table.h"

#include <algorithm>
#include <cctype>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/thermography/formats.h"

namespace drumlab::thermography {
namespace detail {

// One function per format file (formats/<fuzz_target>.cpp).
FormatSpec FlirJpegFormat();
FormatSpec SeqFormat();
FormatSpec CsqFormat();
FormatSpec TLinearTiffFormat();
FormatSpec TLinearPngFormat();
FormatSpec ThermimageRawFormat();
FormatSpec CsvFormat();

const std::vector<FormatSpec>& FormatTable() {
  // Detection order: the magic-byte formats (disjoint), then the raw export's extension, then
  // CSV's text check. Also the order of help texts and AllSynthFormats().
  static const std::vector<FormatSpec> table = {
      FlirJpegFormat(),    SeqFormat(),           CsqFormat(), TLinearTiffFormat(), TLinearPngFormat(),
      ThermimageRawFormat(), CsvFormat(),
  };
  return table;
}

const FormatSpec* FindFormat(std::string_view name) {
  for (const FormatSpec& f : FormatTable())
    if (f.name == name) return &f;
  return nullptr;
}

const FormatSpec* FindFuzzTarget(std::string_view fuzz_target) {
  for (const FormatSpec& f : FormatTable())
    if (f.fuzz_target == fuzz_target) return &f;
  return nullptr;
}

namespace {

std::string LowerExtension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

}  // namespace

const FormatSpec& DetectFormatSpec(const std::filesystem::path& path) {
  // Multi-frame recordings may be of any size: they are read frame by frame.
  const InputFile file(path, std::numeric_limits<std::uint64_t>::max(), "camera file");
  std::uint8_t head[kDetectBytes] = {};
  const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(file.size(), sizeof head));
  file.Read(0, n, head);
  if (n == 0) throw InputError(path.string() + ": offset 0: empty file, expected a thermal image");
  const std::span<const std::uint8_t> b(head, n);
  for (const FormatSpec& f : FormatTable())
    if (f.matches(b, path)) return f;
  std::string bytes;
  for (std::size_t i = 0; i < std::min<std::size_t>(n, 8); ++i) bytes += fmt::format("{}{:02X}", i ? " " : "", head[i]);
  const std::string ext = LowerExtension(path);
  throw InputError(fmt::format("{}: offset 0: unknown format: first bytes {}, extension '{}', recognised by no "
                               "format; expected {}",
                               path.string(), bytes, ext, SupportedFormatsHelp()));
}

bool HasKnownExtension(const std::filesystem::path& path) {
  const std::string e = LowerExtension(path);
  for (const FormatSpec& f : FormatTable())
    if (std::find(f.extensions.begin(), f.extensions.end(), e) != f.extensions.end()) return true;
  return false;
}

}  // namespace detail

std::string DetectFormat(const std::filesystem::path& path) { return std::string(detail::DetectFormatSpec(path).name); }

std::vector<std::string> FormatNames() {
  std::vector<std::string> names;
  for (const auto& f : detail::FormatTable()) names.emplace_back(f.name);
  return names;
}

std::string SupportedFormatsHelp() {
  std::string s;
  const auto& table = detail::FormatTable();
  for (std::size_t i = 0; i < table.size(); ++i) {
    const auto& f = table[i];
    if (i) s += i + 1 == table.size() ? " or " : ", ";
    s += fmt::format("{} ({})", f.description, fmt::join(f.extensions, " "));
  }
  return s;
}

std::vector<std::string> SynthFormatNames() {
  std::vector<std::string> names;
  for (const auto& f : detail::FormatTable())
    for (const auto& w : f.synth) names.emplace_back(w.name);
  return names;
}

}  // namespace drumlab::thermography
