// Readers: FLIR radiometric JPEG, SEQ, CSQ, temperature-linear 16-bit TIFF/PNG, CSV matrix
// exports, Thermimage raw exports, and a folder or list of such files as one recording (the
// formats: drumlab/thermography/formats.h and the format table, src/formats/). Every reader throws
// InputError naming the file, the byte offset (or line) and what was expected on a truncated or
// corrupt file.
#ifndef DRUMLAB_THERMOGRAPHY_READERS_H_
#define DRUMLAB_THERMOGRAPHY_READERS_H_

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "drumlab/thermography/formats.h"
#include "drumlab/thermography/frame.h"

namespace drumlab::thermography {

namespace detail {
class FrameSource;
}

struct ReadOptions {
  // TIFF/PNG without drumlab metadata: kelvin per count (A700 TemperatureLinear10mK = 0.01,
  // TemperatureLinear100mK = 0.1, Duo Pro R 0.04).
  double tlinear_kelvin_per_count = 0.01;
  bool csv_celsius = true;  // CSV values in degrees Celsius (FLIR exports) or kelvin
};

// Single-frame readers. The Decode* forms parse a buffer (fuzz targets, tests); `name` is used in
// error messages. `pixels` = false parses the metadata only (time stamps of a folder).
Frame ReadFlirJpeg(const std::filesystem::path& path);
Frame DecodeFlirJpeg(std::span<const std::uint8_t> bytes, const std::string& name, bool pixels = true);
Frame ReadTLinearImage(const std::filesystem::path& path, const ReadOptions& options = {});
Frame DecodeTLinearImage(std::span<const std::uint8_t> bytes, const std::string& name,
                         const ReadOptions& options = {}, bool pixels = true);
Frame ReadCsvMatrix(const std::filesystem::path& path, const ReadOptions& options = {});
// Comma, semicolon or tab separated; decimal commas accepted with ';' or tab separators. Leading
// lines that are not all numbers (export headers) are skipped; after the first numeric row every
// row must have the same number of values.
Frame ParseCsvMatrix(std::string_view text, const std::string& name, const ReadOptions& options = {});
// The same into an existing frame, reusing its buffers (the import loop: no allocation per frame).
void DecodeFlirJpeg(std::span<const std::uint8_t> bytes, const std::string& name, Frame* frame, bool pixels = true);
void DecodeTLinearImage(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                        Frame* frame, bool pixels = true);
void ParseCsvMatrix(std::string_view text, const std::string& name, const ReadOptions& options, Frame* frame);

// SEQ or CSQ: concatenated FFF frames, indexed on open (every frame header and directory
// validated; a spurious "FFF\0" inside pixel data is rejected), pixels read on demand.
class MultiFrameFile {
 public:
  static MultiFrameFile Open(const std::filesystem::path& path);
  static MultiFrameFile FromBuffer(std::vector<std::uint8_t> bytes, std::string name);
  MultiFrameFile(MultiFrameFile&&) noexcept;
  MultiFrameFile& operator=(MultiFrameFile&&) noexcept;
  ~MultiFrameFile();

  std::size_t size() const { return offsets_.size(); }
  std::string_view format() const { return format_; }  // "seq" or "csq", from the first frame
  const std::vector<std::uint64_t>& offsets() const { return offsets_; }
  // Reads frame i into `frame` (buffers reused). `pixels` = false: metadata only. Thread-safe
  // (positional reads, per-thread buffers).
  void Read(std::size_t i, Frame* frame, bool pixels = true) const;
  Frame Read(std::size_t i) const {
    Frame f;
    Read(i, &f);
    return f;
  }

 private:
  struct Source;
  MultiFrameFile() = default;
  void Index();
  std::unique_ptr<Source> source_;
  std::string name_;
  const char* format_ = "seq";
  std::vector<std::uint64_t> offsets_;
  std::vector<std::uint64_t> extents_;
  bool ends_with_eoi_ = false;
};

// How frame times are found for a recording.
enum class TimeSource {
  kAuto,       // metadata if every frame has a time stamp, else file names, else the frame rate,
               // else the files' stated frame interval
  kMetadata,   // camera time stamps, relative to the first frame
  kFileName,   // the last number in each file name, times file_name_time_unit_s
  kFrameRate,  // frame index / frame_rate_hz
  kFileInterval,  // the frame interval each file states (Thermimage raw exports: _I<seconds>)
};
// "auto" | "metadata" | "filename" | "framerate" | "interval"
TimeSource ParseTimeSource(const std::string& name);

struct SequenceOptions {
  TimeSource time_source = TimeSource::kAuto;
  double frame_rate_hz = 0.0;
  double file_name_time_unit_s = 1.0;
  ReadOptions read;
};

// One recording: any mix of the supported files in order (a folder expands to its files with a
// known extension, sorted by name). Frames are read on demand; times are known after Open.
class Recording {
 public:
  static Recording Open(const std::vector<std::filesystem::path>& inputs, const SequenceOptions& options = {});
  std::size_t size() const { return items_.size(); }
  double time_s(std::size_t i) const { return times_.at(i); }
  const std::vector<double>& times_s() const { return times_; }
  std::string_view format(std::size_t i) const;  // DetectFormat's name of frame i's file
  const std::filesystem::path& file(std::size_t i) const;
  TimeSource time_source() const { return time_source_; }
  // Reads frame i (time_s filled in). Thread-safe.
  void Read(std::size_t i, Frame* frame) const;

 private:
  struct Item {
    std::size_t file = 0;  // index into files_
    std::size_t frame = 0; // frame inside a multi-frame file
  };
  std::vector<std::filesystem::path> files_;
  std::vector<std::string_view> formats_;                         // per file, the format table's name
  std::vector<std::shared_ptr<const detail::FrameSource>> sources_;  // per file
  std::vector<Item> items_;
  std::vector<double> times_;
  SequenceOptions options_;
  TimeSource time_source_ = TimeSource::kAuto;
};

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_READERS_H_
