// A recording: any mix of camera files in order, each opened through the format table, with the
// time source that gives its frames their times.
#include <algorithm>
#include <optional>
#include <regex>

#include "drumlab/core/errors.h"
#include "drumlab/thermography/readers.h"
#include "formats/format_table.h"
#include "frame_source.h"

namespace drumlab::thermography {

TimeSource ParseTimeSource(const std::string& s) {
  if (s == "auto") return TimeSource::kAuto;
  if (s == "metadata") return TimeSource::kMetadata;
  if (s == "filename") return TimeSource::kFileName;
  if (s == "framerate") return TimeSource::kFrameRate;
  if (s == "interval") return TimeSource::kFileInterval;
  throw UsageError("unknown time source '" + s + "' (expected auto, metadata, filename, framerate or interval)");
}

namespace {

std::optional<double> NumberInName(const std::filesystem::path& p) {
  static const std::regex kNumber(R"((\d+(?:\.\d+)?))");
  const std::string stem = p.stem().string();
  std::optional<double> last;
  for (auto it = std::sregex_iterator(stem.begin(), stem.end(), kNumber); it != std::sregex_iterator(); ++it)
    last = std::stod((*it)[1].str());
  return last;
}

}  // namespace

std::string_view Recording::format(std::size_t i) const { return formats_.at(items_.at(i).file); }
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
        if (e.is_regular_file() && detail::HasKnownExtension(e.path())) found.push_back(e.path());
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
    const detail::FormatSpec& format = detail::DetectFormatSpec(r.files_[f]);
    r.formats_.push_back(format.name);
    std::shared_ptr<const detail::FrameSource> source = format.open(r.files_[f], options.read);
    for (std::size_t k = 0; k < source->size(); ++k) {
      r.items_.push_back({f, k});
      if (want_meta) {
        source->Read(k, &meta, false);
        stamps.push_back(meta.unix_time_s);
      } else {
        stamps.push_back(std::nullopt);
      }
    }
    r.sources_.push_back(std::move(source));
  }
  const std::size_t n = r.items_.size();
  auto all_stamped = [&] { return std::all_of(stamps.begin(), stamps.end(), [](const auto& s) { return s.has_value(); }); };
  auto names_ok = [&] {
    for (std::size_t i = 0; i < n; ++i)
      if (!r.sources_[r.items_[i].file]->single_frame() || !NumberInName(r.files_[r.items_[i].file])) return false;
    return true;
  };
  // Every frame but the first follows one of a file that states its frame interval (a lone
  // one-frame export needs none).
  auto intervals_ok = [&] {
    for (std::size_t i = 1; i < n; ++i)
      if (!r.sources_[r.items_[i - 1].file]->frame_interval_s()) return false;
    return true;
  };
  TimeSource src = options.time_source;
  if (src == TimeSource::kAuto) {
    if (all_stamped()) src = TimeSource::kMetadata;
    else if (names_ok()) src = TimeSource::kFileName;
    else if (options.frame_rate_hz > 0) src = TimeSource::kFrameRate;
    else if (intervals_ok()) src = TimeSource::kFileInterval;
    else
      throw UsageError("cannot determine frame times: some frames carry no time stamp, some file names no number, "
                       "some files state no frame interval, and no frame rate was given (--frame-rate)");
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
        if (!r.sources_[r.items_[i].file]->single_frame())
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
      case TimeSource::kFileInterval: {
        if (i == 0) {
          r.times_[i] = 0.0;
          break;
        }
        const auto& previous = r.files_[r.items_[i - 1].file];
        const auto dt = r.sources_[r.items_[i - 1].file]->frame_interval_s();
        if (!dt) throw UsageError(previous.string() + ": time source 'interval' needs files that state a frame interval");
        r.times_[i] = r.times_[i - 1] + *dt;
        break;
      }
      case TimeSource::kAuto: break;
    }
  }
  return r;
}

void Recording::Read(std::size_t i, Frame* frame) const {
  const Item& it = items_.at(i);
  sources_[it.file]->Read(it.frame, frame);
  frame->time_s = times_[i];
}

}  // namespace drumlab::thermography
