#include "irmocap/source/png_reader.h"

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>

namespace irmocap {
namespace {

// What libpng's callbacks share with the decode. Plain data only: libpng reports an error by
// longjmp back into DecodeInto, which must not skip a destructor on the way.
struct ReadState {
  const uint8_t* data = nullptr;
  size_t size = 0, position = 0;
  char problem[200] = {};
};

void OnError(png_structp png, png_const_charp message) {
  auto* state = static_cast<ReadState*>(png_get_error_ptr(png));
  if (state->problem[0] == '\0') std::snprintf(state->problem, sizeof(state->problem), "%s", message);
  png_longjmp(png, 1);
}

// A warning (an odd ancillary chunk, a bad CRC in one) does not stop the decode and is not printed.
void OnWarning(png_structp, png_const_charp) {}

void ReadBytes(png_structp png, png_bytep out, size_t count) {
  auto* state = static_cast<ReadState*>(png_get_io_ptr(png));
  if (count > state->size - state->position) {
    std::snprintf(state->problem, sizeof(state->problem), "the file ends before the image does (truncated)");
    png_error(png, "truncated");
  }
  std::memcpy(out, state->data + state->position, count);
  state->position += count;
}

enum class Outcome { kDecoded, kUnreadable, kOtherImage };

// libpng's part, with setjmp: only trivially destructible locals live here.
Outcome DecodeInto(ReadState& state, uint32_t width, uint32_t height, uint8_t* pixels, size_t stride,
                   PngHeader& header) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state, OnError, OnWarning);
  if (png == nullptr) {
    std::snprintf(state.problem, sizeof(state.problem), "libpng could not start (out of memory)");
    return Outcome::kUnreadable;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    std::snprintf(state.problem, sizeof(state.problem), "libpng could not start (out of memory)");
    return Outcome::kUnreadable;
  }
  if (setjmp(png_jmpbuf(png))) {  // every libpng error lands here (OnError has the reason)
    png_destroy_read_struct(&png, &info, nullptr);
    return Outcome::kUnreadable;
  }
  png_set_read_fn(png, &state, ReadBytes);
  png_read_info(png, info);
  header.width = png_get_image_width(png, info);
  header.height = png_get_image_height(png, info);
  header.bit_depth = png_get_bit_depth(png, info);
  header.color_type = png_get_color_type(png, info);
  if (!header.IsGrey() || header.bit_depth > 8 || header.width != width || header.height != height) {
    png_destroy_read_struct(&png, &info, nullptr);
    return Outcome::kOtherImage;
  }
  if (header.bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  const int passes = png_set_interlace_handling(png);
  png_read_update_info(png, info);
  for (int pass = 0; pass < passes; ++pass)
    for (uint32_t y = 0; y < height; ++y) png_read_row(png, pixels + y * stride, nullptr);
  png_read_end(png, nullptr);  // the chunks after the image, up to IEND: a cut file ends before it
  png_destroy_read_struct(&png, &info, nullptr);
  return Outcome::kDecoded;
}

}  // namespace

std::string PngHeader::Describe() const {
  const char* kind = color_type == 0   ? "grey"
                     : color_type == 2 ? "colour"
                     : color_type == 3 ? "palette"
                     : color_type == 4 ? "grey with alpha"
                     : color_type == 6 ? "colour with alpha"
                                       : "unknown colour type";
  return std::to_string(bit_depth) + "-bit " + kind;
}

PngDecodeResult DecodeGreyPng(std::span<const uint8_t> png, uint32_t width, uint32_t height, uint8_t* pixels,
                              size_t stride) {
  ReadState state;
  state.data = png.data();
  state.size = png.size();
  PngDecodeResult result;
  switch (DecodeInto(state, width, height, pixels, stride, result.header)) {
    case Outcome::kDecoded: result.status = PngDecodeResult::Status::kDecoded; break;
    case Outcome::kOtherImage: result.status = PngDecodeResult::Status::kOtherImage; break;
    case Outcome::kUnreadable:
      result.status = PngDecodeResult::Status::kUnreadable;
      result.problem = state.problem[0] ? state.problem : "libpng refused it";
      break;
  }
  return result;
}

}  // namespace irmocap
