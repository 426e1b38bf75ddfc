// Paths of the real FLIR sample files beside the project (../shared/data/flir) and helpers.
#ifndef DRUMLAB_TESTS_THERMOGRAPHY_TEST_DATA_H_
#define DRUMLAB_TESTS_THERMOGRAPHY_TEST_DATA_H_

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <unistd.h>
#include <fstream>
#include <string>
#include <vector>

namespace drumlab::thermography::testing {

inline std::filesystem::path FlirDir() { return std::filesystem::path(DRUMLAB_SHARED_DIR) / "data" / "flir"; }
inline std::filesystem::path Sample(const std::string& name) { return FlirDir() / name; }
inline bool HaveSample(const std::string& name) { return std::filesystem::exists(Sample(name)); }

inline std::vector<std::uint8_t> Bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

inline std::vector<float> Floats(const std::filesystem::path& p) {
  const auto b = Bytes(p);
  std::vector<float> f(b.size() / 4);
  std::memcpy(f.data(), b.data(), f.size() * 4);
  return f;
}

// Per process: ctest -j runs the tests of one file in parallel processes that use the same names.
inline std::filesystem::path TempDir(const std::string& name) {
  auto d = std::filesystem::path(DRUMLAB_BINARY_DIR) / "test-tmp" / "thermography" /
           (name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

}  // namespace drumlab::thermography::testing

#define DRUMLAB_REQUIRE_SAMPLE(name) \
  if (!::drumlab::thermography::testing::HaveSample(name)) GTEST_SKIP() << "sample file " << name << " not present"

#endif  // DRUMLAB_TESTS_THERMOGRAPHY_TEST_DATA_H_
