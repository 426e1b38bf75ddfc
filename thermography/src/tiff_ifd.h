// The first image file directory (IFD) of a TIFF: checked before any decoder allocates.
#ifndef DRUMLAB_THERMOGRAPHY_SRC_TIFF_IFD_H_
#define DRUMLAB_THERMOGRAPHY_SRC_TIFF_IFD_H_

#include <string>

#include "bytes.h"

namespace drumlab::thermography::detail {

// ImageDescription (tag 270) of the first IFD, or "". Checks, before any decoder allocates, that
// the image is single-channel 16-bit with at most kMaxPixels pixels (and tiles). Each tag must
// appear once: libtiff keeps the first of two copies, so a check that read another copy would
// bound a value the decoder never uses.
std::string TiffDescription(const ByteView& v);

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_TIFF_IFD_H_
