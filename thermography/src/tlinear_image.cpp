#include "tlinear_image.h"

#include "bytes.h"
#include "metadata.h"
#include "single_frame_file.h"

namespace drumlab::thermography {

namespace detail {

bool IsTiffHead(std::span<const std::uint8_t> b) { return HasMagic(b, {'I', 'I', 42, 0}) || HasMagic(b, {'M', 'M', 0, 42}); }
bool IsPngHead(std::span<const std::uint8_t> b) { return HasMagic(b, {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'}); }

void StartTLinearFrame(const std::string& name, const ReadOptions& options, Frame* frame) {
  ResetFrame(frame, name, PixelKind::kTemperatureLinear);
  frame->kelvin_per_count = options.tlinear_kelvin_per_count;
}

void ApplyTLinearText(const std::string& text, const std::string& name, Frame* frame) {
  if (text.find(kTLinearMetadataKey) != std::string::npos) DecodeTLinearMetadata(text, name, frame);
}

void DecodeSignedTLinearImage(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                              Frame* frame, bool pixels) {
  DecodeTLinearImage(bytes, name, options, frame, pixels);
}

}  // namespace detail

void DecodeTLinearImage(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                        Frame* frame, bool pixels) {
  if (detail::IsPngHead(bytes)) return detail::DecodeTLinearPng(bytes, name, options, frame, pixels);
  if (detail::IsTiffHead(bytes)) return detail::DecodeTLinearTiff(bytes, name, options, frame, pixels);
  detail::StartTLinearFrame(name, options, frame);
  detail::Fail(name, 0, "expected a TIFF (II*\\0 / MM\\0*) or PNG signature");
}

Frame DecodeTLinearImage(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                         bool pixels) {
  Frame frame;
  DecodeTLinearImage(bytes, name, options, &frame, pixels);
  return frame;
}

Frame ReadTLinearImage(const std::filesystem::path& path, const ReadOptions& options) {
  std::vector<std::uint8_t>& bytes = detail::FileBuffer();
  detail::ReadWholeFile(path, &bytes);
  return DecodeTLinearImage(bytes, path.string(), options);
}

}  // namespace drumlab::thermography
