#include "conditions.h"

#include <cstdlib>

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

}  // namespace drumlab::reports::internal
