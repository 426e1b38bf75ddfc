// The camera-format table: one row per format a recording may hold. Detection, dispatch, the
// folder scan's extension list, the CLI help, the synthetic writers and the fuzz targets all read
// it; nothing else names a format.
//
// Adding a format: one file formats/<fuzz_target>.cpp defining its row (a function returning a
// FormatSpec), one row in format_table.cpp, and its name in thermography/formats.cmake (the
// source list and the fuzz targets; FormatTable.MatchesCMakeList checks the two agree).
#ifndef DRUMLAB_THERMOGRAPHY_SRC_FORMATS_FORMAT_TABLE_H_
#define DRUMLAB_THERMOGRAPHY_SRC_FORMATS_FORMAT_TABLE_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/synth.h"
#include "frame_source.h"

namespace drumlab::thermography::detail {

// How many leading bytes detection reads from a file (magic bytes, text check).
inline constexpr std::size_t kDetectBytes = 64;

// Synthetic writer: receives the rendered frames of a recording one by one.
class SynthSink {
 public:
  virtual ~SynthSink() = default;
  virtual void Add(const Frame& radiometric, std::size_t index) = 0;
  // Completes the files (atomic rename of multi-frame files) and lists them in frame order.
  virtual void Finish(RecordingFiles* files) = 0;
};

struct SynthWriterSpec {
  std::string_view name;  // `synth frames --format`, SynthFormat: "seq", "flir-jpeg-png"
  std::unique_ptr<SynthSink> (*open)(const SceneOptions& scene, const std::filesystem::path& dir);
};

struct FormatSpec {
  std::string_view name;         // DetectFormat, Recording::format, summary.json "formats"
  std::string_view description;  // CLI help
  std::vector<std::string_view> extensions;  // lower case with the dot; a folder holds these files
  // Whether a file is of this format, from its first kDetectBytes bytes (fewer for a short file)
  // and its path. Rows are tried in table order: magic bytes first, name and text checks last.
  bool (*matches)(std::span<const std::uint8_t> head, const std::filesystem::path& path);
  // Opens a file; frames are read on demand.
  std::unique_ptr<FrameSource> (*open)(const std::filesystem::path& path, const ReadOptions& options);
  // libFuzzer body: decode `data` as this format and hand every frame to `use`; InputError is the
  // expected failure. Target fuzz_thermography_<fuzz_target>, source formats/<fuzz_target>.cpp.
  std::string_view fuzz_target;
  void (*fuzz)(std::span<const std::uint8_t> data, const std::function<void(const Frame&)>& use);
  std::vector<SynthWriterSpec> synth;  // synthetic round trip (may be several encodings)
};

const std::vector<FormatSpec>& FormatTable();
const FormatSpec* FindFormat(std::string_view name);
const FormatSpec* FindFuzzTarget(std::string_view fuzz_target);
// The row whose matcher accepts the file; InputError naming the file, its first bytes and its
// extension when none does.
const FormatSpec& DetectFormatSpec(const std::filesystem::path& path);
// Whether a folder's file is one to read (its extension is in the table).
bool HasKnownExtension(const std::filesystem::path& path);

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_FORMATS_FORMAT_TABLE_H_
