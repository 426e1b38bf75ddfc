// Measured or simulated temperature-rise curves of one experimental condition, and their CSV form
// with the header `condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats`.
#ifndef DRUMLAB_CORE_CURVES_H_
#define DRUMLAB_CORE_CURVES_H_

#include <filesystem>
#include <string_view>
#include <span>
#include <string>
#include <vector>

namespace drumlab {

// Why `name` cannot be a condition name, or "": a condition is one cell of a curves CSV and a
// folder under --out, so it must be non-empty, at most 255 bytes, and free of commas, quotes,
// path separators and control characters (a newline would forge rows in the CSV).
std::string ConditionNameProblem(std::string_view name);

struct ExperimentCurve {
  std::string condition;  // e.g. "rpm55_n800"
  double rpm = 0.0;       // drum speed [rev/min]
  int particles = 0;
  std::vector<double> time_s;
  std::vector<double> temperature_rise_K;  // mean over repeats
  std::vector<double> std_K;               // sample std over repeats (ddof below)
  int repeats = 1;                          // n
  int ddof = 1;                             // std = sqrt(sum(dev^2) / (n - ddof))
  // Optional raw repeats, repeats_K[r][k] at time_s[k]; empty when only the statistics are known.
  std::vector<std::vector<double>> repeats_K;

  // Checks sizes and values; returns an empty string or the first problem found.
  std::string Validate() const;
  // Fills temperature_rise_K, std_K and repeats from repeats_K.
  void AggregateRepeats(int ddof_used = 1);
};

// Reads curves; rows of one condition must be contiguous or not, order by time is kept.
// Throws InputError with "file:line: what was expected" on any malformed row.
std::vector<ExperimentCurve> ReadCurvesCsv(const std::filesystem::path& path);
// Writes atomically. The ddof is stated in a leading comment line "# std ddof=1".
void WriteCurvesCsv(const std::filesystem::path& path, const std::vector<ExperimentCurve>& curves);

// What linear interpolation returns outside [x.front(), x.back()].
enum class OutsideRange {
  kClamp,  // the end value (a recording's first/last frame holds)
  kNan,    // NaN: the caller must not extrapolate (a report never extends a simulated curve)
};

// Piecewise-linear y(at) through (x, y), x ascending; NaN for empty input or a non-finite `at`.
double InterpolateLinear(std::span<const double> x, std::span<const double> y, double at, OutsideRange outside);

// Condition name used across the project: "rpm<rpm>_n<particles>", e.g. "rpm55_n800".
std::string ConditionName(double rpm, int particles);

}  // namespace drumlab

#endif  // DRUMLAB_CORE_CURVES_H_
