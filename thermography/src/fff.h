// FLIR File Format (FFF) records shared by the JPEG, SEQ and CSQ readers and writers
// (layout: thermography-notes §3.1; exiftool FLIR.pm ProcessFLIR; MDSplus fff.h).
#ifndef DRUMLAB_THERMOGRAPHY_SRC_FFF_H_
#define DRUMLAB_THERMOGRAPHY_SRC_FFF_H_

#include <cstdint>
#include <string>
#include <vector>

#include "bytes.h"
#include "drumlab/thermography/frame.h"
#include "drumlab/thermography/writers.h"

namespace drumlab::thermography::detail {

inline constexpr std::size_t kFffHeaderSize = 64;
inline constexpr std::size_t kFffEntrySize = 32;
inline constexpr std::size_t kCameraInfoSize = 0x9ac;  // 2476 B, as the SC660 and T1030sc write it

enum FffRecordType : std::uint16_t {
  kRawData = 0x01,
  kCameraInfo = 0x20,
  kMeasurementInfo = 0x21,
  kPaletteInfo = 0x22,
};

struct FffEntry {
  std::uint16_t type = 0;
  std::uint16_t subtype = 0;
  std::uint32_t version = 0;
  std::uint32_t id = 0;
  std::uint32_t offset = 0;  // from the frame start
  std::uint32_t length = 0;
};

struct FffHeader {
  bool big_endian = false;
  std::string origin;
  std::uint32_t version = 0;
  std::vector<FffEntry> entries;  // used entries only (type != 0)
  std::uint64_t extent = 0;       // end of the last record, from the frame start
};

// Validates magic, version (100..199 in one byte order), directory and every used record against
// `v.size()` bytes available from the frame start. Returns false with the reason in `why` (and
// the absolute offset in `why_offset`) instead of throwing, so the SEQ walker can reject a spurious
// "FFF\0" inside pixel data.
// `v` must hold the header and directory; records are checked against `available` bytes from the
// frame start (v.size() when 0). `file_ends_with_eoi`: the last frame of a CSQ may lose the zero
// padding after its JPEG-LS end-of-image marker (SampleCSQ.csq: 4 bytes); a RawData record that
// overruns the end by at most 16 bytes is then clamped instead of rejected.
bool TryParseFffHeader(const ByteView& v, FffHeader* header, std::string* why, std::uint64_t* why_offset,
                       std::uint64_t available = 0, bool file_ends_with_eoi = false);
FffHeader ParseFffHeader(const ByteView& v, bool file_ends_with_eoi = false);  // throws InputError

CameraInfo ParseCameraInfo(const ByteView& record);
std::vector<MeasurementTool> ParseMeasurementInfo(const ByteView& record);
// Decodes a RawData record (subtype 1/2 raw, 3 PNG, 4 JPEG-LS; the payload type is taken from
// its magic) into frame->counts, width, height.
void DecodeRawData(const ByteView& record, Frame* frame);
// Decodes a whole FFF frame (header at v[0]); `pixels` false reads the metadata only.
void DecodeFffFrame(const ByteView& v, Frame* frame, bool pixels = true, bool file_ends_with_eoi = false);

std::string EncodeCameraInfo(const CameraInfo& info);
std::string EncodeMeasurementInfo(const std::vector<MeasurementTool>& tools);
std::string EncodeRawData(int width, int height, const std::vector<std::uint16_t>& counts, RawEncoding enc);
// A complete FFF frame: header, directory, CameraInfo, MeasurementInfo (if tools), RawData.
std::string EncodeFffFrame(const Frame& frame, const std::string& origin, std::uint32_t version,
                           bool big_endian_header, RawEncoding enc);

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_FFF_H_
