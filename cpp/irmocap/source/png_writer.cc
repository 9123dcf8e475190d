#include "irmocap/source/png_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include "irmocap/util/build_config.h"
#if IRMOCAP_WITH_LIBDEFLATE
#include <libdeflate.h>
#else
#include <zlib.h>  // built without libdeflate: zlib (libpng's own) deflates, slower, same format
#endif

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

constexpr uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
constexpr size_t kIhdrChunk = 8 + 13 + 4;  // length, type, data, CRC
constexpr size_t kIdatHeader = 8;          // length, type
constexpr size_t kIendChunk = 12;
constexpr int kMaxLevel = 12;

void PutBigEndian32(uint8_t* out, uint32_t value) {
  out[0] = static_cast<uint8_t>(value >> 24);
  out[1] = static_cast<uint8_t>(value >> 16);
  out[2] = static_cast<uint8_t>(value >> 8);
  out[3] = static_cast<uint8_t>(value);
}

// Fills the CRC of the chunk whose type starts at `type` and has `data_length` bytes of data.
void PutChunkCrc(uint8_t* type, size_t data_length) {
#if IRMOCAP_WITH_LIBDEFLATE
  const uint32_t crc = libdeflate_crc32(0, type, 4 + data_length);
#else
  const auto crc = static_cast<uint32_t>(crc32(0, type, static_cast<uInt>(4 + data_length)));
#endif
  PutBigEndian32(type + 4 + data_length, crc);
}

}  // namespace

PngWriter::PngWriter() : compressors_(kMaxLevel + 1, nullptr) {}

PngWriter::~PngWriter() {
#if IRMOCAP_WITH_LIBDEFLATE
  for (libdeflate_compressor* c : compressors_)
    if (c) libdeflate_free_compressor(c);
#endif
}

libdeflate_compressor* PngWriter::Compressor(int level) {
  IRMOCAP_THROW_CHECK(level >= 0 && level <= kMaxLevel) << "PNG compression level must be 0..12, got " << level;
  auto& c = compressors_[static_cast<size_t>(level)];
#if IRMOCAP_WITH_LIBDEFLATE
  if (!c) {
    c = libdeflate_alloc_compressor(level);
    IRMOCAP_CHECK(c != nullptr) << "libdeflate_alloc_compressor(" << level << ") failed (out of memory)";
  }
#endif
  return c;
}

size_t PngWriter::EncodeInto(const ImageView& image, int level) {
  IRMOCAP_THROW_CHECK(!image.empty() && image.width > 0 && image.height > 0 && image.stride >= image.width)
      << "PngWriter: empty or malformed image";
  const size_t w = static_cast<size_t>(image.width), h = static_cast<size_t>(image.height);
  libdeflate_compressor* compressor = Compressor(level);
  const size_t raw_size = (w + 1) * h;
  if (rows_.size() < raw_size) rows_.resize(raw_size);
  for (size_t y = 0; y < h; ++y) {
    uint8_t* row = rows_.data() + y * (w + 1);
    row[0] = 0;  // filter: none
    std::memcpy(row + 1, image.Row(static_cast<int>(y)), w);
  }
#if IRMOCAP_WITH_LIBDEFLATE
  const size_t bound = libdeflate_zlib_compress_bound(compressor, raw_size);
#else
  (void)compressor;
  const size_t bound = compressBound(static_cast<uLong>(raw_size));
#endif
  const size_t capacity = sizeof(kSignature) + kIhdrChunk + kIdatHeader + bound + 4 + kIendChunk;
  if (encoded_.size() < capacity) encoded_.resize(capacity);
  uint8_t* out = encoded_.data();
  std::memcpy(out, kSignature, sizeof(kSignature));
  uint8_t* ihdr = out + sizeof(kSignature);
  PutBigEndian32(ihdr, 13);
  std::memcpy(ihdr + 4, "IHDR", 4);
  PutBigEndian32(ihdr + 8, static_cast<uint32_t>(w));
  PutBigEndian32(ihdr + 12, static_cast<uint32_t>(h));
  ihdr[16] = 8;  // bit depth
  ihdr[17] = 0;  // colour type: grey
  ihdr[18] = 0;  // compression: deflate
  ihdr[19] = 0;  // filter method 0
  ihdr[20] = 0;  // no interlace
  PutChunkCrc(ihdr + 4, 13);
  uint8_t* idat = ihdr + kIhdrChunk;
#if IRMOCAP_WITH_LIBDEFLATE
  const size_t compressed = libdeflate_zlib_compress(compressor, rows_.data(), raw_size, idat + kIdatHeader, bound);
  IRMOCAP_CHECK(compressed > 0) << "libdeflate: the output bound was too small";
#else
  uLongf zlib_size = static_cast<uLongf>(bound);
  const int zlib_status = compress2(idat + kIdatHeader, &zlib_size, rows_.data(), static_cast<uLong>(raw_size),
                                    std::min(level, Z_BEST_COMPRESSION));  // zlib's levels end at 9
  IRMOCAP_CHECK(zlib_status == Z_OK) << "zlib compress2 failed with status " << zlib_status;
  const auto compressed = static_cast<size_t>(zlib_size);
#endif
  PutBigEndian32(idat, static_cast<uint32_t>(compressed));
  std::memcpy(idat + 4, "IDAT", 4);
  PutChunkCrc(idat + 4, compressed);
  uint8_t* iend = idat + kIdatHeader + compressed + 4;
  PutBigEndian32(iend, 0);
  std::memcpy(iend + 4, "IEND", 4);
  PutChunkCrc(iend + 4, 0);
  return static_cast<size_t>(iend + kIendChunk - out);
}

std::vector<uint8_t> PngWriter::Encode(const ImageView& image, int level) {
  const size_t size = EncodeInto(image, level);
  return std::vector<uint8_t>(encoded_.begin(), encoded_.begin() + static_cast<ptrdiff_t>(size));
}

size_t PngWriter::Write(const char* path, const ImageView& image, int level) {
  const size_t size = EncodeInto(image, level);
  const int fd = ::open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int error = errno;
    throw FileError(StrCat(path, ": cannot create the image file: ", std::strerror(error)));
  }
  size_t done = 0;
  int error = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, encoded_.data() + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      error = errno;
      break;
    }
    done += static_cast<size_t>(n);
  }
  if (::close(fd) != 0 && error == 0) error = errno;
  if (error != 0) {
    ::unlink(path);  // no half-written image left behind
    throw FileError(StrCat(path, ": cannot write the image: ", std::strerror(error)));
  }
  return size;
}

}  // namespace irmocap
