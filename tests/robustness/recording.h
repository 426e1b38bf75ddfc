// A small camera recording the command-line tests import: seven 24 x 24 CSV frames at 0, 300, ...
// 1800 s (times from the file names), warming from 20 °C. Made by the test, so it does not
// depend on the shipped data.
#ifndef DRUMLAB_TESTS_ROBUSTNESS_RECORDING_H_
#define DRUMLAB_TESTS_ROBUSTNESS_RECORDING_H_

#include <cstdio>
#include <filesystem>
#include <vector>

#include "drumlab/thermography/writers.h"

namespace drumlab::testing {

inline std::filesystem::path MakeCsvRecording(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  for (int k = 0; k <= 6; ++k) {
    std::vector<float> kelvin(24 * 24);
    for (std::size_t i = 0; i < kelvin.size(); ++i) kelvin[i] = 293.15f + 0.1f * k + 0.001f * static_cast<float>(i);
    char name[32];
    std::snprintf(name, sizeof name, "shot_%04d.csv", 300 * k);
    thermography::WriteCsvMatrix(dir / name, 24, 24, kelvin);
  }
  return dir;
}

}  // namespace drumlab::testing

#endif  // DRUMLAB_TESTS_ROBUSTNESS_RECORDING_H_
