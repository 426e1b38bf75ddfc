// Core helpers that every reader and writer relies on for hostile input.
#include <string>

#include <gtest/gtest.h>

#include "drumlab/core/text.h"

namespace drumlab {
namespace {

TEST(RobustnessText, ValidUtf8KeepsValidTextAndReplacesEveryIllFormedByte) {
  const std::string valid = "rpm15 \xC2\xB1 1 SD, \xE2\x88\x86T, \xF0\x9F\x94\xA5";  // ±, ∆, 🔥
  EXPECT_EQ(ValidUtf8(valid), valid);
  const std::string fffd = "\xEF\xBF\xBD";
  EXPECT_EQ(ValidUtf8("a\xFF" "b"), "a" + fffd + "b");                      // never a lead byte
  EXPECT_EQ(ValidUtf8("\x80"), fffd);                                       // stray continuation
  EXPECT_EQ(ValidUtf8("\xC0\xAF"), fffd + fffd);                            // overlong '/'
  EXPECT_EQ(ValidUtf8("\xED\xA0\x80"), fffd + fffd + fffd);                 // surrogate U+D800
  EXPECT_EQ(ValidUtf8("\xF4\x90\x80\x80"), fffd + fffd + fffd + fffd);      // above U+10FFFF
  EXPECT_EQ(ValidUtf8("ok\xE2\x88"), "ok" + fffd + fffd);                   // truncated at the end
  EXPECT_EQ(ValidUtf8(std::string("a\0b", 3)), std::string("a\0b", 3));    // NUL is valid UTF-8
}

}  // namespace
}  // namespace drumlab
