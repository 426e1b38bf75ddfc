// Text from data and file names made safe for outputs that require valid UTF-8 (JSON, XHTML,
// gnuplot scripts with `set encoding utf8`). A folder name or a camera string may hold any bytes.
#ifndef DRUMLAB_CORE_TEXT_H_
#define DRUMLAB_CORE_TEXT_H_

#include <string>
#include <string_view>

namespace drumlab {

// `text` with every byte that does not start a well-formed UTF-8 sequence (stray continuation
// bytes, overlong forms, surrogates, code points above U+10FFFF, truncated sequences) replaced by
// U+FFFD; valid text is returned unchanged.
std::string ValidUtf8(std::string_view text);

}  // namespace drumlab

#endif  // DRUMLAB_CORE_TEXT_H_
