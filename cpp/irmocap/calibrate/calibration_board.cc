#include "irmocap/calibrate/calibration_board.h"

#include <cmath>

#include "irmocap/util/check.h"

namespace irmocap {

void CalibrationBoard::Check() const {
  IRMOCAP_THROW_CHECK(inner_corners_x >= 2 && inner_corners_y >= 2)
      << "a chessboard needs at least 2 x 2 inner corners, got " << inner_corners_x << " x " << inner_corners_y
      << " (count the corners where four squares meet, not the squares)";
  IRMOCAP_THROW_CHECK(inner_corners_x != inner_corners_y)
      << "inner_corners_x and inner_corners_y are both " << inner_corners_x
      << ": a square board's corners can be read transposed (a mirror image); use different counts (e.g. 9 x 6)";
  IRMOCAP_THROW_CHECK(std::isfinite(square_mm) && square_mm > 0.0)
      << "square_mm must be positive (the printed square size in mm), got " << square_mm;
}

std::vector<Vec3d> CalibrationBoard::CornersInBoard() const {
  std::vector<Vec3d> corners;
  corners.reserve(static_cast<size_t>(NumCorners()));
  for (int row = 0; row < inner_corners_y; ++row)
    for (int col = 0; col < inner_corners_x; ++col) corners.emplace_back(col * square_mm, row * square_mm, 0.0);
  return corners;
}

bool CalibrationBoard::IsBlackAt(double x_mm, double y_mm) const {
  if (!(x_mm >= MinXMm() && x_mm < MaxXMm() && y_mm >= MinYMm() && y_mm < MaxYMm())) return false;
  // Square indices counted from the outer top-left square (0, 0), which is black.
  const auto i = static_cast<long>(std::floor(x_mm / square_mm)) + 1;
  const auto j = static_cast<long>(std::floor(y_mm / square_mm)) + 1;
  return (i + j) % 2 == 0;
}

}  // namespace irmocap
