#pragma once
// Pinhole camera with Brown-Conrady distortion, exactly as OpenCV defines it
// (cv::projectPoints with distCoeffs = [k1 k2 p1 p2 k3]):
//   x = X/Z, y = Y/Z, r2 = x^2 + y^2
//   x' = x (1 + k1 r2 + k2 r2^2 + k3 r2^3) + 2 p1 x y + p2 (r2 + 2 x^2)
//   y' = y (1 + k1 r2 + k2 r2^2 + k3 r2^3) + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx x' + cx,  v = fy y' + cy
// Pixel coordinates: the centre of the top-left pixel is (0, 0).
#include <array>

#include "irmocap/geometry/types.h"

namespace irmocap {

struct CameraModel {
  int width = 0;   // image size, pixels
  int height = 0;
  double fx = 0.0, fy = 0.0;  // focal lengths, pixels
  double cx = 0.0, cy = 0.0;  // principal point, pixels
  std::array<double, 5> distortion{};  // k1 k2 p1 p2 k3

  bool HasDistortion() const;
  // Throws std::invalid_argument naming the bad value.
  void Check() const;

  // Normalized image coordinates (x/z, y/z) -> distorted normalized coordinates.
  Vec2d Distort(const Vec2d& normalized) const;
  // Inverse of Distort (Newton iterations; exact to ~1e-12 inside the image).
  Vec2d Undistort(const Vec2d& distorted_normalized) const;

  // Point in camera coordinates (mm) -> pixel. Points at z <= 0 give NaN.
  Vec2d Project(const Vec3d& point_in_cam) const;
  // Pixel -> undistorted normalized coordinates (x/z, y/z).
  Vec2d NormalizedFromPixel(const Vec2d& pixel) const;
  // Pixel -> unit viewing ray in camera coordinates.
  Vec3d RayFromPixel(const Vec2d& pixel) const;
  // Undistorted normalized coordinates -> ideal (distortion-free) pixel.
  Vec2d IdealPixelFromNormalized(const Vec2d& normalized) const {
    return {fx * normalized.x + cx, fy * normalized.y + cy};
  }
  // Pixel -> ideal (distortion removed) pixel: what `undistort points` means for centroids.
  Vec2d UndistortPixel(const Vec2d& pixel) const { return IdealPixelFromNormalized(NormalizedFromPixel(pixel)); }

  bool InImage(const Vec2d& pixel, double margin_px = 0.0) const {
    return pixel.x >= -0.5 + margin_px && pixel.y >= -0.5 + margin_px && pixel.x <= width - 0.5 - margin_px &&
           pixel.y <= height - 0.5 - margin_px;
  }
};

}  // namespace irmocap
