// Regions of interest and their statistics; the particle-bed mask inside the drum circle with its
// free surface and dynamic angle of repose.
#ifndef DRUMLAB_THERMOGRAPHY_ROI_H_
#define DRUMLAB_THERMOGRAPHY_ROI_H_

#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace drumlab::thermography {

// Pixel (x, y) covers [x, x+1) x [y, y+1); x is the column, y the row, both 0-based.
struct Roi {
  enum class Shape { kRect, kPolygon };
  Shape shape = Shape::kRect;
  int x = 0, y = 0, width = 0, height = 0;             // kRect: top-left pixel and size
  std::vector<std::pair<double, double>> vertices;    // kPolygon: (x, y) in pixel units; a pixel is in when its centre is (even-odd rule)
  std::string name;

  static Roi Rect(int x, int y, int width, int height, std::string name = {});
  static Roi Polygon(std::vector<std::pair<double, double>> vertices, std::string name = {});
  // "X,Y,W,H" or "poly:x1,y1;x2,y2;x3,y3[;...]". UsageError on malformed text.
  static Roi Parse(const std::string& text);
  std::string ToString() const;
};

// Row-major indices of the ROI's pixels. UsageError when the ROI leaves the frame or is empty.
std::vector<std::int32_t> RoiPixelIndices(const Roi& roi, int width, int height);

struct RoiStats {
  double mean_K = 0.0;
  double std_K = 0.0;     // population std over the ROI's pixels (ddof = 0)
  double median_K = 0.0;  // mean of the two middle values for an even count
  double min_K = 0.0;     // coldest and hottest finite pixel
  double max_K = 0.0;
  std::int64_t pixels = 0;  // finite pixels used (NaN = no valid temperature, excluded)
};
// `scratch` avoids an allocation per frame for the median.
RoiStats ComputeRoiStats(std::span<const float> kelvin, std::span<const std::int32_t> pixels,
                         std::vector<float>* scratch = nullptr);
// Same over the pixels of `pixels` whose mask byte is non-zero.
RoiStats ComputeRoiStats(std::span<const float> kelvin, std::span<const std::int32_t> pixels,
                         std::span<const std::uint8_t> mask, std::vector<float>* scratch = nullptr);

struct DrumCircle {
  double center_x_px = 0.0;
  double center_y_px = 0.0;
  double radius_px = 0.0;  // inner radius of the drum ring in the image
};
// "CX,CY,R"; UsageError on malformed text.
DrumCircle ParseDrumCircle(const std::string& text);

// Which way the drum turns as the camera sees it. An image cannot tell, and the flow observables'
// signs follow it (the recording's manifest or `drumlab import --rotation` says it). A DEM drum
// with rpm > 0 (counter-clockwise seen from the front, solver/config.h) filmed from the front is
// kCounterClockwise.
enum class RotationSense { kCounterClockwise, kClockwise };
RotationSense ParseRotationSense(const std::string& text);  // "ccw" or "cw"; UsageError otherwise
const char* ToString(RotationSense sense);                   // "ccw" or "cw"

struct BedOptions {
  double smoothing_sigma_px = 1.5;  // low-pass against the mesh moiré before segmentation
  double rim_margin_px = 3.0;       // ring pixels excluded from the circle
  int morph_kernel_px = 5;          // open + close (the opening also drops specks of noise)
  double surface_trim = 0.2;        // share of the surface's columns dropped at each end (ring contact)
  double min_contrast_K = 0.2;      // between bed and background class means
  bool bed_warmer = true;           // the sheared bed heats up (paper); false: colder bed
  RotationSense rotation = RotationSense::kCounterClockwise;
};

// The flow observables of one frame, named and signed as the calibration job's
// (calibration/forward_model.h, solver/observables.cpp ComputeFlowObservables), measured on the
// image: angles in degrees, positive in the direction the drum's wall moves at the bottom (the
// image mirrored for a clockwise drum). NaN where the bed was not found.
struct BedFlowObservables {
  // Slope of the free surface: a Huber line through the main bed's top boundary in the central
  // columns (the surface's columns less `surface_trim` at each end).
  double dynamic_angle_deg = std::nan("");
  // Angle of the centroid of every bed pixel (main bed and detached blobs) from the downward
  // vertical through the drum centre.
  double centre_of_mass_angle_deg = std::nan("");
  // Upper-half minus lower-half angle of the central columns' surface (positive for a kidney).
  double surface_curvature_deg = std::nan("");
  // Share of the bed's area (main bed + detached blobs) in blobs detached from the main bed: the
  // camera's analogue of the solver's fraction_in_flight, an AREA share, not a particle count
  // (a blob of touching particles in flight counts, a particle that has lost its contacts but not
  // left the bed's outline does not); docs/thermography.md.
  double area_in_flight = std::nan("");
};

// The observables by the names flow.csv, flow.json and the calibration job use, in that order.
struct BedFlowField {
  const char* name;
  double BedFlowObservables::*member;
  const char* unit;  // "deg", or "" for a share
};
std::span<const BedFlowField> BedFlowFields();

struct BedAnalysis {
  bool found = false;
  std::string reason;                 // why not found (a fixed phrase per cause, so frames can be counted by it)
  std::vector<std::uint8_t> mask;     // width*height, 1 = main bed (detached blobs excluded)
  std::int64_t pixels = 0;            // of the main bed
  std::int64_t flight_pixels = 0;     // of the detached blobs
  double threshold_K = 0.0;           // Otsu threshold inside the circle
  double contrast_K = 0.0;            // bed class mean - background class mean
  double fill_fraction = 0.0;         // main bed pixels / circle pixels (area fill)
  // The free surface's line in the image's own sense: degrees from horizontal, positive when it
  // rises to the right (y up), whatever the rotation (bed.csv). flow.dynamic_angle_deg is this
  // angle signed by the rotation.
  double angle_deg = 0.0;
  std::vector<std::pair<double, double>> surface;  // (x, y) boundary points of the central columns
  BedFlowObservables flow;
};
// Drum circle minus the rim margin -> Gaussian low-pass -> Otsu -> open/close -> connected
// components: the largest is the main bed, the others are in flight (docs/thermography.md).
BedAnalysis AnalyseBed(std::span<const float> kelvin, int width, int height, const DrumCircle& drum,
                       const BedOptions& options = {});

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_ROI_H_
