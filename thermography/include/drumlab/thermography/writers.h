// Writers for every format the readers accept, so synthetic recordings exercise the real readers.
#ifndef DRUMLAB_THERMOGRAPHY_WRITERS_H_
#define DRUMLAB_THERMOGRAPHY_WRITERS_H_

#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "drumlab/thermography/frame.h"

namespace drumlab::thermography {

enum class RawEncoding {
  kLittleEndian,  // 16-bit LE after the 32-byte RawData header (SC660 JPEG, SEQ)
  kPng,           // 16-bit grey PNG with byte-swapped samples (FLIR ONE, T640)
  kJpegLs,        // JPEG-LS (CharLS), lossless here (CSQ)
};

// Radiometric JPEG: APP1 "FLIR" chunks carrying an FFF (big-endian header, like the SC660) with
// CameraInfo, MeasurementInfo and RawData, followed by an 8-bit visible rendering.
// `frame` must be kRadiometric with camera info.
void WriteFlirJpeg(const std::filesystem::path& path, const Frame& frame,
                   RawEncoding encoding = RawEncoding::kLittleEndian);
std::string EncodeFlirJpeg(const Frame& frame, RawEncoding encoding = RawEncoding::kLittleEndian);
// SEQ: little-endian FFF frames concatenated ("ResearchIR" style). CSQ: "FFF\0RTP" frames with
// JPEG-LS RawData (version 101).
void WriteSeq(const std::filesystem::path& path, std::span<const Frame> frames);
void WriteCsq(const std::filesystem::path& path, std::span<const Frame> frames);

// Temperature-linear 16-bit images: counts = round(T / kelvin_per_count). The camera info and time
// stamp (when present) travel as JSON in TIFF ImageDescription / PNG tEXt "drumlab", so the reader
// knows the camera's stated settings. `frame` must be kTemperatureLinear.
void WriteTLinearTiff(const std::filesystem::path& path, const Frame& frame);
void WriteTLinearPng(const std::filesystem::path& path, const Frame& frame);

struct CsvWriteOptions {
  char separator = ',';
  bool decimal_comma = false;  // requires separator ';'
  bool celsius = true;         // FLIR exports are in degrees Celsius
  int decimals = 3;
};
// A matrix of temperatures, one image row per line. `kelvin` has width*height values.
void WriteCsvMatrix(const std::filesystem::path& path, int width, int height,
                    std::span<const float> kelvin, const CsvWriteOptions& options = {});

}  // namespace drumlab::thermography

#endif  // DRUMLAB_THERMOGRAPHY_WRITERS_H_
