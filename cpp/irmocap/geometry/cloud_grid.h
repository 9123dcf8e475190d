#pragma once
// CloudGrid: a spatial index over one frame's 3D points (issue 20, item 5), so that "the points
// within r of here" costs about the number of points near there, not the size of the cloud.
//
// A hashed uniform grid: each point goes into the cell of side cell_mm that contains it; a cell's
// points are found through a table of about twice as many buckets as points (cells sharing a
// bucket are told apart by the distance test). Build is O(points), no allocation once warm.
// Near() returns the indices in ascending order, so a caller that scanned every point in index
// order (ties to the first or the last) finds the same point through the grid.
//
// A cloud of at most kScanBelow points is not gridded: a scan of so few is as quick.
//
// The grid keeps a view of the points: they must outlive it and not move until the next Build.
// Not thread-safe (queries use scratch).
#include <cstdint>
#include <span>
#include <vector>

#include "irmocap/geometry/types.h"

namespace irmocap {

class CloudGrid {
 public:
  // cell_mm > 0: about the radius most queries use (a query visits the cells its ball touches).
  void Build(std::span<const Vec3d> points, double cell_mm);
  // Every point within radius_mm of center (distance <= radius_mm), ascending index, into *out.
  void Near(const Vec3d& center, double radius_mm, std::vector<int32_t>* out) const;
  // fn(index, squared distance) for every point within radius_mm of center, once each, in no
  // particular order (no sort: for callers whose answer does not depend on the order).
  template <typename Fn>
  void ForEachNear(const Vec3d& center, double radius_mm, Fn&& fn) const;
  std::span<const Vec3d> points() const { return points_; }
  size_t size() const { return points_.size(); }
  double cell_mm() const { return cell_mm_; }

  static constexpr size_t kScanBelow = 48;
  // Tests only: every query of every grid scans every point (the answer the grid must give).
  static void SetScanOnlyForTesting(bool scan_only) { scan_only_for_testing_ = scan_only; }

  // floor(v) as an integer, inline (std::floor is a library call on baseline x86-64). Cell
  // coordinates of points within +-2^62 cells.
  static int64_t FloorToInt(double v) {
    const auto i = static_cast<int64_t>(v);
    return i - static_cast<int64_t>(v < static_cast<double>(i));
  }

 private:
  // The distinct non-empty buckets the ball touches, into buckets_; false: scan every point
  // instead (few points, or a ball wider than the table).
  bool CollectBuckets(const Vec3d& center, double radius_mm) const;
  size_t Bucket(int64_t x, int64_t y, int64_t z) const {
    // Three large odd constants (a common spatial hash); the mask keeps the low bits.
    const uint64_t h = static_cast<uint64_t>(x) * 73856093ULL ^ static_cast<uint64_t>(y) * 19349663ULL ^
                       static_cast<uint64_t>(z) * 83492791ULL;
    return static_cast<size_t>((h ^ (h >> 29)) & mask_);
  }
  static inline bool scan_only_for_testing_ = false;
  std::span<const Vec3d> points_;
  double cell_mm_ = 1.0, inv_cell_ = 1.0;
  size_t mask_ = 0;
  std::vector<uint32_t> start_;   // per bucket: its first entry in order_ (size buckets + 1)
  std::vector<int32_t> order_;    // point indices grouped by bucket, ascending within one
  std::vector<uint32_t> fill_;    // Build's scratch
  mutable std::vector<size_t> buckets_;  // Near's scratch: the buckets its ball touches
};

template <typename Fn>
void CloudGrid::ForEachNear(const Vec3d& center, double radius_mm, Fn&& fn) const {
  if (points_.empty() || !(radius_mm >= 0.0)) return;
  const double r2 = radius_mm * radius_mm;
  auto visit = [&](size_t i) {
    const Vec3d d = points_[i] - center;
    const double d2 = glm::dot(d, d);
    if (d2 <= r2) fn(static_cast<int32_t>(i), d2);
  };
  if (!CollectBuckets(center, radius_mm)) {
    for (size_t i = 0; i < points_.size(); ++i) visit(i);
    return;
  }
  for (const size_t b : buckets_)
    for (uint32_t k = start_[b]; k < start_[b + 1]; ++k) visit(static_cast<size_t>(order_[k]));
}

}  // namespace irmocap
