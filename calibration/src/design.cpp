#include "drumlab/calibration/design.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <set>

#include <fmt/format.h>
#include <gsl/gsl_qrng.h>

#include "drumlab/core/errors.h"

namespace drumlab::calibration {
namespace {

struct QrngFree {
  void operator()(gsl_qrng* q) const { gsl_qrng_free(q); }
};

std::string FieldName(const ParameterBox& box, const char* field, int k) {
  return fmt::format("{}[{}] ({})", field, k, box.names[k]);
}

// The unit-cube points with sequence indices first … first + n − 1, shifted or not.
std::vector<std::vector<double>> UnitSobol(int dims, int first, int n, std::optional<std::uint64_t> shift_seed) {
  std::vector<std::uint32_t> mask(dims, 0);
  if (shift_seed) {
    std::mt19937_64 rng(*shift_seed);
    for (std::uint32_t& m : mask) m = static_cast<std::uint32_t>(rng() >> 32);
  }
  const std::unique_ptr<gsl_qrng, QrngFree> qrng(gsl_qrng_alloc(gsl_qrng_sobol, static_cast<unsigned>(dims)));
  if (!qrng) throw RuntimeFailure("design: GSL could not allocate a Sobol' generator");
  // v holds point `first`: index 0 is the origin, GSL's j-th get is index j.
  std::vector<double> v(dims, 0.0);
  for (int i = 1; i <= first; ++i) gsl_qrng_get(qrng.get(), v.data());
  constexpr double kTwo32 = 4294967296.0;
  std::vector<std::vector<double>> points(n, std::vector<double>(dims));
  for (int i = 0; i < n; ++i) {
    if (i > 0) gsl_qrng_get(qrng.get(), v.data());
    for (int k = 0; k < dims; ++k) {
      // GSL's coordinates are multiples of 2^-30: exact as 32-bit fixed point.
      const auto fixed = static_cast<std::uint32_t>(v[k] * kTwo32);
      points[i][k] = static_cast<double>(fixed ^ mask[k]) / kTwo32;
    }
  }
  return points;
}

Design Scaled(const ParameterBox& box, std::optional<std::uint64_t> shift_seed, int first, int n) {
  box.Validate();
  if (n < 1) throw UsageError(fmt::format("design: n = {}: expected at least 1 point", n));
  if (first < 0 || first > kMaxDesignPoints - n) {
    throw UsageError(fmt::format("design: points {} … {} of the sequence: at most {} points in all", first,
                                 static_cast<long long>(first) + n - 1, kMaxDesignPoints));
  }
  Design design{box, shift_seed, first, UnitSobol(box.dims(), first, n, shift_seed)};
  for (auto& p : design.points) {
    for (int k = 0; k < box.dims(); ++k) p[k] = box.lower[k] + p[k] * (box.upper[k] - box.lower[k]);
  }
  return design;
}

}  // namespace

std::string ParameterBox::Check() const {
  const int d = dims();
  if (d < 1 || d > kMaxDesignDims) return fmt::format("names: {} parameters, expected 1 … {}", d, kMaxDesignDims);
  if (static_cast<int>(lower.size()) != d || static_cast<int>(upper.size()) != d) {
    return fmt::format("lower, upper: {} and {} bounds for {} names", lower.size(), upper.size(), d);
  }
  std::set<std::string> seen;
  for (int k = 0; k < d; ++k) {
    if (names[k].empty()) return fmt::format("names[{}] is empty", k);
    if (!seen.insert(names[k]).second) return fmt::format("names[{}] ({}) repeats", k, names[k]);
    if (!std::isfinite(lower[k])) return fmt::format("{} is not a finite number", FieldName(*this, "lower", k));
    if (!std::isfinite(upper[k])) return fmt::format("{} is not a finite number", FieldName(*this, "upper", k));
    if (!(lower[k] < upper[k])) {
      return fmt::format("{} = {} must exceed lower[{}] = {}", FieldName(*this, "upper", k), upper[k], k, lower[k]);
    }
  }
  return "";
}

void ParameterBox::Validate() const {
  if (const std::string why = Check(); !why.empty()) throw UsageError("parameter box: " + why);
}

Design SobolDesign(const ParameterBox& box, int n, std::optional<std::uint64_t> shift_seed, int first) {
  return Scaled(box, shift_seed, first, n);
}

Design ExtendDesign(const Design& design, int m) {
  return Scaled(design.box, design.shift_seed, design.first_index + static_cast<int>(design.points.size()), m);
}

Design RefinementDesign(const ParameterBox& box, std::span<const double> centre, double fraction, int n,
                        std::uint64_t shift_seed) {
  box.Validate();
  if (!(fraction > 0.0 && fraction <= 1.0)) {
    throw UsageError(fmt::format("design: fraction = {}: expected 0 < fraction ≤ 1", fraction));
  }
  if (static_cast<int>(centre.size()) != box.dims()) {
    throw UsageError(fmt::format("design: centre: {} values for {} parameters", centre.size(), box.dims()));
  }
  ParameterBox sub = box;
  for (int k = 0; k < box.dims(); ++k) {
    if (!(centre[k] >= box.lower[k] && centre[k] <= box.upper[k])) {
      throw UsageError(fmt::format("design: {} = {} is outside [{}, {}]", FieldName(box, "centre", k), centre[k],
                                   box.lower[k], box.upper[k]));
    }
    const double width = fraction * (box.upper[k] - box.lower[k]);
    const double lo = std::clamp(centre[k] - 0.5 * width, box.lower[k], box.upper[k] - width);
    sub.lower[k] = lo;
    sub.upper[k] = std::min(lo + width, box.upper[k]);
  }
  return Scaled(sub, shift_seed, 0, n);
}

}  // namespace drumlab::calibration
