#include "irmocap/reconstruct/point_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace irmocap {
namespace {

// What ForEachNear must call, worked out cell by cell from the points themselves: every point whose
// cell (clamped to the grid: points outside fall into the border cells) lies in the rows and columns
// the square of half-size r touches, rows then columns, each cell's points in index order.
std::vector<uint32_t> Expected(const std::vector<Vec2d>& points, int width, int height, double cell_px,
                               const Vec2d& pixel, double r) {
  const int columns = static_cast<int>(std::ceil(width / cell_px)), rows = static_cast<int>(std::ceil(height / cell_px));
  auto column = [&](double x) { return std::clamp(static_cast<int>(std::floor(x / cell_px)), 0, columns - 1); };
  auto row = [&](double y) { return std::clamp(static_cast<int>(std::floor(y / cell_px)), 0, rows - 1); };
  std::vector<uint32_t> out;
  for (int rr = row(pixel.y - r); rr <= row(pixel.y + r); ++rr)
    for (int cc = column(pixel.x - r); cc <= column(pixel.x + r); ++cc)
      for (size_t i = 0; i < points.size(); ++i)
        if (column(points[i].x) == cc && row(points[i].y) == rr) out.push_back(static_cast<uint32_t>(i));
  return out;
}

TEST(PointGrid, VisitsEveryPointOfTheCellsNearAPixelInOrderFrameAfterFrame) {
  // A 1280x1024 camera and 4 px cells (320 x 256 cells: 1280 words of occupancy bits): points in
  // clusters (several in one cell, neighbours across a 64-cell word), outside the image, and frames
  // with fewer points than the last (the last frame's cells must be gone).
  const int width = 1280, height = 1024;
  const double cell_px = 4.0;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> x(-20.0, width + 20.0), y(-20.0, height + 20.0), jitter(-6.0, 6.0);
  PointGrid grid;
  for (int frame = 0; frame < 12; ++frame) {
    std::vector<Vec2d> points;
    const int clusters = frame % 3 == 2 ? 3 : 40;
    for (int c = 0; c < clusters; ++c) {
      const Vec2d centre(x(rng), y(rng));
      for (int k = 0; k < 1 + c % 4; ++k) points.push_back(centre + Vec2d(jitter(rng), jitter(rng)));
    }
    points.push_back({255.5, 10.0});  // cells 63 and 64 of row 2: two words
    points.push_back({256.5, 10.0});
    grid.Build(points, width, height, cell_px);
    for (int q = 0; q < 200; ++q) {
      const Vec2d pixel = q < 100 ? points[static_cast<size_t>(q) % points.size()] + Vec2d(jitter(rng), jitter(rng))
                                  : Vec2d(x(rng), y(rng));
      const double r = q % 2 == 0 ? 3.0 : 9.5;
      std::vector<uint32_t> visited;
      grid.ForEachNear(pixel, r, [&](uint32_t i) { visited.push_back(i); });
      ASSERT_EQ(visited, Expected(points, width, height, cell_px, pixel, r)) << "frame " << frame << " query " << q;
      for (size_t i = 0; i < points.size(); ++i) {  // (the superset of the points within r)
        if (glm::length(points[i] - pixel) <= r)
          EXPECT_NE(std::find(visited.begin(), visited.end(), i), visited.end());
      }
    }
  }
  std::vector<uint32_t> visited;  // no point at all: nothing
  grid.Build({}, width, height, cell_px);
  grid.ForEachNear({640.0, 512.0}, 2000.0, [&](uint32_t i) { visited.push_back(i); });
  EXPECT_TRUE(visited.empty());
}

}  // namespace
}  // namespace irmocap
