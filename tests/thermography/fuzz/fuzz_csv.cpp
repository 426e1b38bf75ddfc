#include <string_view>

#include "drumlab/thermography/readers.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace drumlab::thermography;
  try {
    const Frame f = ParseCsvMatrix(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.csv");
    fuzz::Exercise(f);
  } catch (const drumlab::InputError&) {
  }
  return 0;
}
