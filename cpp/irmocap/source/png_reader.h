#pragma once
// Decodes a recorded camera image (an 8-bit grey PNG, as PngWriter writes it) straight into a
// frame buffer, through libpng with our own error and warning handlers: a truncated or corrupt
// file is a FileError naming it and libpng's reason, and nothing is printed. (OpenCV's imdecode
// lets libpng print "libpng error: ..." to stderr before it returns an empty image.)
//
// Why a decoder that never prints rather than a check of the file's chunks before OpenCV sees it:
// a check catches a cut file or a flipped bit (chunk lengths, CRCs, IEND), but not a deflate
// stream that is broken under a valid CRC (a faulty writer) nor libpng's warnings on odd
// ancillary chunks; with the handlers every message libpng has is ours to word, by construction.
//
// Allocates nothing of its own: the rows are decoded into the caller's buffer. Reentrant: each
// call has its own libpng state, so the replay source's decoder threads can call it at once.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace irmocap {

// A PNG's size and pixel format as its header says.
struct PngHeader {
  uint32_t width = 0, height = 0;
  int bit_depth = 0;
  int color_type = 0;  // PNG's colour type: 0 grey, 2 colour, 3 palette, 4 grey + alpha, 6 colour + alpha

  bool IsGrey() const { return color_type == 0; }
  // "8-bit grey", "16-bit colour", "8-bit palette", "8-bit grey with alpha", ...
  std::string Describe() const;
};

struct PngDecodeResult {
  enum class Status { kDecoded, kUnreadable, kOtherImage };
  Status status = Status::kUnreadable;
  PngHeader header;     // as read (kDecoded, kOtherImage)
  std::string problem;  // kUnreadable: what is wrong, e.g. "the file ends before the image does (truncated)"
};

// Decodes `png` (a whole file's bytes) as 8-bit grey into `pixels` (`height` rows of `width`
// bytes, `stride` bytes apart). Grey of 1, 2 or 4 bits is scaled to 8 bits (as OpenCV reads it).
// kOtherImage, leaving `pixels` untouched, when the header is of another size or format (colour,
// alpha, 16 bits): the caller names what it needs. The whole file is read, up to its IEND chunk.
PngDecodeResult DecodeGreyPng(std::span<const uint8_t> png, uint32_t width, uint32_t height, uint8_t* pixels,
                              size_t stride);

}  // namespace irmocap
