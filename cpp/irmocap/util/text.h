#pragma once
// Text from files into UTF-8: what crosses to Python (str) and into messages must be valid
// UTF-8, and lab files are not always (C3D labels in Latin-1: "Müller_LASI" as 0xFC).
#include <string>
#include <string_view>

namespace irmocap {

// True if `text` is well-formed UTF-8 (no overlong forms, surrogates or code points > U+10FFFF).
bool IsValidUtf8(std::string_view text);

// `text` itself if it is valid UTF-8; else each byte read as Latin-1 (ISO 8859-1) and
// encoded as UTF-8 -- every byte string has such a reading, and it is the one lab software
// writes on Windows, so nothing is lost or replaced.
std::string Utf8FromUtf8OrLatin1(std::string_view text);

}  // namespace irmocap
