#pragma once
// A uniform grid over one camera's 2D points, for "which points lie within r pixels of this
// pixel" in constant time. Rebuilt every frame by counting sort into reused vectors.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "irmocap/geometry/types.h"

namespace irmocap {

class PointGrid {
 public:
  // Cells of `cell_px` pixels covering [0, width) x [0, height); points outside fall into the
  // border cells, so every point is found.
  void Build(const std::vector<Vec2d>& points, int width, int height, double cell_px) {
    cell_px_ = cell_px;
    columns_ = std::max(1, static_cast<int>(std::ceil(width / cell_px)));
    rows_ = std::max(1, static_cast<int>(std::ceil(height / cell_px)));
    start_.assign(static_cast<size_t>(columns_ * rows_) + 1, 0);
    cell_of_.resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      cell_of_[i] = CellIndex(Column(points[i].x), Row(points[i].y));
      ++start_[static_cast<size_t>(cell_of_[i]) + 1];
    }
    for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    items_.resize(points.size());
    fill_.assign(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < points.size(); ++i) items_[fill_[static_cast<size_t>(cell_of_[i])]++] = static_cast<uint32_t>(i);
  }

  // Calls fn(index) for every point whose cell touches the square of half-size `radius_px`
  // around `pixel` (a superset of the points within `radius_px`).
  template <typename Fn>
  void ForEachNear(const Vec2d& pixel, double radius_px, Fn&& fn) const {
    if (!std::isfinite(pixel.x) || !std::isfinite(pixel.y)) return;
    const int c0 = Column(pixel.x - radius_px), c1 = Column(pixel.x + radius_px);
    const int r0 = Row(pixel.y - radius_px), r1 = Row(pixel.y + radius_px);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const auto cell = static_cast<size_t>(CellIndex(c, r));
        for (uint32_t k = start_[cell]; k < start_[cell + 1]; ++k) fn(items_[k]);
      }
    }
  }

 private:
  int Column(double x) const { return std::clamp(static_cast<int>(std::floor(x / cell_px_)), 0, columns_ - 1); }
  int Row(double y) const { return std::clamp(static_cast<int>(std::floor(y / cell_px_)), 0, rows_ - 1); }
  int CellIndex(int column, int row) const { return row * columns_ + column; }

  double cell_px_ = 8.0;
  int columns_ = 1, rows_ = 1;
  std::vector<uint32_t> start_, fill_, items_;
  std::vector<int> cell_of_;
};

}  // namespace irmocap
