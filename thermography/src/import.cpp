#include "drumlab/thermography/import.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <functional>
#include <numeric>

#include <omp.h>
#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/text.h"
#include "drumlab/h5/h5.h"
#include "drumlab/thermography/radiometry.h"
#include "metadata.h"

namespace drumlab::thermography {

std::string ImportOptions::Validate() const {
  if (rois.empty()) return "at least one ROI is needed (--roi X,Y,W,H)";
  if (roi_within_bed && !drum) return "ROI within the bed needs the drum circle (--drum CX,CY,R)";
  if (drum && !(drum->radius_px > 0)) return "drum radius must be > 0 px";
  if (std::adjacent_find(frames.begin(), frames.end(), std::greater_equal<>()) != frames.end())
    return "frames to import must be ascending and unique";
  if (!(sequence.frame_rate_hz >= 0 && std::isfinite(sequence.frame_rate_hz)))
    return fmt::format("frame rate must be a finite number of Hz >= 0, got {}", sequence.frame_rate_hz);
  if (!(sequence.file_name_time_unit_s > 0 && std::isfinite(sequence.file_name_time_unit_s)))
    return fmt::format("file-name time unit must be a finite number of seconds > 0, got {}",
                       sequence.file_name_time_unit_s);
  if (!(sequence.read.tlinear_kelvin_per_count > 0 && sequence.read.tlinear_kelvin_per_count < 10))
    return fmt::format("TLinear resolution must be in (0, 10) K per count, got {}",
                       sequence.read.tlinear_kelvin_per_count);
  if (auto why = conversion.overrides.Validate(); !why.empty()) return "object parameters: " + why;
  if (threads < 0) return fmt::format("threads must be >= 0 (0 = all cores), got {}", threads);
  return {};
}

nlohmann::json ImportSummary::ToJson(const ImportOptions& options) const {
  nlohmann::json j;
  j["frames"] = frames;
  j["files"] = files;
  j["formats"] = formats;
  j["pixel_kind"] = pixel_kind;
  const char* ts[] = {"auto", "metadata", "filename", "framerate"};
  j["time_source"] = ts[static_cast<int>(time_source)];
  j["object_model"] = ToString(options.conversion.model);
  nlohmann::json rois = nlohmann::json::array();
  for (const Roi& r : options.rois) rois.push_back(r.ToString());
  j["rois"] = rois;
  j["roi_std_ddof"] = 0;
  if (options.drum)
    j["drum_circle_px"] = {options.drum->center_x_px, options.drum->center_y_px, options.drum->radius_px};
  j["roi_within_bed"] = options.roi_within_bed;
  if (camera) j["camera"] = detail::ToJson(*camera);
  if (effective) j["object_parameters_used"] = detail::ToJson(*effective);
  nlohmann::json ov;
  const ObjectOverrides& o = options.conversion.overrides;
  if (o.emissivity) ov["emissivity"] = *o.emissivity;
  if (o.reflected_K) ov["reflected_K"] = *o.reflected_K;
  if (o.atmosphere_K) ov["atmosphere_K"] = *o.atmosphere_K;
  if (o.window_K) ov["window_K"] = *o.window_K;
  if (o.window_transmission) ov["window_transmission"] = *o.window_transmission;
  if (o.window_reflectance) ov["window_reflectance"] = *o.window_reflectance;
  if (o.distance_m) ov["distance_m"] = *o.distance_m;
  if (o.relative_humidity) ov["relative_humidity"] = *o.relative_humidity;
  j["overrides"] = ov.is_null() ? nlohmann::json::object() : ov;
  j["elapsed_s"] = elapsed_s;
  j["frames_per_s"] = frames_per_s;
  return j;
}

namespace {

// Per-thread state of the import loop.
struct Worker {
  explicit Worker(const ConversionOptions& c) : conv(c) {}
  TemperatureConverter conv;
  Frame frame;
  std::vector<float> kelvin;
  std::vector<float> scratch;
};

FrameResult ProcessFrame(const Recording& rec, std::size_t i, const ImportOptions& options,
                         const std::vector<std::vector<std::int32_t>>& roi_pixels, int w, int h, Worker& wk) {
  rec.Read(i, &wk.frame);
  if (wk.frame.width != w || wk.frame.height != h)
    throw InputError(wk.frame.source + ": frame is " + std::to_string(wk.frame.width) + "x" +
                     std::to_string(wk.frame.height) + ", expected " + std::to_string(w) + "x" + std::to_string(h) +
                     " as the first frame");
  wk.conv.Convert(wk.frame, &wk.kelvin);
  FrameResult r;
  r.frame = i;
  r.time_s = wk.frame.time_s;
  BedAnalysis bed;
  if (options.drum) {
    bed = AnalyseBed(wk.kelvin, w, h, *options.drum, options.bed);
    r.bed_found = bed.found;
    r.bed_reason = bed.reason;
    r.bed_flow = bed.flow;
    r.bed_angle_deg = bed.found ? bed.angle_deg : std::nan("");
    r.bed_fill_fraction = bed.fill_fraction;
    r.bed_pixels = bed.pixels;
  }
  for (std::size_t k = 0; k < roi_pixels.size(); ++k) {
    if (options.roi_within_bed) {
      r.rois.push_back(ComputeRoiStats(wk.kelvin, roi_pixels[k], bed.mask, &wk.scratch));
    } else {
      r.rois.push_back(ComputeRoiStats(wk.kelvin, roi_pixels[k], &wk.scratch));
      // A whole ROI without one valid temperature is a broken frame, not a NaN row of the curve.
      if (r.rois.back().pixels == 0)
        throw InputError(fmt::format("{}: no pixel of ROI {} has a valid temperature (the file's counts and camera "
                                     "settings give none)",
                                     wk.frame.source, options.rois[k].ToString()));
    }
  }
  return r;
}

}  // namespace

std::vector<FrameResult> ImportRecording(const Recording& rec, const ImportOptions& options, ImportSummary* summary) {
  if (auto why = options.Validate(); !why.empty()) throw UsageError(why);
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::size_t> picked = options.frames;
  if (picked.empty()) {
    picked.resize(rec.size());
    std::iota(picked.begin(), picked.end(), std::size_t{0});
  } else if (picked.back() >= rec.size()) {
    throw UsageError(fmt::format("frame {} requested, the recording has {} frames", picked.back(), rec.size()));
  }
  std::vector<FrameResult> out(picked.size());
  if (picked.empty()) return out;
  ImportSummary sum;
  // The first frame fixes the size and the ROI pixels and gives the summary's metadata.
  Worker first(options.conversion);
  rec.Read(picked[0], &first.frame);
  const int w = first.frame.width, h = first.frame.height;
  std::vector<std::vector<std::int32_t>> roi_pixels;
  try {
    for (const Roi& r : options.rois) roi_pixels.push_back(RoiPixelIndices(r, w, h));
  } catch (const UsageError& e) {
    throw UsageError(first.frame.source + ": " + e.what());  // which file has the frame the ROI leaves
  }
  sum.camera = first.frame.camera;
  sum.effective = first.conv.EffectiveParameters(first.frame);
  sum.pixel_kind = ToString(first.frame.kind);
  out[0] = ProcessFrame(rec, picked[0], options, roi_pixels, w, h, first);
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  std::exception_ptr error;
  std::size_t error_k = picked.size();
#pragma omp parallel num_threads(threads)
  {
    Worker wk(options.conversion);
#pragma omp for schedule(dynamic, 4)
    for (std::size_t k = 1; k < picked.size(); ++k) {
      try {
        out[k] = ProcessFrame(rec, picked[k], options, roi_pixels, w, h, wk);
      } catch (...) {
#pragma omp critical(drumlab_thermography_import_error)
        if (k < error_k) {  // report the earliest failing frame, as a serial run would
          error_k = k;
          error = std::current_exception();
        }
      }
    }
  }
  if (error) std::rethrow_exception(error);
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (summary) {
    sum.frames = picked.size();
    sum.time_source = rec.time_source();
    std::string last;
    for (const std::size_t i : picked) {
      if (rec.file(i).string() == last) continue;
      last = rec.file(i).string();
      sum.files.push_back(last);
      sum.formats.emplace_back(rec.format(i));
    }
    sum.elapsed_s = el;
    sum.frames_per_s = el > 0 ? picked.size() / el : 0.0;
    *summary = std::move(sum);
  }
  return out;
}

std::vector<FrameResult> ImportFiles(const std::vector<std::filesystem::path>& inputs, const ImportOptions& options,
                                     ImportSummary* summary) {
  return ImportRecording(Recording::Open(inputs, options.sequence), options, summary);
}

std::vector<double> EveryTimes(double every_s, double end_s) {
  if (!(every_s > 0 && std::isfinite(every_s)))
    throw UsageError(fmt::format("sampling interval must be a finite number of seconds > 0, got {}", every_s));
  if (!(end_s >= 0 && std::isfinite(end_s)))
    throw UsageError(fmt::format("sampling end must be a finite number of seconds >= 0, got {}", end_s));
  // Counted before anything is allocated: a tiny interval would otherwise fill the memory.
  const double count = std::floor(end_s / every_s) + 1;
  if (count > static_cast<double>(kMaxSamplingTimes))
    throw UsageError(fmt::format("sampling every {} s up to {} s gives {:.3g} sampling times, more than the {} "
                                 "allowed; sample at a longer interval",
                                 every_s, end_s, count, kMaxSamplingTimes));
  std::vector<double> t;
  for (int k = 0;; ++k) {
    const double v = k * every_s;
    if (v > end_s * (1 + 1e-9) + 1e-9) break;
    t.push_back(v);
  }
  return t;
}

std::vector<std::size_t> NearestFrames(const std::vector<double>& frame_times_s, const std::vector<double>& times_s,
                                       double tolerance_s) {
  std::vector<std::size_t> out;
  out.reserve(times_s.size());
  for (double t : times_s) {
    std::size_t best = frame_times_s.size();
    for (std::size_t i = 0; i < frame_times_s.size(); ++i)
      if (best == frame_times_s.size() || std::abs(frame_times_s[i] - t) < std::abs(frame_times_s[best] - t)) best = i;
    if (best == frame_times_s.size() || std::abs(frame_times_s[best] - t) > tolerance_s)
      throw UsageError(fmt::format("no frame within {} s of the sampling time {} s (nearest at {} s)", tolerance_s, t,
                                   best == frame_times_s.size() ? std::nan("") : frame_times_s[best]));
    out.push_back(best);
  }
  return out;
}

namespace {

// frames[at[k]], relabelled with the requested time times[k] (its `frame` still says which).
std::vector<FrameResult> PickAtTimes(const std::vector<FrameResult>& frames, const std::vector<std::size_t>& at,
                                     const std::vector<double>& times) {
  std::vector<FrameResult> out;
  out.reserve(times.size());
  for (std::size_t k = 0; k < times.size(); ++k) {
    FrameResult r = frames[at[k]];
    r.time_s = times[k];
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace

std::vector<FrameResult> SampleAtTimes(const std::vector<FrameResult>& frames, const std::vector<double>& times,
                                       double tolerance_s) {
  std::vector<double> frame_times;
  frame_times.reserve(frames.size());
  for (const FrameResult& f : frames) frame_times.push_back(f.time_s);
  return PickAtTimes(frames, NearestFrames(frame_times, times, tolerance_s), times);
}

std::vector<FrameResult> ImportAtTimes(const Recording& recording, const ImportOptions& options,
                                       const std::vector<double>& times_s, double tolerance_s) {
  const std::vector<std::size_t> nearest = NearestFrames(recording.times_s(), times_s, tolerance_s);
  ImportOptions only = options;
  only.frames = nearest;
  std::sort(only.frames.begin(), only.frames.end());
  only.frames.erase(std::unique(only.frames.begin(), only.frames.end()), only.frames.end());
  const std::vector<FrameResult> imported = ImportRecording(recording, only);
  // Where each reading's frame sits among the imported ones (the nearest search is not repeated).
  std::vector<std::size_t> at;
  at.reserve(nearest.size());
  for (std::size_t i : nearest) {
    at.push_back(static_cast<std::size_t>(std::lower_bound(only.frames.begin(), only.frames.end(), i) -
                                          only.frames.begin()));
  }
  return PickAtTimes(imported, at, times_s);
}

ExperimentCurve BuildCurve(const std::vector<std::vector<FrameResult>>& reps, const std::string& condition, double rpm,
                           int particles, std::size_t roi, int ddof) {
  if (reps.empty()) throw UsageError("no repeats to aggregate");
  ExperimentCurve c;
  c.condition = condition;
  c.rpm = rpm;
  c.particles = particles;
  for (const FrameResult& f : reps.front()) c.time_s.push_back(f.time_s);
  for (const auto& rep : reps) {
    if (rep.size() != c.time_s.size())
      throw UsageError("repeats of '" + condition + "' are sampled at different numbers of times");
    std::vector<double> rise;
    for (std::size_t k = 0; k < rep.size(); ++k) {
      if (std::abs(rep[k].time_s - c.time_s[k]) > 1e-9)
        throw UsageError("repeats of '" + condition + "' are sampled at different times");
      rise.push_back(rep[k].rois.at(roi).mean_K - rep.front().rois.at(roi).mean_K);
    }
    c.repeats_K.push_back(std::move(rise));
  }
  c.AggregateRepeats(ddof);
  return c;
}

CsvTemperatureUnit ParseCsvTemperatureUnit(const std::string& text) {
  if (text == "K") return CsvTemperatureUnit::kKelvin;
  if (text == "C") return CsvTemperatureUnit::kCelsius;
  throw UsageError("temperature unit must be K or C, got `" + text + "`");
}

void WriteRoiCsv(const std::filesystem::path& path, const std::vector<FrameResult>& frames, std::size_t roi,
                 CsvTemperatureUnit unit) {
  const bool celsius = unit == CsvTemperatureUnit::kCelsius;
  const double offset = celsius ? kCelsiusOffsetK : 0.0;
  std::string s = celsius ? "frame,time_s,mean_C,std_C,median_C,pixels,min_C,max_C\n"
                          : "frame,time_s,mean_K,std_K,median_K,pixels,min_K,max_K\n";
  for (const FrameResult& f : frames) {
    const RoiStats& r = f.rois.at(roi);
    s += fmt::format("{},{:.6f},{:.6f},{:.6f},{:.6f},{},{:.6f},{:.6f}\n", f.frame, f.time_s, r.mean_K - offset, r.std_K,
                     r.median_K - offset, r.pixels, r.min_K - offset, r.max_K - offset);
  }
  WriteFileAtomically(path, s);
}

void WriteBedCsv(const std::filesystem::path& path, const std::vector<FrameResult>& frames) {
  std::string s = "frame,time_s,found,angle_deg,fill_fraction,pixels\n";
  for (const FrameResult& f : frames)
    s += fmt::format("{},{:.6f},{},{:.4f},{:.6f},{}\n", f.frame, f.time_s, f.bed_found ? 1 : 0, f.bed_angle_deg,
                     f.bed_fill_fraction, f.bed_pixels);
  WriteFileAtomically(path, s);
}

void WriteFlowCsv(const std::filesystem::path& path, const std::vector<FrameResult>& frames) {
  std::string s = "frame,time_s,found";
  for (const BedFlowField& field : BedFlowFields()) s += std::string(",") + field.name;
  s += ",reason\n";
  for (const FrameResult& f : frames) {
    s += fmt::format("{},{:.6f},{}", f.frame, f.time_s, f.bed_found ? 1 : 0);
    for (const BedFlowField& field : BedFlowFields()) s += fmt::format(",{:.6g}", f.bed_flow.*field.member);
    s += "," + f.bed_reason + "\n";  // fixed phrases without commas (AnalyseBed)
  }
  WriteFileAtomically(path, s);
}

FlowSummary SummariseFlow(const std::vector<FrameResult>& frames, RotationSense rotation) {
  std::vector<BedFlow> flows;
  flows.reserve(frames.size());
  for (const FrameResult& f : frames) flows.push_back({f.bed_found, f.bed_reason, f.bed_flow});
  return SummariseFlow(flows, rotation);
}

void WriteFlowJson(const std::filesystem::path& path, const std::vector<FrameResult>& frames, RotationSense rotation) {
  nlohmann::json j = SummariseFlow(frames, rotation).ToJson();
  if (!frames.empty()) j["time_span_s"] = {frames.front().time_s, frames.back().time_s};
  WriteJsonAtomically(path, j);
}

void WriteImportHdf5(const std::filesystem::path& path, const std::vector<FrameResult>& frames,
                     const ImportOptions& options, const ImportSummary& summary) {
  h5::WriteAtomically(path, [&](h5::File& file) {
    const std::size_t n = frames.size();
    std::vector<std::int64_t> idx(n);
    std::vector<double> t(n);
    for (std::size_t i = 0; i < n; ++i) {
      idx[i] = static_cast<std::int64_t>(frames[i].frame);
      t[i] = frames[i].time_s;
    }
    h5::Group g = file.CreateGroup("frames");
    g.WriteInts("frame", idx, {n});
    g.WriteDoubles("time_s", t, {n}, "s");
    for (std::size_t k = 0; k < options.rois.size(); ++k) {
      h5::Group r = file.CreateGroup("roi_" + std::to_string(k));
      r.SetAttribute("roi", options.rois[k].ToString());
      std::vector<double> mean(n), sd(n), med(n), lo(n), hi(n);
      std::vector<std::int64_t> px(n);
      for (std::size_t i = 0; i < n; ++i) {
        mean[i] = frames[i].rois[k].mean_K;
        sd[i] = frames[i].rois[k].std_K;
        med[i] = frames[i].rois[k].median_K;
        lo[i] = frames[i].rois[k].min_K;
        hi[i] = frames[i].rois[k].max_K;
        px[i] = frames[i].rois[k].pixels;
      }
      r.WriteDoubles("mean_K", mean, {n}, "K");
      r.WriteDoubles("std_K", sd, {n}, "K");
      r.SetMemberAttribute("std_K", "ddof", 0.0);
      r.WriteDoubles("median_K", med, {n}, "K");
      r.WriteDoubles("min_K", lo, {n}, "K");
      r.WriteDoubles("max_K", hi, {n}, "K");
      r.WriteInts("pixels", px, {n});
    }
    if (options.drum) {
      h5::Group b = file.CreateGroup("bed");
      std::vector<double> ang(n), fill(n);
      std::vector<std::int64_t> found(n);
      for (std::size_t i = 0; i < n; ++i) {
        ang[i] = frames[i].bed_angle_deg;
        fill[i] = frames[i].bed_fill_fraction;
        found[i] = frames[i].bed_found;
      }
      b.WriteDoubles("angle_deg", ang, {n}, "deg");
      b.WriteDoubles("fill_fraction", fill, {n});
      b.WriteInts("found", found, {n});
      for (const BedFlowField& field : BedFlowFields()) {
        std::vector<double> v(n);
        for (std::size_t i = 0; i < n; ++i) v[i] = frames[i].bed_flow.*field.member;
        b.WriteDoubles(field.name, v, {n}, field.unit);
      }
    }
    file.SetAttribute("summary", DumpJson(summary.ToJson(options)));
  });
}

}  // namespace drumlab::thermography
