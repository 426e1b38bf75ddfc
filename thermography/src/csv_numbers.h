// The numbers of a CSV matrix export: one line's values parsed in one pass, each equal to what
// std::from_chars gives (plain decimals by the exact fast path mantissa / 10^k, exponents and
// long mantissas by from_chars itself). Inline: the matrix parser's loop calls it once a line.
#ifndef DRUMLAB_THERMOGRAPHY_SRC_CSV_NUMBERS_H_
#define DRUMLAB_THERMOGRAPHY_SRC_CSV_NUMBERS_H_

#include <algorithm>
#include <charconv>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

namespace drumlab::thermography::detail {

// Temperatures a camera export can hold: above absolute zero and below what any radiometer
// reads; anything else is a unit mistake or a corrupt value, and 1e308 would overflow the float.
inline constexpr double kMaxCsvKelvin = 1e4;

inline constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                             1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

// Appends the digits at p to `mantissa` (stops at the line's terminator). Byte by byte on
// purpose: the branch predictor learns an export's fixed digit counts, so the scan runs ahead
// without waiting for each load (a word-wise scan makes every field's end depend on a load and
// was slower).
struct Digits {
  const char* end;
  std::uint64_t mantissa;
};
inline Digits ScanDigits(const char* p, std::uint64_t mantissa) {
  for (; static_cast<unsigned>(*p - '0') < 10; ++p) mantissa = mantissa * 10 + static_cast<unsigned>(*p - '0');
  return {p, mantissa};
}

// [-]digits[.digits] (or `decimal` for the point) with at most 19 digits whose integer mantissa
// is below 2^53 and at most 22 of them after the point: mantissa / 10^k is then one correctly
// rounded division of two exact doubles, the same double std::from_chars gives (Clinger's fast
// path). `end` nullptr where from_chars has to decide (exponents, inf/nan, long mantissas, no
// digits).
struct Number {
  const char* end;
  double value;
};
inline Number ParsePlainDecimal(const char* p, char decimal) {
  const bool negative = *p == '-';
  if (negative) ++p;
  Digits d = ScanDigits(p, 0);
  std::ptrdiff_t digits = d.end - p, fraction = 0;
  if (*d.end == '.' || *d.end == decimal) {
    const char* const point = d.end + 1;
    d = ScanDigits(point, d.mantissa);
    fraction = d.end - point;
    digits += fraction;
  }
  // 1..15 digits (one compare, the usual case) cannot reach 2^53; otherwise check the limits.
  if (static_cast<std::uint64_t>(digits - 1) >= 15 &&
      (digits == 0 || digits > 19 || fraction > 22 || d.mantissa > (std::uint64_t{1} << 53)))
    return {nullptr, 0};
  if ((*d.end | 0x20) == 'e') return {nullptr, 0};
  const double v = static_cast<double>(d.mantissa) / kPow10[fraction];
  return {d.end, negative ? -v : v};
}

// Rare forms (exponents, long mantissas, inf/nan): std::from_chars on the field as written; the
// caller's range check refuses inf and nan.
inline Number ParseWithFromChars(const char* p, const char* end, char sep, char decimal) {
  const char* f_end = static_cast<const char*>(std::memchr(p, sep, static_cast<std::size_t>(end - p)));
  if (!f_end) f_end = end;
  while (f_end > p && (f_end[-1] == ' ' || f_end[-1] == '"')) --f_end;
  std::string token(p, f_end);
  std::replace(token.begin(), token.end(), decimal, '.');
  double value = 0;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (ec != std::errc() || ptr != token.data() + token.size()) return {nullptr, 0};
  return {f_end, value};
}


// One line's values into dst (room for (end - line) / 2 + 1 of them). Returns how many, or the
// start of the first field that is not a number in *bad; *unphysical says when that field is a
// number outside (0, kMaxCsvKelvin) K. *end must be readable and '\n' or '\r': no scan here
// checks for the end, every one stops at that byte.
inline std::size_t ParseCsvRow(const char* line, const char* end, char sep, double offset, float* dst, const char** bad,
                        bool* unphysical) {
  const char decimal = sep == ',' ? '.' : ',';  // decimal commas only where ',' does not separate
  std::size_t n = 0;
  const char* p = line;
  // Blanks and quotes around values: both sort at or below '"', digits and signs above it, so
  // one compare skips the skipping loops for the usual unquoted value.
  auto blank_or_quote = [](char c) { return c == ' ' || c == '"'; };
  for (;;) {
    if (static_cast<unsigned char>(*p) <= '"')
      while (blank_or_quote(*p)) ++p;
    if (p == end) return n;  // trailing separator (or a line of quotes only)
    const char* const field = p;
    if (*p == sep) break;
    if (*p == '+') ++p;
    Number v = ParsePlainDecimal(p, decimal);
    if (!v.end) v = ParseWithFromChars(p, end, sep, decimal);
    const char* q = v.end;
    if (!q) {
      *bad = field;
      return n;
    }
    if (static_cast<unsigned char>(*q) <= '"')
      while (blank_or_quote(*q)) ++q;
    if (q != end && *q != sep) {
      *bad = field;
      return n;
    }
    const double kelvin = v.value + offset;
    if (!(kelvin > 0.0 && kelvin < kMaxCsvKelvin)) {
      *bad = field;
      *unphysical = true;
      return n;
    }
    dst[n++] = static_cast<float>(kelvin);
    if (q == end) return n;
    p = q + 1;
  }
  *bad = p;  // an empty field before a separator
  return n;
}


}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_CSV_NUMBERS_H_
