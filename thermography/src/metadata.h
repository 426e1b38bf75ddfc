// CameraInfo <-> JSON (summary.json, and the metadata drumlab embeds in temperature-linear images).
#ifndef DRUMLAB_THERMOGRAPHY_SRC_METADATA_H_
#define DRUMLAB_THERMOGRAPHY_SRC_METADATA_H_

#include <string>

#include <nlohmann/json.hpp>

#include "drumlab/thermography/frame.h"

namespace drumlab::thermography::detail {

inline constexpr const char* kTLinearMetadataKey = "drumlab-thermal";

nlohmann::json ToJson(const ObjectParameters& o);
nlohmann::json ToJson(const CameraInfo& c);
CameraInfo CameraInfoFromJson(const nlohmann::json& j);  // throws nlohmann::json::exception

// {"format": "drumlab-thermal", "kelvin_per_count", "unix_time_s"?, "camera"?}
std::string EncodeTLinearMetadata(const Frame& frame);
// Applies the metadata to `frame`; throws InputError naming `name` when it is malformed.
void DecodeTLinearMetadata(const std::string& text, const std::string& name, Frame* frame);

}  // namespace drumlab::thermography::detail

#endif  // DRUMLAB_THERMOGRAPHY_SRC_METADATA_H_
