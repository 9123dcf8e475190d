#include "irmocap/util/text.h"

#include <gtest/gtest.h>

namespace irmocap {
namespace {

TEST(Text, ValidUtf8IsKeptAsItIs) {
  EXPECT_TRUE(IsValidUtf8("LASI"));
  EXPECT_TRUE(IsValidUtf8("M\xC3\xBCller \xE2\x82\xAC \xF0\x9F\x98\x80"));  // ü, €, an emoji
  EXPECT_EQ(Utf8FromUtf8OrLatin1("M\xC3\xBCller"), "M\xC3\xBCller");
}

TEST(Text, MalformedUtf8IsRefused) {
  EXPECT_FALSE(IsValidUtf8("\xFC"));                 // Latin-1 ü
  EXPECT_FALSE(IsValidUtf8("\xC3"));                 // cut short
  EXPECT_FALSE(IsValidUtf8("\xC0\xAF"));             // overlong '/'
  EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));         // a surrogate
  EXPECT_FALSE(IsValidUtf8("\xF4\x90\x80\x80"));     // above U+10FFFF
  EXPECT_FALSE(IsValidUtf8("\x80"));                 // a lone continuation byte
}

TEST(Text, Latin1IsReadAsLatin1) {
  EXPECT_EQ(Utf8FromUtf8OrLatin1("M\xFCller_LASI"), "M\xC3\xBCller_LASI");
  EXPECT_EQ(Utf8FromUtf8OrLatin1(std::string("\xFF\x00\xB5", 3)), std::string("\xC3\xBF\x00\xC2\xB5", 5));
  EXPECT_TRUE(IsValidUtf8(Utf8FromUtf8OrLatin1("\xC3\xFC\x80")));
}

}  // namespace
}  // namespace irmocap
