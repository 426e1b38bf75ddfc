// One libFuzzer target per row of the format table: fuzz_thermography_<DRUMLAB_FUZZ_TARGET> runs
// that row's fuzz body (decode the input as the format) and measures every frame it yields.
#include <cstdio>
#include <cstdlib>

#include "formats/format_table.h"
#include "fuzz_common.h"

namespace {

const drumlab::thermography::detail::FormatSpec& Format() {
  static const auto* const format = drumlab::thermography::detail::FindFuzzTarget(DRUMLAB_FUZZ_TARGET);
  if (!format) {
    std::fprintf(stderr, "no format with fuzz target '%s' in the format table\n", DRUMLAB_FUZZ_TARGET);
    std::abort();
  }
  return *format;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace drumlab::thermography;
  try {
    Format().fuzz({data, size}, [](const Frame& f) { fuzz::Exercise(f); });
  } catch (const drumlab::InputError&) {
  }
  return 0;
}
