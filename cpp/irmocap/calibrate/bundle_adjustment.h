#pragma once
// Bundle adjustment of camera poses (optionally intrinsics) and 3D points with Ceres.
// Residuals: reprojection error in distorted pixels with the rig's exact camera model
// (camera_model.h), under a Huber loss; optional wand-length terms tie pairs of points to a
// known distance (metric scale and rigidity). Deterministic: one thread, fixed ordering.
#include <cstdint>
#include <string>
#include <vector>

#include "irmocap/camera/rig.h"

namespace irmocap {

struct BundleObservation {
  uint32_t camera = 0;
  uint32_t point = 0;
  Vec2d pixel{0.0};  // distorted pixel, as the detector reports it
};

// |point_a - point_b| should be `length_mm`.
struct BundleLengthConstraint {
  uint32_t point_a = 0;
  uint32_t point_b = 0;
  double length_mm = 0.0;
};

struct BundleProblem {
  std::vector<Camera> cameras;  // initial guess in, result out
  std::vector<Vec3d> points;    // initial guess in, result out
  std::vector<BundleObservation> observations;
  std::vector<BundleLengthConstraint> lengths;
};

struct BundleAdjustmentOptions {
  // This camera's pose stays where it is (fixes the gauge: the world frame).
  int fixed_camera = 0;
  // Without length constraints the scale is free: this camera's distance from the fixed camera
  // is then held at its initial value. -1 = choose the first camera that is not fixed.
  int scale_camera = -1;
  // More cameras whose poses stay where they are (`calibrate refine`: the cameras that did not
  // move). With any, they and fixed_camera hold the scale too: scale_camera is not used.
  std::vector<int> also_fixed_cameras;
  // Also estimate fx, fy, cx, cy, k1, k2 per camera (p1, p2, k3 stay as given).
  bool refine_intrinsics = false;
  double huber_px = 1.0;  // reprojection errors beyond this count linearly
  // Weight of a length residual: 1 mm of length error costs as much as this many pixels.
  double length_weight_px_per_mm = 1.0;
  int max_iterations = 100;
  double function_tolerance = 1e-12;
  void Check() const;  // throws std::invalid_argument
};

struct BundleAdjustmentSummary {
  bool converged = false;
  int iterations = 0;
  double initial_rms_px = 0.0;  // over all observations
  double final_rms_px = 0.0;
  double time_s = 0.0;
  std::string message;  // Ceres' termination message
};

// Adjusts `problem` in place. Throws std::invalid_argument for indices out of range.
BundleAdjustmentSummary BundleAdjust(BundleProblem& problem, const BundleAdjustmentOptions& options);

// Per-observation reprojection error (distorted pixels); NaN if the point is behind the camera.
std::vector<double> ReprojectionErrors(const BundleProblem& problem);

}  // namespace irmocap
