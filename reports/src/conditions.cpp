#include "conditions.h"

#include <algorithm>
#include <cstdlib>
#include <string_view>
#include <utility>

#include <fmt/format.h>

#include "drumlab/core/curves.h"

namespace drumlab::reports::internal {

std::string ConditionLabel(const std::string& condition) {
  // Parse "rpm<speed>_n<count>", then accept it only if ConditionName writes it back the same
  // way, so "rpm15_n600_b" or "rpm015_n600" keep their own name.
  if (condition.rfind("rpm", 0) != 0) return condition;
  const std::size_t n_at = condition.find("_n", 3);
  if (n_at == std::string::npos) return condition;
  const std::string speed = condition.substr(3, n_at - 3);
  const std::string count = condition.substr(n_at + 2);
  char* end = nullptr;
  const double rpm = std::strtod(speed.c_str(), &end);
  if (speed.empty() || *end != '\0') return condition;
  const long particles = std::strtol(count.c_str(), &end, 10);
  if (count.empty() || *end != '\0' || particles <= 0 || particles > 1'000'000'000) return condition;
  if (ConditionName(rpm, static_cast<int>(particles)) != condition) return condition;
  return fmt::format("{:g} rpm, {} particle{}", rpm, particles, particles == 1 ? "" : "s");
}

std::string WithConditionLabels(std::string text, const std::vector<std::string>& conditions) {
  // Longest names first, so "rpm35_n60" never replaces the start of "rpm35_n600".
  std::vector<std::string> names = conditions;
  std::sort(names.begin(), names.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
  for (const std::string& name : names) {
    const std::string label = ConditionLabel(name);
    if (name.empty() || label == name) continue;
    for (std::size_t at = text.find(name); at != std::string::npos; at = text.find(name, at + label.size()))
      text.replace(at, name.size(), label);
  }
  return text;
}

std::string ParameterLabel(const std::string& name) {
  if (name == "lambda") return "λ";
  if (name.rfind("lambda_", 0) == 0) return "λ (" + ConditionLabel(name.substr(7)) + ")";
  return name;
}

std::string ParameterUnit(const std::string& name) {
  // Longest suffixes first: "_W_m2K" before "_K".
  static constexpr std::pair<std::string_view, std::string_view> kSuffixes[] = {
      {"_W_m2K", "W/(m² K)"}, {"_W_mK", "W/(m K)"}, {"_J_K", "J/K"}, {"_W_K", "W/K"}, {"_m2_s", "m²/s"},
      {"_K_per_h", "K/h"},    {"_per_K", "1/K"},    {"_rpm", "rev/min"}, {"_deg", "deg"}, {"_kg", "kg"},
      {"_Pa", "Pa"},          {"_W", "W"},          {"_J", "J"},         {"_m", "m"},     {"_s", "s"},
      {"_K", "K"}};
  const std::string_view n = name;
  for (const auto& [suffix, unit] : kSuffixes)
    if (n.size() > suffix.size() && n.substr(n.size() - suffix.size()) == suffix) return std::string(unit);
  return "-";
}

}  // namespace drumlab::reports::internal
