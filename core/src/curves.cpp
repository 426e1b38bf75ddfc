#include "drumlab/core/curves.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"
#include "drumlab/core/text.h"

namespace drumlab {

namespace {
constexpr const char* kHeader = "condition,rpm,particles,time_s,temperature_rise_K,std_K,repeats";
constexpr const char* kColumns[] = {"condition", "rpm", "particles", "time_s", "temperature_rise_K", "std_K", "repeats"};

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  std::size_t start = 0;
  while (start < s.size() && (s[start] == ' ' || s[start] == '\t')) ++start;
  return s.substr(start);
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  std::string field;
  while (std::getline(in, field, ',')) fields.push_back(Trim(field));
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}
}  // namespace

std::string ConditionName(double rpm, int particles) {
  return fmt::format("rpm{:g}_n{}", rpm, particles);
}

double InterpolateLinear(std::span<const double> x, std::span<const double> y, double at, OutsideRange outside) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = std::min(x.size(), y.size());
  if (n == 0 || !std::isfinite(at)) return nan;
  if (at < x[0]) return outside == OutsideRange::kClamp ? y[0] : nan;
  if (at > x[n - 1]) return outside == OutsideRange::kClamp ? y[n - 1] : nan;
  const auto end = x.begin() + static_cast<std::ptrdiff_t>(n);
  const std::size_t hi = static_cast<std::size_t>(std::upper_bound(x.begin(), end, at) - x.begin());
  if (hi >= n) return y[n - 1];  // at == x.back()
  if (hi == 0) return y[0];
  const std::size_t lo = hi - 1;
  const double dx = x[hi] - x[lo];
  if (dx <= 0.0) return y[hi];
  const double w = (at - x[lo]) / dx;
  return y[lo] + w * (y[hi] - y[lo]);
}

std::string ConditionNameProblem(std::string_view name) {
  if (name.empty()) return "a condition name may not be empty";
  if (name == "." || name == "..") return fmt::format("`{}` is no condition name (it names a folder)", name);
  if (name.size() > 255) return fmt::format("a condition name may have at most 255 bytes, not {}", name.size());
  for (const char c : name) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      return fmt::format("condition name `{}` holds a control character (byte {:#04x})", ValidUtf8(name),
                         static_cast<unsigned>(static_cast<unsigned char>(c)));
    if (c == ',' || c == '"' || c == '/' || c == '\\')
      return fmt::format("condition name `{}` holds `{}`, which a curves CSV cell or a folder name cannot", ValidUtf8(name), c);
  }
  return {};
}

std::string ExperimentCurve::Validate() const {
  if (std::string why = ConditionNameProblem(condition); !why.empty()) return why;
  const std::size_t n = time_s.size();
  if (n == 0) return fmt::format("condition {}: no points", condition);
  if (temperature_rise_K.size() != n || std_K.size() != n)
    return fmt::format("condition {}: time_s, temperature_rise_K and std_K differ in length", condition);
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(time_s[k]) || !std::isfinite(temperature_rise_K[k]) || !(std_K[k] >= 0.0))
      return fmt::format("condition {}: point {} is not finite or has a negative std", condition, k);
    if (k > 0 && !(time_s[k] > time_s[k - 1]))
      return fmt::format("condition {}: times must increase (point {}: {} s after {} s)", condition, k, time_s[k],
                         time_s[k - 1]);
  }
  if (repeats < 1) return fmt::format("condition {}: repeats must be >= 1", condition);
  for (const auto& r : repeats_K)
    if (r.size() != n) return fmt::format("condition {}: a repeat has {} points, expected {}", condition, r.size(), n);
  return {};
}

void ExperimentCurve::AggregateRepeats(int ddof_used) {
  if (repeats_K.empty()) return;
  const std::size_t n = repeats_K.front().size();
  const double count = static_cast<double>(repeats_K.size());
  temperature_rise_K.assign(n, 0.0);
  std_K.assign(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    double sum = 0.0;
    for (const auto& r : repeats_K) sum += r[k];
    const double mean = sum / count;
    double squares = 0.0;
    for (const auto& r : repeats_K) squares += (r[k] - mean) * (r[k] - mean);
    temperature_rise_K[k] = mean;
    std_K[k] = count > ddof_used ? std::sqrt(squares / (count - ddof_used)) : 0.0;
  }
  repeats = static_cast<int>(repeats_K.size());
  ddof = ddof_used;
}

std::vector<ExperimentCurve> ReadCurvesCsv(const std::filesystem::path& path) {
  // The paper's five conditions at 1 s over 30 min are 0.5 MB; the bound only stops a wrong path
  // (a recording, a device) from filling the memory.
  constexpr std::uint64_t kMaxCurvesFileBytes = std::uint64_t{256} << 20;
  std::istringstream in(ReadFile(path, kMaxCurvesFileBytes, "curves file"));
  std::vector<ExperimentCurve> curves;
  std::map<std::string, std::size_t> index;
  std::string line;
  int line_no = 0;
  int ddof = 1;
  bool header_seen = false;
  while (std::getline(in, line)) {
    ++line_no;
    line = Trim(line);
    if (line.empty()) continue;
    if (line[0] == '#') {
      if (const auto pos = line.find("ddof="); pos != std::string::npos) {
        // The std's meaning depends on it: 0 (population) or 1 (sample), nothing else.
        const std::string value = line.substr(pos + 5, line.find_first_of(" \t,;", pos + 5) - (pos + 5));
        if (value != "0" && value != "1")
          throw InputError(fmt::format("{}:{}: ddof must be 0 or 1, got `{}`", path.string(), line_no, value));
        ddof = value[0] - '0';
      }
      continue;
    }
    if (!header_seen) {
      // Spreadsheets save CSV with a UTF-8 byte-order mark before the header.
      if (line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
      if (line != kHeader)
        throw InputError(fmt::format("{}:{}: expected the header `{}`, got `{}`", path.string(), line_no, kHeader, line));
      header_seen = true;
      continue;
    }
    const std::vector<std::string> f = SplitCsv(line);
    if (f.size() != 7)
      throw InputError(fmt::format("{}:{}: expected 7 comma-separated fields, got {}", path.string(), line_no, f.size()));
    // Each column within what a drum measurement can be: 1e308 s of time ran a thermal
    // integration for ever, a 1e308 K rise failed every evaluation without a word.
    auto number = [&](int column, double lo, double hi) {
      char* end = nullptr;
      const double v = std::strtod(f[column].c_str(), &end);
      if (f[column].empty() || end != f[column].c_str() + f[column].size() || !std::isfinite(v))
        throw InputError(fmt::format("{}:{}: column `{}`: expected a number, got `{}`", path.string(), line_no,
                                     kColumns[column], f[column]));
      if (v < lo || v > hi)
        throw InputError(fmt::format("{}:{}: column `{}`: {} is outside [{:g}, {:g}]", path.string(), line_no,
                                     kColumns[column], f[column], lo, hi));
      return v;
    };
    constexpr double kMaxTimeS = 1e6;   // the longest run (kMaxDurationS of the drum config)
    constexpr double kMaxRiseK = 1e3;   // steel in a drum; a larger number is no measured rise
    constexpr double kMaxCount = 1e9;
    if (f[0].empty()) throw InputError(fmt::format("{}:{}: column `condition` is empty", path.string(), line_no));
    const double rpm = number(1, 0.0, 1e4);
    const double particles = number(2, -kMaxCount, kMaxCount);
    const double time = number(3, 0.0, kMaxTimeS);
    const double rise = number(4, -kMaxRiseK, kMaxRiseK);
    const double sd = number(5, -kMaxRiseK, kMaxRiseK);
    const double repeats = number(6, -kMaxCount, kMaxCount);
    if (particles < 1 || particles != std::floor(particles))
      throw InputError(fmt::format("{}:{}: column `particles`: expected a positive integer, got `{}`", path.string(),
                                   line_no, f[2]));
    if (repeats < 1 || repeats != std::floor(repeats))
      throw InputError(fmt::format("{}:{}: column `repeats`: expected a positive integer, got `{}`", path.string(),
                                   line_no, f[6]));
    if (sd < 0)
      throw InputError(fmt::format("{}:{}: column `std_K`: expected >= 0, got `{}`", path.string(), line_no, f[5]));
    auto [it, inserted] = index.try_emplace(f[0], curves.size());
    if (inserted) {
      ExperimentCurve c;
      c.condition = f[0];
      c.rpm = rpm;
      c.particles = static_cast<int>(particles);
      c.repeats = static_cast<int>(repeats);
      c.ddof = ddof;
      curves.push_back(std::move(c));
    }
    ExperimentCurve& c = curves[it->second];
    if (c.rpm != rpm || c.particles != static_cast<int>(particles))
      throw InputError(fmt::format("{}:{}: condition `{}` changes rpm or particles within the file", path.string(),
                                   line_no, f[0]));
    if (!c.time_s.empty() && !(time > c.time_s.back()))
      throw InputError(fmt::format("{}:{}: column `time_s`: times of condition `{}` must increase ({} after {})",
                                   path.string(), line_no, f[0], time, c.time_s.back()));
    c.time_s.push_back(time);
    c.temperature_rise_K.push_back(rise);
    c.std_K.push_back(sd);
    c.repeats = std::min(c.repeats, static_cast<int>(repeats));
  }
  if (!header_seen) throw InputError(fmt::format("{}: empty file, expected the header `{}`", path.string(), kHeader));
  return curves;
}

void WriteCurvesCsv(const std::filesystem::path& path, const std::vector<ExperimentCurve>& curves) {
  std::string text;
  const int ddof = curves.empty() ? 1 : curves.front().ddof;
  text += fmt::format("# std ddof={}\n", ddof);
  text += kHeader;
  text += '\n';
  for (const ExperimentCurve& c : curves) {
    if (std::string problem = c.Validate(); !problem.empty())
      throw RuntimeFailure(fmt::format("cannot write {}: {}", path.string(), problem));
    for (std::size_t k = 0; k < c.time_s.size(); ++k) {
      text += fmt::format("{},{:g},{},{:.9g},{:.9g},{:.9g},{}\n", c.condition, c.rpm, c.particles, c.time_s[k],
                          c.temperature_rise_K[k], c.std_K[k], c.repeats);
    }
  }
  WriteFileAtomically(path, text);
}

}  // namespace drumlab
