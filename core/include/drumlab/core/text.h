// Text from data and file names made safe for outputs that require valid UTF-8 (JSON, XHTML,
// gnuplot scripts with `set encoding utf8`). A folder name or a camera string may hold any bytes.
#ifndef DRUMLAB_CORE_TEXT_H_
#define DRUMLAB_CORE_TEXT_H_

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace drumlab {

// `text` with every byte that does not start a well-formed UTF-8 sequence (stray continuation
// bytes, overlong forms, surrogates, code points above U+10FFFF, truncated sequences) replaced by
// U+FFFD; valid text is returned unchanged.
std::string ValidUtf8(std::string_view text);

// The text of `json` (json.dump(indent)) with invalid UTF-8 in its strings replaced by U+FFFD, as
// ValidUtf8 does, instead of nlohmann's type_error 316: a stray byte in a camera string must not
// abort a result. Every JSON drumlab writes to a file or an HDF5 attribute goes through it.
std::string DumpJson(const nlohmann::json& json, int indent = -1);

}  // namespace drumlab

#endif  // DRUMLAB_CORE_TEXT_H_
