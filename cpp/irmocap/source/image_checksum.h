#pragma once
// The checksum a recording keeps of every camera image (frames.csv, `<camera>_crc32`), so that a
// replay tells a damaged image from a good one: PNG's own CRCs miss nothing, but FFV1 decodes
// flipped bits into wrong pixels without a word.
#include <cstdint>

#include "irmocap/source/frame.h"

namespace irmocap {

// CRC-32 (the zlib / PNG polynomial) of the image's pixels, row by row (the stride's padding
// is not included).
uint32_t ImageCrc32(const ImageView& image);

}  // namespace irmocap
