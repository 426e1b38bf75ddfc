// Temperature-linear 16-bit TIFF (A700 TemperatureLinear, Duo Pro R exports; notes §2.6, §3.3):
// counts x kelvin per count; pixels decoded by OpenCV/libtiff after the IFD is checked.
#include <cstring>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "drumlab/thermography/synth.h"
#include "drumlab/thermography/writers.h"
#include "formats/format_table.h"
#include "single_frame_file.h"
#include "synth_files.h"
#include "tiff_ifd.h"
#include "tlinear_image.h"

namespace drumlab::thermography::detail {

void DecodeTLinearTiff(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                       Frame* frame, bool pixels) {
  ByteView v(bytes, name);
  StartTLinearFrame(name, options, frame);
  ApplyTLinearText(TiffDescription(v), name, frame);
  if (!pixels) return;
  cv::Mat img;
  try {
    img = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<std::uint8_t*>(bytes.data())),
                       cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    Fail(name, 0, std::string("corrupt image: ") + e.what());
  }
  if (img.empty()) Fail(name, 0, "corrupt or truncated image: OpenCV could not decode it");
  if (img.type() != CV_16UC1)
    Fail(name, 0, "expected a single-channel 16-bit temperature-linear image, got OpenCV type " +
                      std::to_string(img.type()) + " (" + std::to_string(img.channels()) + " channels)");
  frame->width = img.cols;
  frame->height = img.rows;
  frame->counts.resize(frame->pixels());
  for (int y = 0; y < img.rows; ++y)
    std::memcpy(frame->counts.data() + static_cast<std::size_t>(y) * img.cols, img.ptr<std::uint16_t>(y),
                static_cast<std::size_t>(img.cols) * 2);
}

FormatSpec TLinearTiffFormat() {
  return {
      .name = "tiff",
      .description = "temperature-linear 16-bit TIFF",
      .extensions = {".tif", ".tiff"},
      .matches = [](std::span<const std::uint8_t> head, const std::filesystem::path&) { return IsTiffHead(head); },
      .open = [](const std::filesystem::path& path, const ReadOptions& options) {
        // Through the signature check both TLinear formats share (its message on a damaged one).
        return OpenSingleFrameFile(path, options, DecodeSignedTLinearImage, /*has_time_stamp=*/true);
      },
      .fuzz_target = "tlinear_tiff",
      .fuzz = [](std::span<const std::uint8_t> data, const std::function<void(const Frame&)>& use) {
        use(DecodeTLinearImage(data, "fuzz.tiff"));
      },
      .synth = {{"tiff",
                 [](const SceneOptions& s, const std::filesystem::path& dir) {
                   const double kpc = s.tlinear_kelvin_per_count;
                   return PerFrameSink(dir, "tiff", [kpc](const std::filesystem::path& p, const Frame& f) {
                     WriteTLinearTiff(p, ToTemperatureLinear(f, kpc));
                   });
                 }}},
  };
}

}  // namespace drumlab::thermography::detail
