// Temperature-linear 16-bit images (TIFF, PNG): the parts both formats share — the frame they
// start from and drumlab's JSON metadata (TIFF ImageDescription, PNG tEXt "drumlab").
#ifndef DRUMLAB_THERMOGRAPHY_SRC_TLINEAR_IMAGE_H_
#define DRUMLAB_THERMOGRAPHY_SRC_TLINEAR_IMAGE_H_

#include <cstdint>
#include <span>
#include <string>

#include "drumlab/thermography/readers.h"

namespace drumlab::thermography::detail {

bool IsTiffHead(std::span<const std::uint8_t> head);
bool IsPngHead(std::span<const std::uint8_t> head);

// Resets `frame` to a temperature-linear frame at the options' kelvin per count.
void StartTLinearFrame(const std::string& name, const ReadOptions& options, Frame* frame);
// Applies drumlab's metadata when `text` carries it.
void ApplyTLinearText(const std::string& text, const std::string& name, Frame* frame);

// DecodeTLinearImage as a DecodeFunction: TIFF or PNG by the signature, else InputError.
void DecodeSignedTLinearImage(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                              Frame* frame, bool pixels);

// The formats' decoders (formats/tlinear_tiff.cpp, formats/tlinear_png.cpp).
void DecodeTLinearTiff(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                       Frame* frame, bool pixels);
void DecodeTLinearPng(std::span<const std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                      Frame* frame, bool pixels);

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_TLINEAR_IMAGE_H_
