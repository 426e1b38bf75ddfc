// Bounds-checked little/big-endian reads over a byte buffer. Every failure names the file, the
// absolute byte offset and what was expected, so a truncated or corrupt file never crashes.
#ifndef DRUMLAB_THERMOGRAPHY_SRC_BYTES_H_
#define DRUMLAB_THERMOGRAPHY_SRC_BYTES_H_

#include <cstdint>
#include <cstring>
#include <span>
#include <string>

#include "drumlab/core/errors.h"

namespace drumlab::thermography::detail {

[[noreturn]] inline void Fail(const std::string& file, std::uint64_t offset, const std::string& what) {
  throw InputError(file + ": offset " + std::to_string(offset) + ": " + what);
}

class ByteView {
 public:
  // `base` is the absolute file offset of data[0] (for messages only).
  ByteView(std::span<const std::uint8_t> data, std::string file, std::uint64_t base = 0,
           bool big_endian = false)
      : data_(data), file_(std::move(file)), base_(base), big_endian_(big_endian) {}

  std::size_t size() const { return data_.size(); }
  const std::uint8_t* data() const { return data_.data(); }
  const std::string& file() const { return file_; }
  std::uint64_t base() const { return base_; }
  bool big_endian() const { return big_endian_; }
  void set_big_endian(bool b) { big_endian_ = b; }

  void Require(std::size_t offset, std::size_t n, const char* what) const {
    if (offset > data_.size() || n > data_.size() - offset)
      Fail(file_, base_ + offset,
           std::string("truncated: expected ") + std::to_string(n) + " bytes of " + what + ", only " +
               std::to_string(offset > data_.size() ? 0 : data_.size() - offset) + " available");
  }
  ByteView Sub(std::size_t offset, std::size_t n, const char* what) const {
    Require(offset, n, what);
    return ByteView(data_.subspan(offset, n), file_, base_ + offset, big_endian_);
  }
  std::uint8_t U8(std::size_t off, const char* what) const {
    Require(off, 1, what);
    return data_[off];
  }
  std::uint16_t U16(std::size_t off, const char* what) const {
    Require(off, 2, what);
    const std::uint8_t* p = data_.data() + off;
    return big_endian_ ? static_cast<std::uint16_t>(p[0] << 8 | p[1])
                       : static_cast<std::uint16_t>(p[1] << 8 | p[0]);
  }
  std::uint32_t U32(std::size_t off, const char* what) const {
    Require(off, 4, what);
    const std::uint8_t* p = data_.data() + off;
    return big_endian_ ? (std::uint32_t{p[0]} << 24 | std::uint32_t{p[1]} << 16 | std::uint32_t{p[2]} << 8 | p[3])
                       : (std::uint32_t{p[3]} << 24 | std::uint32_t{p[2]} << 16 | std::uint32_t{p[1]} << 8 | p[0]);
  }
  std::int32_t I32(std::size_t off, const char* what) const { return static_cast<std::int32_t>(U32(off, what)); }
  std::int16_t I16(std::size_t off, const char* what) const { return static_cast<std::int16_t>(U16(off, what)); }
  float F32(std::size_t off, const char* what) const {
    const std::uint32_t u = U32(off, what);
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
  // NUL-terminated string in a fixed field (trailing NULs dropped).
  std::string Str(std::size_t off, std::size_t n, const char* what) const {
    Require(off, n, what);
    std::size_t len = 0;
    while (len < n && data_[off + len] != 0) ++len;
    return std::string(reinterpret_cast<const char*>(data_.data() + off), len);
  }

 private:
  std::span<const std::uint8_t> data_;
  std::string file_;
  std::uint64_t base_ = 0;
  bool big_endian_ = false;
};

// Little-endian append helpers for the writers.
inline void PutU16(std::string& s, std::size_t off, std::uint16_t v, bool be = false) {
  if (s.size() < off + 2) s.resize(off + 2, '\0');
  s[off + (be ? 1 : 0)] = static_cast<char>(v & 0xff);
  s[off + (be ? 0 : 1)] = static_cast<char>(v >> 8);
}
inline void PutU32(std::string& s, std::size_t off, std::uint32_t v, bool be = false) {
  if (s.size() < off + 4) s.resize(off + 4, '\0');
  for (int i = 0; i < 4; ++i) s[off + (be ? 3 - i : i)] = static_cast<char>((v >> (8 * i)) & 0xff);
}
inline void PutF32(std::string& s, std::size_t off, float f, bool be = false) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  PutU32(s, off, u, be);
}
inline void PutStr(std::string& s, std::size_t off, const std::string& v, std::size_t n) {
  if (s.size() < off + n) s.resize(off + n, '\0');
  for (std::size_t i = 0; i < n; ++i) s[off + i] = i < v.size() ? v[i] : '\0';
}

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_BYTES_H_
