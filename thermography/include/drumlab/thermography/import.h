// Import of a recording: frames -> kelvin -> ROI statistics (and the bed, its flow observables) per frame; sampling at
// given times (the paper: every 5 minutes); repeats of one condition -> ExperimentCurve.
#ifndef DRUMLAB_THERMOGRAPHY_IMPORT_H_
#define DRUMLAB_THERMOGRAPHY_IMPORT_H_

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drumlab/core/curves.h"
#include "drumlab/thermography/convert.h"
#include "drumlab/thermography/flow.h"
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/roi.h"

namespace drumlab::thermography {

struct ImportOptions {
  std::vector<Roi> rois;  // at least one; rois[0] gives the curves
  ConversionOptions conversion;
  SequenceOptions sequence;
  std::optional<DrumCircle> drum;  // enables the bed analysis per frame
  BedOptions bed;
  bool roi_within_bed = false;  // ROI statistics over ROI AND bed mask (needs `drum`)
  int threads = 1;  // frames decoded in parallel (OpenMP); 0 = all cores. Results do not depend on it.
  // Indices of the frames to import, ascending; empty = every frame. Sampling a long recording at a
  // few times (the paper: one reading every 5 minutes of a 30 Hz recording) decodes only those.
  std::vector<std::size_t> frames;
  std::string Validate() const;  // empty when usable
};

struct FrameResult {
  std::size_t frame = 0;
  double time_s = 0.0;
  std::vector<RoiStats> rois;  // one per ImportOptions::rois
  bool bed_found = false;
  std::string bed_reason;  // why not found
  double bed_angle_deg = 0.0;
  double bed_fill_fraction = 0.0;
  std::int64_t bed_pixels = 0;
  BedFlowObservables bed_flow;  // the flow observables (flow.h), NaN where the bed was not found
};

struct ImportSummary {
  std::size_t frames = 0;
  std::vector<std::string> files;
  std::vector<std::string> formats;  // per file
  TimeSource time_source = TimeSource::kAuto;
  std::optional<CameraInfo> camera;               // first frame's metadata
  std::optional<ObjectParameters> effective;      // parameters used (camera's + overrides)
  std::string pixel_kind;
  double elapsed_s = 0.0;
  double frames_per_s = 0.0;
  nlohmann::json ToJson(const ImportOptions& options) const;
};

std::vector<FrameResult> ImportRecording(const Recording& recording, const ImportOptions& options,
                                         ImportSummary* summary = nullptr);
// Convenience: opens `inputs` with options.sequence.
std::vector<FrameResult> ImportFiles(const std::vector<std::filesystem::path>& inputs, const ImportOptions& options,
                                     ImportSummary* summary = nullptr);

// 0, every_s, 2 every_s, ... up to end_s (inclusive, with a 1e-9 relative slack). UsageError for an
// interval that is not finite and > 0, or for more than kMaxSamplingTimes times (checked first).
inline constexpr std::size_t kMaxSamplingTimes = 1'000'000;
std::vector<double> EveryTimes(double every_s, double end_s);
// For each requested time the index of the nearest of `frame_times_s`, if within `tolerance_s`
// (UsageError otherwise: the recording does not cover that time).
std::vector<std::size_t> NearestFrames(const std::vector<double>& frame_times_s, const std::vector<double>& times_s,
                                       double tolerance_s);
// The imported frames nearest to each requested time (NearestFrames). The result's time_s is the
// requested time; `frame` tells which frame was used.
std::vector<FrameResult> SampleAtTimes(const std::vector<FrameResult>& frames, const std::vector<double>& times_s,
                                       double tolerance_s);
// Imports only the frames SampleAtTimes picks, and samples them: the same result as importing every
// frame and sampling, at the cost of len(times_s) frames.
std::vector<FrameResult> ImportAtTimes(const Recording& recording, const ImportOptions& options,
                                       const std::vector<double>& times_s, double tolerance_s);

// Repeats of one condition (each sampled at the same times) -> temperature rise over each
// repeat's first sample, mean, std with `ddof` (1: sample std) and n (ExperimentCurve).
ExperimentCurve BuildCurve(const std::vector<std::vector<FrameResult>>& sampled_repeats, const std::string& condition,
                           double rpm, int particles, std::size_t roi_index = 0, int ddof = 1);

// The unit of the temperatures in roi.csv: kelvin (drumlab's own), or degrees Celsius as FLIR
// tools show them. A std is the same in both.
enum class CsvTemperatureUnit { kKelvin, kCelsius };
CsvTemperatureUnit ParseCsvTemperatureUnit(const std::string& text);  // "K" or "C"; UsageError otherwise

// roi.csv: `frame,time_s,mean_K,std_K,median_K,pixels,min_K,max_K` for ROI `roi_index` (`_C`
// columns in °C with kCelsius).
void WriteRoiCsv(const std::filesystem::path& path, const std::vector<FrameResult>& frames, std::size_t roi_index = 0,
                 CsvTemperatureUnit unit = CsvTemperatureUnit::kKelvin);
// bed.csv: `frame,time_s,found,angle_deg,fill_fraction,pixels`.
void WriteBedCsv(const std::filesystem::path& path, const std::vector<FrameResult>& frames);
// flow.csv: `frame,time_s,found,dynamic_angle_deg,centre_of_mass_angle_deg,surface_curvature_deg,
// area_in_flight,reason` (BedFlowFields() order; NaN and the reason where the bed was not found).
void WriteFlowCsv(const std::filesystem::path& path, const std::vector<FrameResult>& frames);
// The frames' flow summary (flow.h) and flow.json, its ToJson() with the frames' time span.
FlowSummary SummariseFlow(const std::vector<FrameResult>& frames, RotationSense rotation);
void WriteFlowJson(const std::filesystem::path& path, const std::vector<FrameResult>& frames, RotationSense rotation);
// roi.h5: /frames/{frame,time_s}, /roi_<k>/{mean_K,std_K,median_K,min_K,max_K,pixels} (+ attributes), /bed/...
void WriteImportHdf5(const std::filesystem::path& path, const std::vector<FrameResult>& frames,
                     const ImportOptions& options, const ImportSummary& summary);

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_IMPORT_H_
