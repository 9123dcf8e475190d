#pragma once
// N-view triangulation: linear least squares on the viewing rays, then Gauss-Newton on the
// reprojection error in ideal (undistorted) pixels, each view weighed by its uncertainty.
#include <span>

#include "irmocap/camera/rig.h"

namespace irmocap {

// A view's share of the linear step: its viewing ray's projector I - d d^T (d the ray's unit direction
// in the world) and that projector times the camera's centre. A caller that triangulates the same 2D
// point many times (the reconstructor: every candidate through it) computes it once (RayTermsOf, the
// same numbers Triangulate would compute) and hands it in.
struct RayTerms {
  Mat3d projector{0.0};
  Vec3d projector_times_center{0.0};
};
RayTerms RayTermsOf(const Camera& camera, const Vec2d& undistorted_px);

struct Observation {
  const Camera* camera = nullptr;
  Vec2d undistorted_px{0.0};  // ideal pixel (distortion removed)
  double uncertainty_px = 0.0;  // 1-sigma beyond an isolated blob's (a split marker's, Marker2D::uncertainty_px)
  const RayTerms* ray = nullptr;  // optional: RayTermsOf(*camera, undistorted_px), computed beforehand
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
