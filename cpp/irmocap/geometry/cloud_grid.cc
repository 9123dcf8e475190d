#include "irmocap/geometry/cloud_grid.h"

#include <algorithm>
#include <cmath>

#include "irmocap/util/check.h"

namespace irmocap {

void CloudGrid::Build(std::span<const Vec3d> points, double cell_mm) {
  IRMOCAP_THROW_CHECK(cell_mm > 0.0 && std::isfinite(cell_mm)) << "CloudGrid: cell_mm must be positive";
  points_ = points;
  cell_mm_ = cell_mm;
  inv_cell_ = 1.0 / cell_mm;
  if (points.size() <= kScanBelow) return;  // Near scans
  size_t buckets = 16;
  while (buckets < 2 * points.size()) buckets *= 2;
  mask_ = buckets - 1;
  buckets_.reserve(buckets);  // a query touches at most every bucket: no allocation in Near
  start_.assign(buckets + 1, 0);
  order_.resize(points.size());
  auto bucket_of = [&](const Vec3d& p) {
    return Bucket(FloorToInt(p.x * inv_cell_), FloorToInt(p.y * inv_cell_), FloorToInt(p.z * inv_cell_));
  };
  // Counting sort by bucket; points in index order, so each bucket's run is ascending.
  for (const Vec3d& p : points) ++start_[bucket_of(p) + 1];
  for (size_t b = 0; b < buckets; ++b) start_[b + 1] += start_[b];
  fill_.assign(start_.begin(), start_.end() - 1);
  for (size_t i = 0; i < points.size(); ++i) order_[fill_[bucket_of(points[i])]++] = static_cast<int32_t>(i);
}

bool CloudGrid::CollectBuckets(const Vec3d& center, double radius_mm) const {
  buckets_.clear();
  if (points_.size() <= kScanBelow || scan_only_for_testing_) return false;
  auto lo = [&](double c) { return FloorToInt((c - radius_mm) * inv_cell_); };
  auto hi = [&](double c) { return FloorToInt((c + radius_mm) * inv_cell_); };
  const int64_t x0 = lo(center.x), x1 = hi(center.x), y0 = lo(center.y), y1 = hi(center.y), z0 = lo(center.z),
                z1 = hi(center.z);
  const double cells = static_cast<double>(x1 - x0 + 1) * static_cast<double>(y1 - y0 + 1) * static_cast<double>(z1 - z0 + 1);
  if (!(cells <= static_cast<double>(mask_ + 1))) return false;
  // Distinct buckets only: two cells of one ball may share a bucket.
  for (int64_t x = x0; x <= x1; ++x)
    for (int64_t y = y0; y <= y1; ++y)
      for (int64_t z = z0; z <= z1; ++z) {
        const size_t b = Bucket(x, y, z);
        if (start_[b] != start_[b + 1] && std::find(buckets_.begin(), buckets_.end(), b) == buckets_.end())
          buckets_.push_back(b);
      }
  return true;
}

void CloudGrid::Near(const Vec3d& center, double radius_mm, std::vector<int32_t>* out) const {
  out->clear();
  if (points_.empty() || !(radius_mm >= 0.0)) return;
  if (points_.size() <= kScanBelow || scan_only_for_testing_) {
    // The scan without a branch per point (near or not is hard to predict): each index is
    // written, and kept by moving on past it. Ascending, as the scan gives them.
    const double r2 = radius_mm * radius_mm;
    out->resize(points_.size());
    int32_t* const kept = out->data();
    size_t count = 0;
    for (size_t i = 0; i < points_.size(); ++i) {
      const Vec3d d = points_[i] - center;
      kept[count] = static_cast<int32_t>(i);
      count += glm::dot(d, d) <= r2 ? 1 : 0;
    }
    out->resize(count);
    return;
  }
  ForEachNear(center, radius_mm, [&](int32_t i, double) { out->push_back(i); });
  // One bucket's run (and a scan) is ascending already.
  if (buckets_.size() > 1) std::sort(out->begin(), out->end());
}

}  // namespace irmocap
