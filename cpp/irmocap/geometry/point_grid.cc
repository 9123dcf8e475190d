#include "irmocap/geometry/point_grid.h"

#include <algorithm>
#include <cmath>

#include "irmocap/util/check.h"

namespace irmocap {

size_t PointGrid::Bucket(int64_t x, int64_t y, int64_t z) const {
  // Three large odd constants (a common spatial hash); the mask keeps the low bits.
  const uint64_t h = static_cast<uint64_t>(x) * 73856093ULL ^ static_cast<uint64_t>(y) * 19349663ULL ^
                     static_cast<uint64_t>(z) * 83492791ULL;
  return static_cast<size_t>((h ^ (h >> 29)) & mask_);
}

void PointGrid::Build(std::span<const Vec3d> points, double cell_mm) {
  IRMOCAP_THROW_CHECK(cell_mm > 0.0 && std::isfinite(cell_mm)) << "PointGrid: cell_mm must be positive";
  points_ = points;
  cell_mm_ = cell_mm;
  inv_cell_ = 1.0 / cell_mm;
  size_t buckets = 16;
  while (buckets < 2 * points.size()) buckets *= 2;
  mask_ = buckets - 1;
  start_.assign(buckets + 1, 0);
  order_.resize(points.size());
  if (visited_.size() != buckets) {
    visited_.assign(buckets, 0);
    stamp_ = 0;
  }
  auto bucket_of = [&](const Vec3d& p) {
    return Bucket(static_cast<int64_t>(std::floor(p.x * inv_cell_)), static_cast<int64_t>(std::floor(p.y * inv_cell_)),
                  static_cast<int64_t>(std::floor(p.z * inv_cell_)));
  };
  // Counting sort by bucket; points in index order, so each bucket's run is ascending.
  for (const Vec3d& p : points) ++start_[bucket_of(p) + 1];
  for (size_t b = 0; b < buckets; ++b) start_[b + 1] += start_[b];
  std::vector<uint32_t>& fill = visited_;  // borrowed as the write cursors, reset below
  for (size_t b = 0; b < buckets; ++b) fill[b] = start_[b];
  for (size_t i = 0; i < points.size(); ++i) order_[fill[bucket_of(points[i])]++] = static_cast<int32_t>(i);
  std::fill(visited_.begin(), visited_.end(), 0u);
  stamp_ = 0;
}

void PointGrid::Near(const Vec3d& center, double radius_mm, std::vector<int32_t>* out) const {
  out->clear();
  if (points_.empty() || !(radius_mm >= 0.0)) return;
  const double r2 = radius_mm * radius_mm;
  auto lo = [&](double c) { return static_cast<int64_t>(std::floor((c - radius_mm) * inv_cell_)); };
  auto hi = [&](double c) { return static_cast<int64_t>(std::floor((c + radius_mm) * inv_cell_)); };
  const int64_t x0 = lo(center.x), x1 = hi(center.x), y0 = lo(center.y), y1 = hi(center.y), z0 = lo(center.z),
                z1 = hi(center.z);
  const double cells = static_cast<double>(x1 - x0 + 1) * static_cast<double>(y1 - y0 + 1) * static_cast<double>(z1 - z0 + 1);
  if (!(cells <= static_cast<double>(mask_ + 1))) {
    // A ball wider than the table: every point is a candidate anyway.
    for (size_t i = 0; i < points_.size(); ++i) {
      const Vec3d d = points_[i] - center;
      if (glm::dot(d, d) <= r2) out->push_back(static_cast<int32_t>(i));
    }
    return;
  }
  if (++stamp_ == 0) {  // wrapped: forget every old mark
    std::fill(visited_.begin(), visited_.end(), 0u);
    stamp_ = 1;
  }
  for (int64_t x = x0; x <= x1; ++x)
    for (int64_t y = y0; y <= y1; ++y)
      for (int64_t z = z0; z <= z1; ++z) {
        const size_t b = Bucket(x, y, z);
        if (visited_[b] == stamp_) continue;  // another cell of this ball shares the bucket
        visited_[b] = stamp_;
        for (uint32_t k = start_[b]; k < start_[b + 1]; ++k) {
          const int32_t i = order_[k];
          const Vec3d d = points_[static_cast<size_t>(i)] - center;
          if (glm::dot(d, d) <= r2) out->push_back(i);
        }
      }
  std::sort(out->begin(), out->end());
}

}  // namespace irmocap
