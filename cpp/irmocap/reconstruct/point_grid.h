#pragma once
// A uniform grid over one camera's 2D points, for "which points lie within r pixels of this
// pixel" in constant time. Rebuilt every frame into reused vectors; only the cells that hold
// points are touched (a VGA image has ~19000 cells of 4 px and a frame ~40 points: clearing and
// summing every cell per camera and frame cost 8 cameras ~0.15 ms). A look-up first reads one bit
// per cell (a VGA camera's 2.4 KB, in cache): 8 cameras' cell tables (~1.2 MB) missed the cache
// on nearly every look-up, half the extension's time, though nearly every cell looked at is empty.
#include <algorithm>
#include <bit>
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
    if (columns != columns_ || rows != rows_ || cell_px != cell_px_ || occupied_.empty()) {
      cell_px_ = cell_px;
      columns_ = columns;
      rows_ = rows;
      const size_t words = (static_cast<size_t>(columns_ * rows_) + 63) / 64;
      occupied_.assign(words, 0);
      word_base_.assign(words, 0);
      touched_words_.clear();
    }
    for (uint32_t w : touched_words_) occupied_[w] = 0;  // the last frame's cells
    touched_words_.clear();
    cell_of_.resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      const auto cell = static_cast<uint32_t>(CellIndex(Column(points[i].x), Row(points[i].y)));
      cell_of_[i] = cell;
      uint64_t& word = occupied_[cell / 64];
      if (word == 0) touched_words_.push_back(cell / 64);
      word |= uint64_t{1} << (cell % 64);
    }
    // The occupied cells side by side, word after word (in the order the words were first touched),
    // in bit order within a word; a cell's slot is its word's base + the occupied cells below it there.
    uint32_t slots = 0;
    for (uint32_t w : touched_words_) {
      word_base_[w] = slots;
      slots += static_cast<uint32_t>(std::popcount(occupied_[w]));
    }
    first_.assign(slots, 0);
    count_.assign(slots, 0);
    for (size_t i = 0; i < points.size(); ++i) ++count_[SlotOf(cell_of_[i])];
    uint32_t next = 0;
    for (uint32_t s = 0; s < slots; ++s) {
      first_[s] = next;
      next += count_[s];
      count_[s] = 0;
    }
    items_.resize(points.size());
    // Each cell's points in index order, as a counting sort gives them (count counts again).
    for (size_t i = 0; i < points.size(); ++i) {
      const uint32_t s = SlotOf(cell_of_[i]);
      items_[first_[s] + count_[s]++] = static_cast<uint32_t>(i);
    }
  }

  // Calls fn(index) for every point whose cell touches the square of half-size `radius_px`
  // around `pixel` (a superset of the points within `radius_px`), cell by cell (rows, then
  // columns), each cell's points in index order.
  template <typename Fn>
  void ForEachNear(const Vec2d& pixel, double radius_px, Fn&& fn) const {
    if (!std::isfinite(pixel.x) || !std::isfinite(pixel.y)) return;
    const int c0 = Column(pixel.x - radius_px), c1 = Column(pixel.x + radius_px);
    const int r0 = Row(pixel.y - radius_px), r1 = Row(pixel.y + radius_px);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const auto cell = static_cast<uint32_t>(CellIndex(c, r));
        if ((occupied_[cell / 64] >> (cell % 64) & 1) == 0) continue;
        const uint32_t s = SlotOf(cell);
        for (uint32_t k = first_[s]; k < first_[s] + count_[s]; ++k) fn(items_[k]);
      }
    }
  }

 private:
  int Column(double x) const { return std::clamp(static_cast<int>(std::floor(x / cell_px_)), 0, columns_ - 1); }
  int Row(double y) const { return std::clamp(static_cast<int>(std::floor(y / cell_px_)), 0, rows_ - 1); }
  int CellIndex(int column, int row) const { return row * columns_ + column; }
  // The slot of an occupied cell in first_ / count_.
  uint32_t SlotOf(uint32_t cell) const {
    const uint64_t below = occupied_[cell / 64] & ((uint64_t{1} << (cell % 64)) - 1);
    return word_base_[cell / 64] + static_cast<uint32_t>(std::popcount(below));
  }

  double cell_px_ = 8.0;
  int columns_ = 0, rows_ = 0;
  // Only the occupied cells have a slot: a table of every cell (8 bytes each: 5 MB for 8 cameras
  // at 1280x1024 and 4 px) missed the cache on nearly every point when the solver's caches are cold
  // between sets (camera nodes' pixels went through them); the bits and bases are 1.5 bytes a cell.
  std::vector<uint64_t> occupied_;       // one bit per cell: it holds points
  std::vector<uint32_t> word_base_;      // per word of occupied_ (valid where it is not 0): its first slot
  std::vector<uint32_t> first_, count_;  // per slot: its points' first place in items_, their number
  std::vector<uint32_t> items_;          // point indices, cell by cell
  std::vector<uint32_t> cell_of_, touched_words_;  // each point's cell; the words of occupied_ not 0
};

}  // namespace irmocap
