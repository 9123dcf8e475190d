#pragma once
// The pixels of one camera that detection ignores (issue 15): static reflections, another
// camera's strobe ring, hot pixels. Learnt from a few seconds of the empty volume by
// `irmocap mask` (LearnStaticMask), stored with the camera in rig.toml as rectangles:
//   mask = [[x0, y0, x1, y1], ...]   # pixel columns x0..x1 and rows y0..y1, inclusive
// What is masked is background to the detector: a marker passing beside a masked reflection
// keeps its own pixels, and is centred on them as on a blob the image's edge cuts.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace irmocap {

struct MaskRect {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // inclusive
  int64_t AreaPx() const { return int64_t{x1 - x0 + 1} * (y1 - y0 + 1); }
  bool Contains(int x, int y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};

class ImageMask {
 public:
  static constexpr size_t kMaxRects = 4096;  // a file asking for more is refused (each costs time per blob)

  ImageMask() = default;
  explicit ImageMask(std::vector<MaskRect> rects) : rects_(std::move(rects)) {}

  bool empty() const { return rects_.empty(); }
  size_t size() const { return rects_.size(); }
  const std::vector<MaskRect>& rects() const { return rects_; }
  bool Contains(int x, int y) const;
  // Pixels masked (overlapping rectangles counted once), in an image of width x height.
  int64_t MaskedPixels(int width, int height) const;
  // Throws std::invalid_argument naming the rectangle when one is empty, reaches outside a
  // width x height image, or there are more than kMaxRects.
  void Check(int width, int height) const;

 private:
  std::vector<MaskRect> rects_;
};

// A mask as sorted, disjoint spans of masked columns per image row, for the detector's scan.
class MaskedRows {
 public:
  struct Span {
    int x0, x1;  // [x0, x1)
  };
  MaskedRows() = default;
  // Spans of `mask` for an image of `height` rows (rectangles are clipped to the rows).
  void Build(const ImageMask& mask, int width, int height);
  bool empty() const { return spans_.empty(); }
  const Span* begin(int y) const { return spans_.data() + first_[static_cast<size_t>(y)]; }
  const Span* end(int y) const { return spans_.data() + first_[static_cast<size_t>(y) + 1]; }
  bool Masked(int x, int y) const;
  int height() const { return first_.empty() ? 0 : static_cast<int>(first_.size()) - 1; }

 private:
  std::vector<uint32_t> first_;  // per row: index of its first span; height + 1 entries
  std::vector<Span> spans_;
};

}  // namespace irmocap
