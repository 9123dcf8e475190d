#include "irmocap/source/image_checksum.h"

#include <libdeflate.h>

namespace irmocap {

uint32_t ImageCrc32(const ImageView& image) {
  uint32_t crc = 0;
  for (int y = 0; y < image.height; ++y) crc = libdeflate_crc32(crc, image.Row(y), static_cast<size_t>(image.width));
  return crc;
}

}  // namespace irmocap
