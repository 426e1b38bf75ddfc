#include "drumlab/core/record.h"

#include <cctype>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "drumlab/core/errors.h"
#include "drumlab/core/files.h"

namespace drumlab::record::internal {

namespace {

// What a JSON value is, for "expected ..., got ...": its type and, when short, the value itself.
std::string Describe(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null: return "null";
    case nlohmann::json::value_t::boolean: return fmt::format("a boolean ({})", j.get<bool>());
    case nlohmann::json::value_t::string: {
      const std::string s = j.get<std::string>();
      return s.size() <= 40 ? fmt::format("a string (\"{}\")", s) : "a string";
    }
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
    case nlohmann::json::value_t::number_float: return fmt::format("a number ({})", j.dump());
    case nlohmann::json::value_t::object: return "an object";
    case nlohmann::json::value_t::array: return "a list";
    default: return "a binary value";
  }
}

bool PlainKey(std::string_view key) {
  if (key.empty()) return false;
  for (char c : key)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  return true;
}

std::string Where(std::string_view source, const std::string& path) {
  return path.empty() ? std::string(source) : fmt::format("{}: {}", source, path);
}

}  // namespace

std::string JoinKey(const std::string& path, std::string_view key) {
  // A key such as "convection.h_W_m2K" or a condition name with odd bytes is quoted, so the path
  // stays unambiguous.
  if (!PlainKey(key)) return fmt::format("{}[{}]", path, nlohmann::json(std::string(key)).dump(-1, ' ', false,
                                                                                           nlohmann::json::error_handler_t::replace));
  return path.empty() ? std::string(key) : fmt::format("{}.{}", path, key);
}

std::string JoinIndex(const std::string& path, std::size_t index) { return fmt::format("{}[{}]", path, index); }

void Mismatch(std::string_view source, const std::string& path, std::string_view expected, const nlohmann::json& got) {
  throw InputError(fmt::format("{}: expected {}, got {}", Where(source, path), expected, Describe(got)));
}

void Missing(std::string_view source, const std::string& path) {
  throw InputError(fmt::format("{}: missing", Where(source, path)));
}

void Ragged(std::string_view source, const std::string& path) {
  throw InputError(fmt::format("{}: present in some rows of the list only", Where(source, path)));
}

nlohmann::json ParseFile(const std::filesystem::path& path) {
  const std::string text = ReadFile(path, kMaxReadFileBytes, "JSON file");
  return ParseJson(text, path.string());
}

void WriteFile(const std::filesystem::path& path, const nlohmann::json& json) { WriteJsonAtomically(path, json); }

nlohmann::json Number(double value) {
  if (!std::isfinite(value)) return nullptr;
  return value;
}

double ReadDouble(const nlohmann::json& j, std::string_view source, const std::string& path) {
  if (j.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (!j.is_number()) Mismatch(source, path, "a number", j);
  return j.get<double>();
}

std::int64_t ReadInteger(const nlohmann::json& j, std::string_view source, const std::string& path, std::int64_t lo,
                         std::int64_t hi) {
  if (j.is_number_unsigned() && j.get<std::uint64_t>() > static_cast<std::uint64_t>(hi))
    Mismatch(source, path, fmt::format("an integer in [{}, {}]", lo, hi), j);
  if (!j.is_number_integer()) Mismatch(source, path, "an integer", j);
  const std::int64_t v = j.get<std::int64_t>();
  if (v < lo || v > hi) Mismatch(source, path, fmt::format("an integer in [{}, {}]", lo, hi), j);
  return v;
}

std::uint64_t ReadUnsigned(const nlohmann::json& j, std::string_view source, const std::string& path) {
  if (!j.is_number_integer() || (!j.is_number_unsigned() && j.get<std::int64_t>() < 0))
    Mismatch(source, path, "a non-negative integer", j);
  return j.get<std::uint64_t>();
}

}  // namespace drumlab::record::internal
