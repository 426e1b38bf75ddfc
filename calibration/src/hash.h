// FNV-1a, 64 bit: a stable hash of parameter sets for the evaluation cache (not cryptographic;
// a hit is always confirmed by comparing the stored parameters).
#ifndef DRUMLAB_CALIBRATION_SRC_HASH_H_
#define DRUMLAB_CALIBRATION_SRC_HASH_H_

#include <cstdint>
#include <cstring>
#include <string_view>
#include <vector>

namespace drumlab::calibration {

class Fnv1a {
 public:
  void AddBytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      value_ ^= p[i];
      value_ *= 0x100000001b3ULL;
    }
  }
  void Add(std::string_view s) {
    AddBytes(s.data(), s.size());
    const unsigned char end = 0xff;  // separates consecutive strings
    AddBytes(&end, 1);
  }
  void Add(double x) {
    if (x == 0.0) x = 0.0;  // -0 and +0 are the same point
    std::uint64_t bits = 0;
    std::memcpy(&bits, &x, sizeof bits);
    AddBytes(&bits, sizeof bits);
  }
  void Add(std::int64_t x) { AddBytes(&x, sizeof x); }
  void Add(const std::vector<double>& xs) {
    Add(static_cast<std::int64_t>(xs.size()));
    for (double x : xs) Add(x);
  }
  std::uint64_t value() const { return value_; }

 private:
  std::uint64_t value_ = 0xcbf29ce484222325ULL;
};

}  // namespace drumlab::calibration

#endif  // DRUMLAB_CALIBRATION_SRC_HASH_H_
