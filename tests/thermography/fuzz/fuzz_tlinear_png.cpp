#include "drumlab/thermography/readers.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace drumlab::thermography;
  try {
    const Frame f = DecodeTLinearImage({data, size}, "fuzz.png");
    fuzz::Exercise(f);
  } catch (const drumlab::InputError&) {
  }
  return 0;
}
