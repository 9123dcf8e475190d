#include "irmocap/detect/image_filter.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <stdexcept>

namespace irmocap {

void ImageFilterOptions::Check() const {
  auto fail = [](const char* message) { throw std::invalid_argument(std::string("ImageFilterOptions: ") + message); };
  if (!(background_strength >= 0.0 && background_strength <= 2.0)) return fail("background_strength must be in [0, 2]");
  if (!(gain > 0.0 && gain <= 16.0)) return fail("gain must be in (0, 16]");
  if (!(offset >= -255.0 && offset <= 255.0)) return fail("offset must be in [-255, 255]");
  if (background_dilate_px < 0 || background_dilate_px > 8) return fail("background_dilate_px must be in 0..8");
}

ImageFilter::ImageFilter(ImageFilterOptions options) : options_(options) {
  options_.Check();
  BuildLookup();
}

void ImageFilter::BuildLookup() {
  for (int v = 0; v < 256; ++v) {
    const double out = options_.gain * (v - options_.offset);
    lookup_[v] = static_cast<uint8_t>(std::clamp(std::lround(out), 0L, 255L));
  }
}

void ImageFilter::ClearBackground() {
  background_.clear();
  raw_max_.clear();
  scaled_background_.clear();
}

void ImageFilter::LearnBackground(const ImageView& image) {
  if (raw_max_.empty() || image.width != width_ || image.height != height_) {
    width_ = image.width;
    height_ = image.height;
    raw_max_.assign(static_cast<size_t>(width_) * static_cast<size_t>(height_), 0);
  }
  for (int y = 0; y < height_; ++y) {
    const uint8_t* row = image.Row(y);
    uint8_t* out = raw_max_.data() + static_cast<size_t>(y) * static_cast<size_t>(width_);
    for (int x = 0; x < width_; ++x) out[x] = std::max(out[x], row[x]);
  }
  // Dilate (square window) so a glint that moves by a pixel is still covered.
  const int r = options_.background_dilate_px;
  background_ = raw_max_;
  if (r > 0) {
    std::vector<uint8_t> horizontal(background_.size());
    for (int y = 0; y < height_; ++y) {
      const uint8_t* in = raw_max_.data() + static_cast<size_t>(y) * static_cast<size_t>(width_);
      uint8_t* out = horizontal.data() + static_cast<size_t>(y) * static_cast<size_t>(width_);
      for (int x = 0; x < width_; ++x) {
        uint8_t m = 0;
        for (int k = std::max(0, x - r); k <= std::min(width_ - 1, x + r); ++k) m = std::max(m, in[k]);
        out[x] = m;
      }
    }
    for (int y = 0; y < height_; ++y) {
      uint8_t* out = background_.data() + static_cast<size_t>(y) * static_cast<size_t>(width_);
      for (int x = 0; x < width_; ++x) {
        uint8_t m = 0;
        for (int k = std::max(0, y - r); k <= std::min(height_ - 1, y + r); ++k)
          m = std::max(m, horizontal[static_cast<size_t>(k) * static_cast<size_t>(width_) + static_cast<size_t>(x)]);
        out[x] = m;
      }
    }
  }
  scaled_background_.resize(background_.size());
  for (size_t i = 0; i < background_.size(); ++i) {
    scaled_background_[i] =
        static_cast<uint8_t>(std::clamp(std::lround(options_.background_strength * background_[i]), 0L, 255L));
  }
}

void ImageFilter::Apply(const ImageView& in, FrameBuffer* out) {
  if (out->width != in.width || out->height != in.height) *out = FrameBuffer(in.width, in.height);
  const bool subtract = HasBackground() && options_.background_strength > 0.0;
  if (subtract && (in.width != width_ || in.height != height_)) {
    throw std::invalid_argument("ImageFilter: image size differs from the learnt background");
  }
  for (int y = 0; y < in.height; ++y) {
    const uint8_t* src = in.Row(y);
    uint8_t* dst = out->data() + static_cast<size_t>(y) * static_cast<size_t>(in.width);
    if (subtract) {
      const uint8_t* bg = scaled_background_.data() + static_cast<size_t>(y) * static_cast<size_t>(in.width);
      for (int x = 0; x < in.width; ++x) {
        const int v = src[x] - bg[x];
        dst[x] = lookup_[v > 0 ? v : 0];
      }
    } else {
      for (int x = 0; x < in.width; ++x) dst[x] = lookup_[src[x]];
    }
  }
}

}  // namespace irmocap
