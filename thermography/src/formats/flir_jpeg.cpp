// FLIR radiometric JPEG (R-JPEG): APP1 "FLIR" chunks carrying one FFF frame (notes §3.1).
#include "drumlab/thermography/readers.h"
#include "drumlab/thermography/writers.h"
#include "fff.h"
#include "formats/format_table.h"
#include "jpeg_segments.h"
#include "single_frame_file.h"
#include "synth_files.h"

namespace drumlab::thermography {

void DecodeFlirJpeg(std::span<const std::uint8_t> bytes, const std::string& name, Frame* frame, bool pixels) {
  // The FFF stream reassembled from the APP1 chunks, per thread and reused from frame to frame.
  thread_local std::vector<std::uint8_t> fff;
  detail::ReassembleFlirApp1(bytes, name, &fff);
  detail::DecodeFffFrame(detail::ByteView(fff, name + " [FFF stream reassembled from APP1]"), frame, pixels);
  frame->source = name;
}

Frame DecodeFlirJpeg(std::span<const std::uint8_t> bytes, const std::string& name, bool pixels) {
  Frame frame;
  DecodeFlirJpeg(bytes, name, &frame, pixels);
  return frame;
}

Frame ReadFlirJpeg(const std::filesystem::path& path) {
  std::vector<std::uint8_t>& bytes = detail::FileBuffer();
  detail::ReadWholeFile(path, &bytes);
  return DecodeFlirJpeg(bytes, path.string());
}

namespace detail {
namespace {

void Decode(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions&, Frame* frame,
            bool pixels) {
  DecodeFlirJpeg(bytes, name, frame, pixels);
}

template <RawEncoding kEncoding>
std::unique_ptr<SynthSink> OpenSynth(const SceneOptions&, const std::filesystem::path& dir) {
  return PerFrameSink(dir, "jpg", [](const std::filesystem::path& p, const Frame& f) { WriteFlirJpeg(p, f, kEncoding); });
}

}  // namespace

FormatSpec FlirJpegFormat() {
  return {
      .name = "flir_jpeg",
      .description = "FLIR radiometric JPEG",
      .extensions = {".jpg", ".jpeg"},
      .matches = [](std::span<const std::uint8_t> head, const std::filesystem::path&) {
        return HasMagic(head, {0xff, 0xd8, 0xff});
      },
      .open = [](const std::filesystem::path& path, const ReadOptions& options) {
        return OpenSingleFrameFile(path, options, Decode, /*has_time_stamp=*/true);
      },
      .fuzz_target = "flir_jpeg",
      .fuzz = [](std::span<const std::uint8_t> data, const std::function<void(const Frame&)>& use) {
        use(DecodeFlirJpeg(data, "fuzz.jpg"));
      },
      .synth = {{"flir-jpeg", OpenSynth<RawEncoding::kLittleEndian>}, {"flir-jpeg-png", OpenSynth<RawEncoding::kPng>}},
  };
}

}  // namespace detail
}  // namespace drumlab::thermography
