#pragma once
// PointGrid: a spatial index over one frame's points (issue 20, item 5), so that "the points
// within r of here" costs about the number of points near there, not the size of the cloud.
//
// A hashed uniform grid: each point goes into the cell of side cell_mm that contains it; a cell's
// points are found through a table of about twice as many buckets as points (cells sharing a
// bucket are told apart by the distance test). Build is O(points), no allocation once warm.
// Near() returns the indices in ascending order, so a caller that scanned every point in index
// order (ties to the first or the last) finds the same point through the grid.
//
// The grid keeps a view of the points: they must outlive it and not move until the next Build.
// Not thread-safe (queries use scratch marks).
#include <cstdint>
#include <span>
#include <vector>

#include "irmocap/geometry/types.h"

namespace irmocap {

class PointGrid {
 public:
  // cell_mm > 0: about the radius most queries use (a query visits the cells its ball touches).
  void Build(std::span<const Vec3d> points, double cell_mm);
  // Every point within radius_mm of center (distance <= radius_mm), ascending index, into *out.
  void Near(const Vec3d& center, double radius_mm, std::vector<int32_t>* out) const;
  std::span<const Vec3d> points() const { return points_; }
  size_t size() const { return points_.size(); }
  double cell_mm() const { return cell_mm_; }

 private:
  size_t Bucket(int64_t x, int64_t y, int64_t z) const;
  std::span<const Vec3d> points_;
  double cell_mm_ = 1.0, inv_cell_ = 1.0;
  size_t mask_ = 0;
  std::vector<uint32_t> start_;   // per bucket: its first entry in order_ (size buckets + 1)
  std::vector<int32_t> order_;    // point indices grouped by bucket, ascending within one
  mutable std::vector<uint32_t> visited_;  // per bucket: the query stamp that visited it
  mutable uint32_t stamp_ = 0;
};

}  // namespace irmocap
