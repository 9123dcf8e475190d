#include "irmocap/source/image_checksum.h"

#include "irmocap/util/build_config.h"
#if IRMOCAP_WITH_LIBDEFLATE
#include <libdeflate.h>
#else
#include <zlib.h>  // the same CRC-32 (zlib's polynomial), slower
#endif

namespace irmocap {

uint32_t ImageCrc32(const ImageView& image) {
  uint32_t crc = 0;
  for (int y = 0; y < image.height; ++y) {
#if IRMOCAP_WITH_LIBDEFLATE
    crc = libdeflate_crc32(crc, image.Row(y), static_cast<size_t>(image.width));
#else
    crc = static_cast<uint32_t>(crc32(crc, image.Row(y), static_cast<uInt>(image.width)));
#endif
  }
  return crc;
}

}  // namespace irmocap
