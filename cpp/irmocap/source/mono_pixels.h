#pragma once
// Monochrome camera pixel formats (GenICam PFNC names and codes) and their conversion to the
// 8-bit grey images the pipeline uses.
//
// Conversion keeps the 8 most significant bits of the format's bit depth: grey8 = value >>
// (bits - 8), e.g. Mono12 4095 -> 255, Mono10 512 -> 128. It is linear (no gamma, no
// auto-levels), so marker brightness and the detector threshold keep their meaning; Mono16
// (a 16-bit container) keeps its top byte. Unpacked 10/12/14/16-bit pixels are little-endian
// 16-bit words. Packed formats:
//   Mono10Packed / Mono12Packed (GigE Vision): 2 pixels in 3 bytes; bytes 0 and 2 hold the
//     high 8 bits of pixel 0 and pixel 1, byte 1 their low bits;
//   Mono10p / Mono12p (PFNC): an LSB-first bit stream, 4 pixels in 5 bytes (10p) or
//     2 pixels in 3 bytes (12p).
// The image is treated as one run of width*height pixels (camera buffers have no row padding).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace irmocap {

enum class MonoPixelFormat : uint32_t {  // values are the PFNC codes cameras report
  kMono8 = 0x01080001u,
  kMono10 = 0x01100003u,
  kMono12 = 0x01100005u,
  kMono14 = 0x01100025u,
  kMono16 = 0x01100007u,
  kMono10Packed = 0x010c0004u,
  kMono12Packed = 0x010c0006u,
  kMono10p = 0x010a0046u,
  kMono12p = 0x010c0047u,
};

// "Mono12Packed" -> kMono12Packed (exact GenICam spelling); nullopt when unknown.
std::optional<MonoPixelFormat> ParseMonoPixelFormat(std::string_view name);
std::optional<MonoPixelFormat> MonoPixelFormatFromCode(uint32_t pfnc_code);
const char* ToString(MonoPixelFormat format);
// "Mono8, Mono10, ..." for error messages.
std::string SupportedMonoPixelFormats();
int BitsPerPixel(MonoPixelFormat format);         // bits the camera sends per pixel
size_t BytesForPixels(MonoPixelFormat format, size_t pixels);  // rounded up

// Converts `pixels` pixels from `src` (at least BytesForPixels bytes) into 8-bit `dst`.
void ConvertToGrey8(MonoPixelFormat format, const uint8_t* src, size_t pixels, uint8_t* dst);

}  // namespace irmocap
