// The numbers of a CSV matrix export: one line's values parsed in one pass, each equal to what
// std::from_chars gives (plain decimals by the exact fast path mantissa / 10^k, exponents and
// long mantissas by from_chars itself).
#ifndef DRUMLAB_THERMOGRAPHY_SRC_CSV_NUMBERS_H_
#define DRUMLAB_THERMOGRAPHY_SRC_CSV_NUMBERS_H_

#include <cstddef>
#include <cstdint>

namespace drumlab::thermography::detail {

// Temperatures a camera export can hold: above absolute zero and below what any radiometer
// reads; anything else is a unit mistake or a corrupt value, and 1e308 would overflow the float.
constexpr double kMaxCsvKelvin = 1e4;

// One line's values into dst (room for (end - line) / 2 + 1 of them). Returns how many, or the
// start of the first field that is not a number in *bad; *unphysical says when that field is a
// number outside (0, kMaxCsvKelvin) K. *end must be readable and '\n' or '\r': no scan here
// checks for the end, every one stops at that byte.
std::size_t ParseCsvRow(const char* line, const char* end, char sep, double offset, float* dst, const char** bad,
                        bool* unphysical);

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_CSV_NUMBERS_H_
