// Temperature-linear 16-bit greyscale PNG: counts x kelvin per count, decoded by the own PNG
// reader (png16.cpp).
#include "drumlab/thermography/synth.h"
#include "drumlab/thermography/writers.h"
#include "formats/format_table.h"
#include "png16.h"
#include "single_frame_file.h"
#include "synth_files.h"
#include "tlinear_image.h"

namespace drumlab::thermography::detail {

void DecodeTLinearPng(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                      Frame* frame, bool pixels) {
  ByteView v(bytes, name);
  StartTLinearFrame(name, options, frame);
  const PngInfo info = pixels ? DecodePng16(v, kMaxPixels, PngSampleOrder::kBigEndian, &frame->counts, "drumlab")
                              : ParsePng16(v, kMaxPixels, "drumlab");
  frame->width = info.width;
  frame->height = info.height;
  ApplyTLinearText(info.text, name, frame);
}

FormatSpec TLinearPngFormat() {
  return {
      .name = "png",
      .description = "temperature-linear 16-bit PNG",
      .extensions = {".png"},
      .matches = [](std::span<const std::uint8_t> head, const std::filesystem::path&) {
        return HasMagic(head, {0x89, 'P', 'N', 'G'});
      },
      .open = [](const std::filesystem::path& path, const ReadOptions& options) {
        // Through the signature check both TLinear formats share (its message on a damaged one).
        return OpenSingleFrameFile(path, options, DecodeSignedTLinearImage, /*has_time_stamp=*/true);
      },
      .fuzz_target = "tlinear_png",
      .fuzz = [](std::span<const std::uint8_t> data, const std::function<void(const Frame&)>& use) {
        use(DecodeTLinearImage(data, "fuzz.png"));
      },
      .synth = {{"png",
                 [](const SceneOptions& s, const std::filesystem::path& dir) {
                   const double kpc = s.tlinear_kelvin_per_count;
                   return PerFrameSink(dir, "png", [kpc](const std::filesystem::path& p, const Frame& f) {
                     WriteTLinearPng(p, ToTemperatureLinear(f, kpc));
                   });
                 }}},
  };
}

}  // namespace drumlab::thermography::detail
