// Regions of interest and their statistics; the particle-bed mask inside the drum circle with its
// free surface and dynamic angle of repose.
#ifndef DRUMLAB_THERMOGRAPHY_ROI_H_
#define DRUMLAB_THERMOGRAPHY_ROI_H_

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

struct BedOptions {
  double smoothing_sigma_px = 1.5;  // low-pass against the mesh moiré before segmentation
  double rim_margin_px = 3.0;       // ring pixels excluded from the circle
  int morph_kernel_px = 5;          // open + close
  double surface_half_width = 0.1;  // columns within +-0.1 D of the centre give the free surface
  double min_contrast_K = 0.2;      // between bed and background class means
  bool bed_warmer = true;           // the sheared bed heats up (paper); false: colder bed
};

struct BedAnalysis {
  bool found = false;
  std::string reason;                 // why not found
  std::vector<std::uint8_t> mask;     // width*height, 1 = bed
  std::int64_t pixels = 0;
  double threshold_K = 0.0;           // Otsu threshold inside the circle
  double contrast_K = 0.0;            // bed class mean - background class mean
  double fill_fraction = 0.0;         // bed pixels / circle pixels (area fill)
  // Dynamic angle of repose: the free surface fitted by a Huber line through the top boundary
  // of the bed in the central columns; degrees from horizontal, positive when the surface rises
  // to the right in the image (y up).
  double angle_deg = 0.0;
  std::vector<std::pair<double, double>> surface;  // (x, y) boundary points used
};
BedAnalysis AnalyseBed(std::span<const float> kelvin, int width, int height, const DrumCircle& drum,
                       const BedOptions& options = {});

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_ROI_H_
