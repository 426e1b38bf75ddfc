// One thermal frame as read from a file, with the camera's metadata. Plain data, no OpenCV:
// pixel buffers are row-major std::vectors, row 0 = first row of the saved buffer.
#ifndef DRUMLAB_THERMOGRAPHY_FRAME_H_
#define DRUMLAB_THERMOGRAPHY_FRAME_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "drumlab/thermography/radiometry.h"

namespace drumlab::thermography {

// FLIR CameraInfo record (FFF type 0x20; offsets in exiftool FLIR.pm 1.20, notes §3.1).
struct CameraInfo {
  PlanckConstants planck;
  AtmosphereConstants atmosphere;
  ObjectParameters object;  // the camera's stated object parameters
  std::string camera_model, camera_part_number, camera_serial_number, camera_software;
  std::string lens_model, lens_part_number, lens_serial_number;
  std::string filter_model, filter_part_number, filter_serial_number;
  double field_of_view_deg = 0.0;
  double range_max_K = 0, range_min_K = 0, max_clip_K = 0, min_clip_K = 0;
  double max_warn_K = 0, min_warn_K = 0, max_saturated_K = 0, min_saturated_K = 0;
  std::uint16_t raw_value_range_min = 0, raw_value_range_max = 0;
  std::uint16_t raw_value_median = 0, raw_value_range = 0;
  // DateTimeOriginal: UTC seconds, milliseconds, time-zone minutes (local = UTC - tz * 60 s).
  std::int64_t unix_time_s = 0;
  int subsec_ms = 0;
  int tz_offset_min = 0;
  int focus_step_count = 0;
  double focus_distance_m = 0.0;
  int frame_rate_hz = 0;

  double UnixTime() const { return static_cast<double>(unix_time_s) + subsec_ms * 1e-3; }
  // exiftool's rendering, e.g. "2013:05:09 20:22:23.335-06:00".
  std::string DateTimeOriginal() const;
};

// FLIR measurement tool (MeasurementInfo 0x21), e.g. a camera-defined area ROI.
struct MeasurementTool {
  enum Type : int { kSpot = 1, kArea = 2, kEllipse = 3, kLine = 4 };
  int type = 0;
  std::vector<int> params;  // Spot X,Y; Area X1,Y1,W,H; Ellipse XC,YC,X1,Y1,X2,Y2; Line X1,Y1,X2,Y2
  std::string label;
};

enum class PixelKind {
  kRadiometric,        // counts are raw detector values (R1, R2, B, F, O apply)
  kTemperatureLinear,  // counts * kelvin_per_count = object temperature from the camera's settings
  kTemperature,        // floats in kelvin (CSV exports)
};
const char* ToString(PixelKind kind);

struct Frame {
  int width = 0;
  int height = 0;
  PixelKind kind = PixelKind::kRadiometric;
  std::vector<std::uint16_t> counts;  // kRadiometric, kTemperatureLinear
  std::vector<float> temperature_K;   // kTemperature
  double kelvin_per_count = 0.0;      // kTemperatureLinear: 0.1 or 0.01 (A700), 0.04 (Duo Pro R)
  // Time stamp of the frame when the file states one (UTC seconds since 1970).
  std::optional<double> unix_time_s;
  double time_s = 0.0;  // since the first frame of the recording (set by the sequence reader)
  std::optional<CameraInfo> camera;  // the camera's metadata when the file carries it
  std::vector<MeasurementTool> tools;
  std::string source;   // file, and "#<frame>" inside a multi-frame file
  int near_lossless = 0;  // CSQ: JPEG-LS NEAR of this frame (counts exact to +-NEAR)

  std::size_t pixels() const { return static_cast<std::size_t>(width) * height; }
};

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_FRAME_H_
