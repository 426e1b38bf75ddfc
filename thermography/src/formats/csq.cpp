// FLIR CSQ: "FFF\0RTP" frames with JPEG-LS RawData decoded by CharLS (notes §1.5, §3.2), walked
// by MultiFrameFile (multi_frame_file.cpp).
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/writers.h"
#include "fff.h"
#include "formats/format_table.h"
#include "multi_frame_source.h"
#include "single_frame_file.h"
#include "synth_files.h"

namespace drumlab::thermography::detail {

FormatSpec CsqFormat() {
  return {
      .name = "csq",
      .description = "FLIR CSQ sequence",
      .extensions = {".csq"},
      .matches = [](std::span<const std::uint8_t> head, const std::filesystem::path&) { return IsCsqHead(head); },
      .open = OpenMultiFrameFile,
      .fuzz_target = "csq",
      .fuzz = [](std::span<const std::uint8_t> data, const std::function<void(const Frame&)>& use) {
        FuzzMultiFrameFile(data, "fuzz.csq", use);
      },
      .synth = {{"csq",
                 [](const SceneOptions&, const std::filesystem::path& dir) {
                   return StreamSink(dir, "recording.csq", [](const Frame& f) {
                     std::string fr = EncodeFffFrame(f, "RTP", 101, false, RawEncoding::kJpegLs);
                     fr.resize((fr.size() + 7) / 8 * 8, '\0');  // zero padding after the EOI, as the T1030sc writes
                     return fr;
                   });
                 }}},
  };
}

}  // namespace drumlab::thermography::detail
