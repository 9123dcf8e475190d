#include "irmocap/geometry/cloud_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace irmocap {
namespace {

std::vector<int32_t> BruteForce(std::span<const Vec3d> points, const Vec3d& c, double r) {
  std::vector<int32_t> out;
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec3d d = points[i] - c;
    if (glm::dot(d, d) <= r * r) out.push_back(static_cast<int32_t>(i));
  }
  return out;
}

TEST(CloudGrid, NearEqualsBruteForceOnRandomClouds) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3000.0, 3000.0), radius(0.0, 900.0), cell(20.0, 400.0);
  std::vector<int32_t> got;
  CloudGrid grid;
  for (int cloud = 0; cloud < 40; ++cloud) {
    std::vector<Vec3d> points(static_cast<size_t>(cloud * 7));
    for (Vec3d& p : points) p = Vec3d(u(rng), u(rng), 0.3 * u(rng) + 1000.0);
    // Duplicates and points on cell boundaries too.
    if (points.size() > 3) {
      points[1] = points[0];
      points[2] = Vec3d(200.0, -400.0, 0.0);
    }
    grid.Build(points, cell(rng));
    for (int q = 0; q < 50; ++q) {
      const Vec3d c = q % 5 == 0 && !points.empty() ? points[static_cast<size_t>(q) % points.size()]
                                                     : Vec3d(u(rng), u(rng), u(rng));
      const double r = q % 7 == 0 ? 0.0 : radius(rng);
      grid.Near(c, r, &got);
      const std::vector<int32_t> expected = BruteForce(points, c, r);
      EXPECT_EQ(got, expected) << "cloud " << cloud << " query " << q;
      std::vector<int32_t> visited;
      grid.ForEachNear(c, r, [&](int32_t i, double d2) {
        visited.push_back(i);
        const Vec3d d = points[static_cast<size_t>(i)] - c;
        EXPECT_EQ(d2, glm::dot(d, d));
      });
      std::sort(visited.begin(), visited.end());
      EXPECT_EQ(visited, expected) << "each point within the ball once";
    }
    // A ball larger than the table falls back to the scan, same answer.
    grid.Near(Vec3d(0.0), 1e6, &got);
    EXPECT_EQ(got, BruteForce(points, Vec3d(0.0), 1e6));
  }
}

TEST(CloudGrid, EmptyCloudAndRebuild) {
  CloudGrid grid;
  std::vector<int32_t> got{5};
  grid.Build({}, 100.0);
  grid.Near(Vec3d(0.0), 1000.0, &got);
  EXPECT_TRUE(got.empty());
  const std::vector<Vec3d> points{{0, 0, 0}, {50, 0, 0}, {500, 0, 0}};
  grid.Build(points, 100.0);
  grid.Near(Vec3d(0.0), 60.0, &got);
  EXPECT_EQ(got, (std::vector<int32_t>{0, 1}));
  grid.Near(Vec3d(0.0), 50.0, &got);
  EXPECT_EQ(got, (std::vector<int32_t>{0, 1})) << "the surface counts as inside";
  EXPECT_THROW(grid.Build(points, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
