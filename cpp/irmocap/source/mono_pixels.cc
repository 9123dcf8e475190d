#include "irmocap/source/mono_pixels.h"

#include <cstring>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

struct FormatInfo {
  MonoPixelFormat format;
  const char* name;
  int bits;       // significant bits per pixel
  int sent_bits;  // bits per pixel on the wire
};

constexpr FormatInfo kFormats[] = {
    {MonoPixelFormat::kMono8, "Mono8", 8, 8},
    {MonoPixelFormat::kMono10, "Mono10", 10, 16},
    {MonoPixelFormat::kMono12, "Mono12", 12, 16},
    {MonoPixelFormat::kMono14, "Mono14", 14, 16},
    {MonoPixelFormat::kMono16, "Mono16", 16, 16},
    {MonoPixelFormat::kMono10Packed, "Mono10Packed", 10, 12},
    {MonoPixelFormat::kMono12Packed, "Mono12Packed", 12, 12},
    {MonoPixelFormat::kMono10p, "Mono10p", 10, 10},
    {MonoPixelFormat::kMono12p, "Mono12p", 12, 12},
};

const FormatInfo& Info(MonoPixelFormat format) {
  for (const FormatInfo& info : kFormats)
    if (info.format == format) return info;
  IRMOCAP_CHECK(false) << "unknown MonoPixelFormat " << static_cast<uint32_t>(format);
  return kFormats[0];
}

// Unpacked little-endian 16-bit words, keep bits [bits-1 : bits-8].
void ConvertWords(const uint8_t* src, size_t pixels, int bits, uint8_t* dst) {
  const int shift = bits - 8;
  for (size_t i = 0; i < pixels; ++i) {
    const unsigned value = static_cast<unsigned>(src[2 * i]) | (static_cast<unsigned>(src[2 * i + 1]) << 8);
    const unsigned top = value >> shift;
    dst[i] = static_cast<uint8_t>(top > 255u ? 255u : top);  // a value above the depth saturates
  }
}

}  // namespace

std::optional<MonoPixelFormat> ParseMonoPixelFormat(std::string_view name) {
  for (const FormatInfo& info : kFormats)
    if (name == info.name) return info.format;
  return std::nullopt;
}

std::optional<MonoPixelFormat> MonoPixelFormatFromCode(uint32_t pfnc_code) {
  for (const FormatInfo& info : kFormats)
    if (static_cast<uint32_t>(info.format) == pfnc_code) return info.format;
  return std::nullopt;
}

const char* ToString(MonoPixelFormat format) { return Info(format).name; }

std::string SupportedMonoPixelFormats() {
  std::string names;
  for (const FormatInfo& info : kFormats) {
    if (!names.empty()) names += ", ";
    names += info.name;
  }
  return names;
}

int BitsPerPixel(MonoPixelFormat format) { return Info(format).sent_bits; }

size_t BytesForPixels(MonoPixelFormat format, size_t pixels) {
  return (pixels * static_cast<size_t>(Info(format).sent_bits) + 7) / 8;
}

void ConvertToGrey8(MonoPixelFormat format, const uint8_t* src, size_t pixels, uint8_t* dst) {
  switch (format) {
    case MonoPixelFormat::kMono8:
      std::memcpy(dst, src, pixels);
      return;
    case MonoPixelFormat::kMono10:
    case MonoPixelFormat::kMono12:
    case MonoPixelFormat::kMono14:
    case MonoPixelFormat::kMono16:
      ConvertWords(src, pixels, Info(format).bits, dst);
      return;
    case MonoPixelFormat::kMono10Packed:
    case MonoPixelFormat::kMono12Packed: {
      // Bytes 0 and 2 of each 3-byte group are the high 8 bits of its two pixels.
      size_t i = 0;
      for (; i + 1 < pixels; i += 2, src += 3) {
        dst[i] = src[0];
        dst[i + 1] = src[2];
      }
      if (i < pixels) dst[i] = src[0];
      return;
    }
    case MonoPixelFormat::kMono10p: {
      size_t i = 0;
      for (; i + 3 < pixels; i += 4, src += 5) {
        uint64_t bits = 0;
        for (int b = 0; b < 5; ++b) bits |= static_cast<uint64_t>(src[b]) << (8 * b);
        for (int k = 0; k < 4; ++k) dst[i + k] = static_cast<uint8_t>((bits >> (10 * k + 2)) & 0xffu);
      }
      if (i < pixels) {  // tail: 1-3 pixels in ceil(10 * n / 8) bytes
        const size_t rest = pixels - i;
        uint64_t bits = 0;
        for (size_t b = 0; b < (rest * 10 + 7) / 8; ++b) bits |= static_cast<uint64_t>(src[b]) << (8 * b);
        for (size_t k = 0; k < rest; ++k) dst[i + k] = static_cast<uint8_t>((bits >> (10 * k + 2)) & 0xffu);
      }
      return;
    }
    case MonoPixelFormat::kMono12p: {
      // Pixel 0 = byte0 | low nibble of byte1 << 8; pixel 1 = high nibble of byte1 | byte2 << 4.
      size_t i = 0;
      for (; i + 1 < pixels; i += 2, src += 3) {
        dst[i] = static_cast<uint8_t>((src[0] >> 4) | ((src[1] & 0x0fu) << 4));
        dst[i + 1] = src[2];
      }
      if (i < pixels) dst[i] = static_cast<uint8_t>((src[0] >> 4) | ((src[1] & 0x0fu) << 4));
      return;
    }
  }
  IRMOCAP_CHECK(false) << "unknown MonoPixelFormat";
}

}  // namespace irmocap
