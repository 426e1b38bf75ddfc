#include "drumlab/thermography/roi.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "drumlab/core/errors.h"

namespace drumlab::thermography {

namespace {

constexpr double kMaxPixelCoordinate = 65536;

std::vector<double> ParseNumbers(const std::string& text, char sep, const std::string& what) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, sep)) {
    try {
      std::size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (item.find_first_not_of(" \t", used) != std::string::npos) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      throw UsageError(what + ": '" + item + "' is not a number in '" + text + "'");
    }
    // Every number here is a pixel coordinate or length: finite, and far within int (frames are at
    // most 8192 pixels wide), so no cast wraps and no NaN vertex sizes a mask.
    if (!(std::abs(out.back()) <= kMaxPixelCoordinate))
      throw UsageError(what + ": '" + item + "' is not a pixel coordinate within +-" +
                       std::to_string(static_cast<int>(kMaxPixelCoordinate)) + " in '" + text + "'");
  }
  return out;
}

constexpr double kDeg = 180.0 / std::numbers::pi;

// Angle from horizontal of a Huber line through image points (x, row): degrees, positive when the
// line rises to the right with y up.
double LineAngleDeg(std::vector<cv::Point2f>::const_iterator first, std::vector<cv::Point2f>::const_iterator last) {
  cv::Vec4f line;
  cv::fitLine(std::vector<cv::Point2f>(first, last), line, cv::DIST_HUBER, 0, 0.01, 0.01);
  double vx = line[0], vy = -line[1];  // image y points down
  if (vx < 0) {
    vx = -vx;
    vy = -vy;
  }
  return std::atan2(vy, vx) * kDeg;
}

}  // namespace

Roi Roi::Rect(int x, int y, int width, int height, std::string name) {
  Roi r;
  r.shape = Shape::kRect;
  r.x = x;
  r.y = y;
  r.width = width;
  r.height = height;
  r.name = std::move(name);
  return r;
}

Roi Roi::Polygon(std::vector<std::pair<double, double>> vertices, std::string name) {
  Roi r;
  r.shape = Shape::kPolygon;
  r.vertices = std::move(vertices);
  r.name = std::move(name);
  return r;
}

Roi Roi::Parse(const std::string& text) {
  if (text.rfind("poly:", 0) == 0) {
    std::vector<std::pair<double, double>> v;
    std::stringstream ss(text.substr(5));
    std::string pt;
    while (std::getline(ss, pt, ';')) {
      const auto xy = ParseNumbers(pt, ',', "polygon ROI vertex");
      if (xy.size() != 2) throw UsageError("polygon ROI vertex '" + pt + "': expected x,y");
      v.emplace_back(xy[0], xy[1]);
    }
    if (v.size() < 3) throw UsageError("polygon ROI '" + text + "': expected at least 3 vertices x,y;x,y;x,y");
    return Polygon(std::move(v));
  }
  const auto n = ParseNumbers(text, ',', "ROI");
  if (n.size() != 4) throw UsageError("ROI '" + text + "': expected X,Y,W,H (column, row, width, height)");
  for (double v : n)
    if (v != std::floor(v)) throw UsageError("ROI '" + text + "': X,Y,W,H must be integers");
  return Rect(static_cast<int>(n[0]), static_cast<int>(n[1]), static_cast<int>(n[2]), static_cast<int>(n[3]));
}

std::string Roi::ToString() const {
  std::ostringstream s;
  if (shape == Shape::kRect) {
    s << x << ',' << y << ',' << width << ',' << height;
  } else {
    s << "poly:";
    for (std::size_t i = 0; i < vertices.size(); ++i) s << (i ? ";" : "") << vertices[i].first << ',' << vertices[i].second;
  }
  return s.str();
}

std::vector<std::int32_t> RoiPixelIndices(const Roi& roi, int width, int height) {
  std::vector<std::int32_t> idx;
  if (roi.shape == Roi::Shape::kRect) {
    if (roi.width <= 0 || roi.height <= 0) throw UsageError("ROI " + roi.ToString() + ": width and height must be > 0");
    if (roi.x < 0 || roi.y < 0 || roi.x + roi.width > width || roi.y + roi.height > height)
      throw UsageError("ROI " + roi.ToString() + " leaves the " + std::to_string(width) + "x" + std::to_string(height) +
                       " frame");
    idx.reserve(static_cast<std::size_t>(roi.width) * roi.height);
    for (int y = roi.y; y < roi.y + roi.height; ++y)
      for (int x = roi.x; x < roi.x + roi.width; ++x) idx.push_back(y * width + x);
    return idx;
  }
  const auto& v = roi.vertices;
  if (v.size() < 3) throw UsageError("polygon ROI needs at least 3 vertices");
  for (const auto& [x, y] : v)
    if (x < 0 || y < 0 || x > width || y > height)
      throw UsageError("polygon ROI " + roi.ToString() + " leaves the " + std::to_string(width) + "x" +
                       std::to_string(height) + " frame");
  for (int y = 0; y < height; ++y) {
    const double py = y + 0.5;
    // Even-odd rule on the row through the pixel centres: crossings sorted along x.
    std::vector<double> xs;
    for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i++) {
      const double yi = v[i].second, yj = v[j].second;
      if ((yi > py) != (yj > py)) xs.push_back(v[i].first + (py - yi) * (v[j].first - v[i].first) / (yj - yi));
    }
    std::sort(xs.begin(), xs.end());
    for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
      const int x0 = std::max(0, static_cast<int>(std::ceil(xs[k] - 0.5)));
      const int x1 = std::min(width - 1, static_cast<int>(std::ceil(xs[k + 1] - 0.5)) - 1);
      for (int x = x0; x <= x1; ++x) idx.push_back(y * width + x);
    }
  }
  if (idx.empty()) throw UsageError("polygon ROI " + roi.ToString() + " contains no pixel centre");
  return idx;
}

namespace {

RoiStats Finish(std::vector<float>& vals) {
  RoiStats s;
  s.pixels = static_cast<std::int64_t>(vals.size());
  if (vals.empty()) {
    s.mean_K = s.std_K = s.median_K = s.min_K = s.max_K = std::nan("");
    return s;
  }
  const auto [lo, hi] = std::minmax_element(vals.begin(), vals.end());
  s.min_K = *lo;
  s.max_K = *hi;
  double sum = 0;
  for (float v : vals) sum += v;
  s.mean_K = sum / vals.size();
  double ss = 0;
  for (float v : vals) ss += (v - s.mean_K) * (v - s.mean_K);
  s.std_K = std::sqrt(ss / vals.size());
  const std::size_t mid = vals.size() / 2;
  std::nth_element(vals.begin(), vals.begin() + mid, vals.end());
  double med = vals[mid];
  if (vals.size() % 2 == 0) med = 0.5 * (med + *std::max_element(vals.begin(), vals.begin() + mid));
  s.median_K = med;
  return s;
}

}  // namespace

RoiStats ComputeRoiStats(std::span<const float> kelvin, std::span<const std::int32_t> pixels,
                         std::vector<float>* scratch) {
  std::vector<float> local;
  std::vector<float>& vals = scratch ? *scratch : local;
  vals.clear();
  for (std::int32_t i : pixels) {
    const float v = kelvin[static_cast<std::size_t>(i)];
    if (std::isfinite(v)) vals.push_back(v);
  }
  return Finish(vals);
}

RoiStats ComputeRoiStats(std::span<const float> kelvin, std::span<const std::int32_t> pixels,
                         std::span<const std::uint8_t> mask, std::vector<float>* scratch) {
  std::vector<float> local;
  std::vector<float>& vals = scratch ? *scratch : local;
  vals.clear();
  for (std::int32_t i : pixels) {
    const float v = kelvin[static_cast<std::size_t>(i)];
    if (mask[static_cast<std::size_t>(i)] && std::isfinite(v)) vals.push_back(v);
  }
  return Finish(vals);
}

DrumCircle ParseDrumCircle(const std::string& text) {
  const auto n = ParseNumbers(text, ',', "drum circle");
  if (n.size() != 3 || !(n[2] > 0)) throw UsageError("drum circle '" + text + "': expected CX,CY,R with R > 0 (pixels)");
  return {n[0], n[1], n[2]};
}

BedAnalysis AnalyseBed(std::span<const float> kelvin, int width, int height, const DrumCircle& drum,
                       const BedOptions& o) {
  BedAnalysis out;
  out.mask.assign(static_cast<std::size_t>(width) * height, 0);
  cv::Mat t(height, width, CV_32F, const_cast<float*>(kelvin.data()));
  cv::Mat circle = cv::Mat::zeros(height, width, CV_8U);
  const double r = drum.radius_px - o.rim_margin_px;
  if (!(r > 2)) {
    out.reason = "drum circle too small";
    return out;
  }
  // Pixel centres inside the circle (pixel x covers [x, x+1)): a circle rounded to whole pixels
  // would move the bed's centroid by up to half a pixel, a degree of the centre-of-mass angle.
  for (int y = 0; y < height; ++y) {
    std::uint8_t* c = circle.ptr<std::uint8_t>(y);
    for (int x = 0; x < width; ++x) c[x] = std::hypot(x + 0.5 - drum.center_x_px, y + 0.5 - drum.center_y_px) < r;
  }
  cv::Mat finite = (t == t);  // NaN != NaN
  cv::Mat in = circle & (finite / 255);
  cv::Mat smooth;
  cv::Mat t0 = t.clone();
  t0.setTo(0, ~finite);
  if (o.smoothing_sigma_px > 0) cv::GaussianBlur(t0, smooth, cv::Size(0, 0), o.smoothing_sigma_px);
  else smooth = t0;
  // Otsu on a 256-bin histogram of the circle's pixels (the threshold of OpenCV needs 8-bit input
  // without a mask).
  double lo = 1e300, hi = -1e300;
  std::int64_t n_in = 0;
  for (int y = 0; y < height; ++y) {
    const float* s = smooth.ptr<float>(y);
    const std::uint8_t* m = in.ptr<std::uint8_t>(y);
    for (int x = 0; x < width; ++x)
      if (m[x]) {
        lo = std::min(lo, double(s[x]));
        hi = std::max(hi, double(s[x]));
        ++n_in;
      }
  }
  if (n_in < 16 || !(hi > lo)) {
    out.reason = "no temperature contrast inside the drum circle";
    return out;
  }
  std::vector<double> hist(256, 0.0), sums(256, 0.0);
  const double scale = 255.0 / (hi - lo);
  for (int y = 0; y < height; ++y) {
    const float* s = smooth.ptr<float>(y);
    const std::uint8_t* m = in.ptr<std::uint8_t>(y);
    for (int x = 0; x < width; ++x)
      if (m[x]) {
        const int b = std::clamp(static_cast<int>((s[x] - lo) * scale), 0, 255);
        hist[b] += 1;
        sums[b] += s[x];
      }
  }
  double best = -1, w0 = 0, s0 = 0;
  const double total_s = std::accumulate(sums.begin(), sums.end(), 0.0);
  int best_b = 0;
  double m0_best = 0, m1_best = 0;
  for (int b = 0; b < 255; ++b) {
    w0 += hist[b];
    s0 += sums[b];
    const double w1 = n_in - w0;
    if (w0 == 0 || w1 == 0) continue;
    const double m0 = s0 / w0, m1 = (total_s - s0) / w1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) {
      best = between;
      best_b = b;
      m0_best = m0;
      m1_best = m1;
    }
  }
  out.threshold_K = lo + (best_b + 1) / scale;
  out.contrast_K = o.bed_warmer ? m1_best - m0_best : m0_best - m1_best;
  if (!(out.contrast_K >= o.min_contrast_K)) {
    out.reason = "bed/background contrast below the minimum";  // contrast_K says by how much
    return out;
  }
  cv::Mat bed = o.bed_warmer ? (smooth > out.threshold_K) : (smooth <= out.threshold_K);
  bed = bed & (in * 255);
  if (o.morph_kernel_px > 1) {
    cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(o.morph_kernel_px, o.morph_kernel_px));
    cv::morphologyEx(bed, bed, cv::MORPH_OPEN, k);
    cv::morphologyEx(bed, bed, cv::MORPH_CLOSE, k);
    bed = bed & (in * 255);
  }
  cv::Mat labels, stats, centroids;
  const int nlab = cv::connectedComponentsWithStats(bed, labels, stats, centroids, 8, CV_32S);
  int best_label = 0, best_area = 0;
  for (int l = 1; l < nlab; ++l)
    if (stats.at<int>(l, cv::CC_STAT_AREA) > best_area) {
      best_area = stats.at<int>(l, cv::CC_STAT_AREA);
      best_label = l;
    }
  if (best_label == 0) {
    out.reason = "no bed region found";
    return out;
  }
  // Every blob but the largest is in flight; the centre of mass is over all of them (the solver's
  // is over every particle). Centroids are in pixel indices: +0.5 to the pixel centre.
  double area_x = 0.0, area_y = 0.0;
  for (int l = 1; l < nlab; ++l) {
    const int area = stats.at<int>(l, cv::CC_STAT_AREA);
    if (l != best_label) out.flight_pixels += area;
    area_x += area * (centroids.at<double>(l, 0) + 0.5);
    area_y += area * (centroids.at<double>(l, 1) + 0.5);
  }
  for (int y = 0; y < height; ++y) {
    const int* l = labels.ptr<int>(y);
    for (int x = 0; x < width; ++x)
      if (l[x] == best_label) out.mask[static_cast<std::size_t>(y) * width + x] = 1;
  }
  out.pixels = best_area;
  out.fill_fraction = static_cast<double>(best_area) / static_cast<double>(cv::countNonZero(circle));
  // Free surface: the first main-bed pixel from the top in each column, the columns at the ends
  // (where the surface meets the ring) trimmed as the solver trims its surface columns.
  std::vector<cv::Point2f> top;
  for (int x = 0; x < width; ++x) {
    for (int y = 0; y < height; ++y)
      if (out.mask[static_cast<std::size_t>(y) * width + x]) {
        top.emplace_back(x + 0.5f, static_cast<float>(y));
        break;
      }
  }
  const auto drop = static_cast<std::ptrdiff_t>(
      std::min(std::floor(std::clamp(o.surface_trim, 0.0, 1.0) * static_cast<double>(top.size())),
               static_cast<double>(top.size() / 2)));
  const std::vector<cv::Point2f> pts(top.begin() + drop, top.end() - drop);
  if (pts.size() < 6) {
    out.reason = "free surface has fewer than 6 points in the central columns";
    return out;
  }
  for (const cv::Point2f& p : pts) out.surface.emplace_back(p.x, p.y);
  const std::size_t mid = pts.size() / 2;
  out.angle_deg = LineAngleDeg(pts.begin(), pts.end());
  const double left_deg = LineAngleDeg(pts.begin(), pts.begin() + static_cast<std::ptrdiff_t>(mid));
  const double right_deg = LineAngleDeg(pts.begin() + static_cast<std::ptrdiff_t>(mid), pts.end());
  const double sense = o.rotation == RotationSense::kClockwise ? -1.0 : 1.0;
  const double total = static_cast<double>(out.pixels + out.flight_pixels);
  out.flow.dynamic_angle_deg = sense * out.angle_deg;
  // From the downward vertical (image rows grow downwards), as solver::ComputeFlowObservables.
  out.flow.centre_of_mass_angle_deg =
      sense * std::atan2(area_x / total - drum.center_x_px, area_y / total - drum.center_y_px) * kDeg;
  // Upper minus lower half, as the solver's, in the frame mirrored for a clockwise drum; mirroring
  // swaps the halves and negates their angles, so for either sense it is right minus left here.
  out.flow.surface_curvature_deg = right_deg - left_deg;
  out.flow.area_in_flight = static_cast<double>(out.flight_pixels) / total;
  out.found = true;
  return out;
}

RotationSense ParseRotationSense(const std::string& text) {
  if (text == "ccw") return RotationSense::kCounterClockwise;
  if (text == "cw") return RotationSense::kClockwise;
  throw UsageError("rotation sense must be ccw (counter-clockwise as the camera sees the drum) or cw, got `" + text +
                   "`");
}

const char* ToString(RotationSense sense) { return sense == RotationSense::kClockwise ? "cw" : "ccw"; }

std::span<const BedFlowField> BedFlowFields() {
  static const BedFlowField fields[] = {
      {"dynamic_angle_deg", &BedFlowObservables::dynamic_angle_deg, "deg"},
      {"centre_of_mass_angle_deg", &BedFlowObservables::centre_of_mass_angle_deg, "deg"},
      {"surface_curvature_deg", &BedFlowObservables::surface_curvature_deg, "deg"},
      {"area_in_flight", &BedFlowObservables::area_in_flight, ""}};
  return fields;
}

}  // namespace drumlab::thermography
