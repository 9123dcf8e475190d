#include "irmocap/camera/image_mask.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace irmocap {

bool ImageMask::Contains(int x, int y) const {
  for (const MaskRect& r : rects_)
    if (r.Contains(x, y)) return true;
  return false;
}

int64_t ImageMask::MaskedPixels(int width, int height) const {
  MaskedRows rows;
  rows.Build(*this, width, height);
  int64_t count = 0;
  for (int y = 0; y < rows.height(); ++y)
    for (const MaskedRows::Span* s = rows.begin(y); s != rows.end(y); ++s) count += s->x1 - s->x0;
  return count;
}

void ImageMask::Check(int width, int height) const {
  if (rects_.size() > kMaxRects) {
    throw std::invalid_argument("the mask has " + std::to_string(rects_.size()) + " rectangles; at most " +
                                std::to_string(kMaxRects) + " are allowed (learn it again with `irmocap mask`)");
  }
  for (size_t i = 0; i < rects_.size(); ++i) {
    const MaskRect& r = rects_[i];
    if (r.x0 < 0 || r.y0 < 0 || r.x1 < r.x0 || r.y1 < r.y0 || r.x1 >= width || r.y1 >= height) {
      throw std::invalid_argument("mask rectangle #" + std::to_string(i) + " [" + std::to_string(r.x0) + ", " +
                                  std::to_string(r.y0) + ", " + std::to_string(r.x1) + ", " + std::to_string(r.y1) +
                                  "] must have 0 <= x0 <= x1 < " + std::to_string(width) + " and 0 <= y0 <= y1 < " +
                                  std::to_string(height));
    }
  }
}

void MaskedRows::Build(const ImageMask& mask, int width, int height) {
  first_.assign(static_cast<size_t>(std::max(0, height)) + 1, 0);
  spans_.clear();
  if (mask.empty() || height <= 0) return;
  std::vector<Span> row;
  for (int y = 0; y < height; ++y) {
    row.clear();
    for (const MaskRect& r : mask.rects()) {
      if (y < r.y0 || y > r.y1) continue;
      const int x0 = std::max(0, r.x0), x1 = std::min(width, r.x1 + 1);
      if (x0 < x1) row.push_back({x0, x1});
    }
    std::sort(row.begin(), row.end(), [](const Span& a, const Span& b) { return a.x0 < b.x0; });
    for (const Span& s : row) {  // disjoint: overlapping or adjoining spans become one
      if (!spans_.empty() && spans_.size() > first_[static_cast<size_t>(y)] && s.x0 <= spans_.back().x1) {
        spans_.back().x1 = std::max(spans_.back().x1, s.x1);
      } else {
        spans_.push_back(s);
      }
    }
    first_[static_cast<size_t>(y) + 1] = static_cast<uint32_t>(spans_.size());
  }
  if (spans_.empty()) first_.assign(first_.size(), 0);
}

bool MaskedRows::Masked(int x, int y) const {
  if (y < 0 || y >= height()) return false;
  for (const Span* s = begin(y); s != end(y); ++s) {
    if (x < s->x0) return false;
    if (x < s->x1) return true;
  }
  return false;
}

}  // namespace irmocap
