// FLIR SEQ: concatenated little-endian FFF frames with 16-bit raw counts (notes §3.2), walked by
// MultiFrameFile (multi_frame_file.cpp).
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/writers.h"
#include "fff.h"
#include "formats/format_table.h"
#include "multi_frame_source.h"
#include "single_frame_file.h"
#include "synth_files.h"

namespace drumlab::thermography::detail {

FormatSpec SeqFormat() {
  return {
      .name = "seq",
      .description = "FLIR SEQ sequence",
      .extensions = {".seq"},
      // A frame that is not "FFF\0RTP" (CSQ): ResearchIR, camera-recorded SEQ.
      .matches = [](std::span<const std::uint8_t> head, const std::filesystem::path&) {
        return HasMagic(head, {'F', 'F', 'F', 0}) && !IsCsqHead(head);
      },
      .open = OpenMultiFrameFile,
      .fuzz_target = "seq",
      .fuzz = [](std::span<const std::uint8_t> data, const std::function<void(const Frame&)>& use) {
        FuzzMultiFrameFile(data, "fuzz.seq", use);
      },
      .synth = {{"seq",
                 [](const SceneOptions&, const std::filesystem::path& dir) {
                   return StreamSink(dir, "recording.seq", [](const Frame& f) {
                     return EncodeFffFrame(f, "drumlab", 100, false, RawEncoding::kLittleEndian);
                   });
                 }}},
  };
}

}  // namespace drumlab::thermography::detail
