// Mono pixel formats -> 8-bit grey: the 8 most significant bits of each format's depth, for
// unpacked little-endian words and the GigE Vision and PFNC packings.
#include "irmocap/source/mono_pixels.h"

#include <gtest/gtest.h>

#include <vector>

namespace irmocap {
namespace {

std::vector<uint8_t> Convert(MonoPixelFormat format, const std::vector<uint8_t>& src, size_t pixels) {
  EXPECT_GE(src.size(), BytesForPixels(format, pixels));
  std::vector<uint8_t> out(pixels, 0x5a);
  ConvertToGrey8(format, src.data(), pixels, out.data());
  return out;
}

TEST(MonoPixels, ParsesTheGenICamNamesAndCodes) {
  EXPECT_EQ(ParseMonoPixelFormat("Mono12Packed"), MonoPixelFormat::kMono12Packed);
  EXPECT_EQ(ParseMonoPixelFormat("Mono10p"), MonoPixelFormat::kMono10p);
  EXPECT_FALSE(ParseMonoPixelFormat("mono8").has_value());  // GenICam names are case-sensitive
  EXPECT_FALSE(ParseMonoPixelFormat("RGB8").has_value());
  EXPECT_EQ(MonoPixelFormatFromCode(0x01080001u), MonoPixelFormat::kMono8);
  EXPECT_FALSE(MonoPixelFormatFromCode(0x02180014u).has_value());  // RGB8
  EXPECT_NE(SupportedMonoPixelFormats().find("Mono12p"), std::string::npos);
  EXPECT_EQ(BytesForPixels(MonoPixelFormat::kMono12Packed, 3), 5u);
  EXPECT_EQ(BytesForPixels(MonoPixelFormat::kMono10p, 4), 5u);
  EXPECT_EQ(BytesForPixels(MonoPixelFormat::kMono16, 3), 6u);
}

TEST(MonoPixels, UnpackedWordsKeepTheTopEightBitsOfTheirDepth) {
  // Little-endian words: Mono10 1023 -> 255, 512 -> 128, 3 -> 0.
  EXPECT_EQ(Convert(MonoPixelFormat::kMono10, {0xff, 0x03, 0x00, 0x02, 0x03, 0x00}, 3), (std::vector<uint8_t>{255, 128, 0}));
  EXPECT_EQ(Convert(MonoPixelFormat::kMono12, {0xff, 0x0f, 0x10, 0x00}, 2), (std::vector<uint8_t>{255, 1}));
  EXPECT_EQ(Convert(MonoPixelFormat::kMono14, {0x00, 0x20}, 1), (std::vector<uint8_t>{128}));
  EXPECT_EQ(Convert(MonoPixelFormat::kMono16, {0x34, 0x12}, 1), (std::vector<uint8_t>{0x12}));
  // A value above the format's depth (a misbehaving camera) saturates instead of wrapping.
  EXPECT_EQ(Convert(MonoPixelFormat::kMono10, {0xff, 0xff}, 1), (std::vector<uint8_t>{255}));
  EXPECT_EQ(Convert(MonoPixelFormat::kMono8, {7, 8, 9}, 3), (std::vector<uint8_t>{7, 8, 9}));
}

TEST(MonoPixels, GigEVisionPackedFormats) {
  // Mono12Packed: p0 = 0xABC, p1 = 0x123 -> B0 = 0xAB, B1 = (0x3 << 4) | 0xC, B2 = 0x12.
  EXPECT_EQ(Convert(MonoPixelFormat::kMono12Packed, {0xab, 0x3c, 0x12, 0xff, 0x0f}, 3),
            (std::vector<uint8_t>{0xab, 0x12, 0xff}));
  // Mono10Packed: p0 = 0x3FF, p1 = 0x004 -> B0 = 0xFF, B1 = low bits, B2 = 0x01.
  EXPECT_EQ(Convert(MonoPixelFormat::kMono10Packed, {0xff, 0x03, 0x01}, 2), (std::vector<uint8_t>{0xff, 0x01}));
}

TEST(MonoPixels, PfncBitStreamFormats) {
  // Mono12p: p0 = 0xABC, p1 = 0x123 as an LSB-first stream: BC 3A 12.
  EXPECT_EQ(Convert(MonoPixelFormat::kMono12p, {0xbc, 0x3a, 0x12, 0x80, 0x07}, 3), (std::vector<uint8_t>{0xab, 0x12, 0x78}));
  // Mono10p: 4 pixels 0x3FF, 0x000, 0x200, 0x004 -> 40-bit LSB-first value.
  const uint64_t v = 0x3ffull | (0x000ull << 10) | (0x200ull << 20) | (0x004ull << 30);
  std::vector<uint8_t> bytes(5);
  for (int b = 0; b < 5; ++b) bytes[b] = static_cast<uint8_t>(v >> (8 * b));
  EXPECT_EQ(Convert(MonoPixelFormat::kMono10p, bytes, 4), (std::vector<uint8_t>{255, 0, 128, 1}));
  // A tail of 2 pixels (3 bytes).
  EXPECT_EQ(Convert(MonoPixelFormat::kMono10p, {0xff, 0x03, 0x08}, 2), (std::vector<uint8_t>{255, 0x80}));  // p1 = 0x200
}

}  // namespace
}  // namespace irmocap
