#include "drumlab/thermography/readers.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace drumlab::thermography;
  try {
    const MultiFrameFile m = MultiFrameFile::FromBuffer(std::vector<std::uint8_t>(data, data + size), "fuzz.csq");
    Frame f;
    for (std::size_t i = 0; i < m.size() && i < 4; ++i) {
      m.Read(i, &f);
      fuzz::Exercise(f);
    }
  } catch (const drumlab::InputError&) {
  }
  return 0;
}
