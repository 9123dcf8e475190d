#pragma once
// A printed chessboard for intrinsic calibration, and where its corners lie on the board.
//
// Board frame (mm): origin at the first inner corner, x along a row of inner corners, y along a
// column, z = x cross y (into the board when x points right and y down in the image). Corners are
// ordered row by row: index = row * inner_corners_x + column, as cv::findChessboardCorners
// returns them for patternSize (inner_corners_x, inner_corners_y). The counts must differ: then the
// detected order is unique up to a 180-degree turn, which is a rigid motion of a planar board and
// harmless for intrinsics (a square board could also be read transposed, a mirror image).
#include <vector>

#include "irmocap/geometry/types.h"

namespace irmocap {

struct CalibrationBoard {
  int inner_corners_x = 9;  // inner corners along a row (squares per row - 1)
  int inner_corners_y = 6;  // inner corners along a column
  double square_mm = 25.0;  // edge of one square, as printed (measure it: the scale of the poses)

  // Throws std::invalid_argument naming the bad value.
  void Check() const;

  int NumCorners() const { return inner_corners_x * inner_corners_y; }
  // Inner corners in the board frame (z = 0), row by row.
  std::vector<Vec3d> CornersInBoard() const;
  // Outer edge of the squares in the board frame: x in [min_x, max_x] and likewise for y.
  double MinXMm() const { return -square_mm; }
  double MaxXMm() const { return inner_corners_x * square_mm; }
  double MinYMm() const { return -square_mm; }
  double MaxYMm() const { return inner_corners_y * square_mm; }
  // True if (x, y) in the board frame lies on a black square; the square holding the board
  // origin's top-left neighbour (x, y < 0) is black. Points outside the squares are not black.
  bool IsBlackAt(double x_mm, double y_mm) const;
};

}  // namespace irmocap
