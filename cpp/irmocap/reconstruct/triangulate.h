#pragma once
// N-view triangulation: linear least squares on the viewing rays, then Gauss-Newton on the
// reprojection error in ideal (undistorted) pixels, each view weighed by its uncertainty.
#include <span>

#include "irmocap/camera/rig.h"

namespace irmocap {

struct Observation {
  const Camera* camera = nullptr;
  Vec2d undistorted_px{0.0};  // ideal pixel (distortion removed)
  double uncertainty_px = 0.0;  // 1-sigma beyond an isolated blob's (a split marker's, Marker2D::uncertainty_px)
};

// An isolated blob centroid's error (1 sigma, px): the weight of a view with no stated
// uncertainty, and the floor under every view's. Views weigh 1 / (floor^2 + uncertainty^2).
inline constexpr double kCentroidSigmaPx = 0.05;

struct TriangulationResult {
  Vec3d point{0.0};
  double rms_error_px = 0.0;
  bool ok = false;  // false: degenerate rays or the point is behind a camera
};

TriangulationResult Triangulate(std::span<const Observation> observations, int refine_iterations = 3);

// Reprojection residual (ideal pixels) of `point_in_world` in one view.
double ReprojectionError(const Camera& camera, const Vec3d& point_in_world, const Vec2d& undistorted_px);

}  // namespace irmocap
