#pragma once
// A uniform grid over one camera's 2D points, for "which points lie within r pixels of this
// pixel" in constant time. Rebuilt every frame into reused vectors; only the cells that hold
// points are touched (a VGA image has ~19000 cells of 4 px and a frame ~40 points: clearing and
// summing every cell per camera and frame cost 8 cameras ~0.15 ms). A look-up first reads one bit
// per cell (a VGA camera's 2.4 KB, in cache): 8 cameras' cell tables (~1.2 MB) missed the cache
// on nearly every look-up, half the extension's time, though nearly every cell looked at is empty.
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
    const int columns = std::max(1, static_cast<int>(std::ceil(width / cell_px)));
    const int rows = std::max(1, static_cast<int>(std::ceil(height / cell_px)));
    if (columns != columns_ || rows != rows_ || cell_px != cell_px_ || cells_.empty()) {
      cell_px_ = cell_px;
      columns_ = columns;
      rows_ = rows;
      const auto cells = static_cast<size_t>(columns_ * rows_);
      cells_.assign(cells, Cell{});
      occupied_.assign((cells + 63) / 64, 0);
      touched_.clear();
    }
    for (int cell : touched_) {  // the last frame's cells
      cells_[static_cast<size_t>(cell)].count = 0;
      occupied_[static_cast<size_t>(cell) / 64] = 0;
    }
    touched_.clear();
    cell_of_.resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      const int cell = CellIndex(Column(points[i].x), Row(points[i].y));
      cell_of_[i] = cell;
      if (cells_[static_cast<size_t>(cell)].count++ == 0) touched_.push_back(cell);
    }
    uint32_t next = 0;
    for (int cell : touched_) {
      Cell& c = cells_[static_cast<size_t>(cell)];
      c.first = next;
      next += c.count;
      occupied_[static_cast<size_t>(cell) / 64] |= uint64_t{1} << (static_cast<size_t>(cell) % 64);
    }
    items_.resize(points.size());
    // Each cell's points in index order, as a counting sort gives them (count counts again).
    for (int cell : touched_) cells_[static_cast<size_t>(cell)].count = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      Cell& c = cells_[static_cast<size_t>(cell_of_[i])];
      items_[c.first + c.count++] = static_cast<uint32_t>(i);
    }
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
        if ((occupied_[cell / 64] >> (cell % 64) & 1) == 0) continue;
        const Cell& held = cells_[cell];
        for (uint32_t k = held.first; k < held.first + held.count; ++k) fn(items_[k]);
      }
    }
  }

 private:
  int Column(double x) const { return std::clamp(static_cast<int>(std::floor(x / cell_px_)), 0, columns_ - 1); }
  int Row(double y) const { return std::clamp(static_cast<int>(std::floor(y / cell_px_)), 0, rows_ - 1); }
  int CellIndex(int column, int row) const { return row * columns_ + column; }

  double cell_px_ = 8.0;
  int columns_ = 0, rows_ = 0;
  struct Cell {
    uint32_t first = 0, count = 0;  // its points' first slot in items_ (valid where count > 0) and number
  };
  std::vector<Cell> cells_;
  std::vector<uint64_t> occupied_;       // one bit per cell: it holds points
  std::vector<uint32_t> items_;          // point indices, cell by cell
  std::vector<int> cell_of_, touched_;   // each point's cell; the cells holding points
};

}  // namespace irmocap
