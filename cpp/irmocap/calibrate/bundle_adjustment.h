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
  // Also estimate intrinsics: of every camera (refine_intrinsics), or of the cameras flagged in
  // refine_intrinsics_of_camera (one flag per camera; when not empty it replaces
  // refine_intrinsics). Estimated: the focal length, the principal point, k1 and k2; p1, p2 and k3
  // stay as given (wand data rarely tells them from the pose and k1).
  bool refine_intrinsics = false;
  std::vector<bool> refine_intrinsics_of_camera;
  // fx and fy separately; otherwise one focal length with fy/fx held at its given ratio (sensor
  // pixels are square to far better than a wand wave can measure; a free aspect ratio only adds
  // an unknown the focal length trades against).
  bool refine_aspect = false;
  // Gauge of the principal point, which trades against the camera's rotation when the wand is
  // seen mostly in the middle of the image: a prior towards its given value, under which a shift
  // of this many pixels costs as much as one observation 1 px off (negligible wherever the data
  // determine it), and bounds keeping it in the middle half of the image. The focal length is
  // bounded to [1/2, 2] times its given value, k1 and k2 to [-2, 2].
  double principal_point_prior_px = 30.0;
  double huber_px = 1.0;  // reprojection errors beyond this count linearly
  // Weight of a length residual: 1 mm of length error costs as much as this many pixels.
  double length_weight_px_per_mm = 1.0;
  int max_iterations = 100;
  double function_tolerance = 1e-12;
  void Check() const;  // throws std::invalid_argument
  // True if camera `camera`'s intrinsics are estimated.
  bool RefinesIntrinsicsOf(size_t camera) const;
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

// How well an adjustment determined one camera's intrinsics: standard deviations from the
// information matrix of that camera's pose and intrinsics with the 3D points marginalised out
// (the other cameras held), scaled by the camera's residual variance. Infinite where the data
// cannot tell the parameter apart from the others (a singular information matrix).
struct IntrinsicsUncertainty {
  bool refined = false;
  bool aspect_refined = false;
  double focal_sd_px = 0.0;  // fx (fy follows it unless the aspect is refined)
  double fy_sd_px = 0.0;     // only with the aspect refined
  double cx_sd_px = 0.0, cy_sd_px = 0.0;
  double k1_sd = 0.0, k2_sd = 0.0;
  // What those uncertainties (with the pose's, and their correlations) mean in the image: the
  // standard deviation of where the camera projects a point seen in an image corner (at the
  // median depth of its observations), the worst corner, in pixels.
  double corner_sd_px = 0.0;
};

// One entry per camera of `problem` (after BundleAdjust with the same options); cameras whose
// intrinsics were not refined get refined = false and zeros.
std::vector<IntrinsicsUncertainty> EstimateIntrinsicsUncertainty(const BundleProblem& problem,
                                                                 const BundleAdjustmentOptions& options);

// How well an adjustment determined every camera's pose, jointly: the covariance of all poses and
// refined intrinsics (the Cramer-Rao bound at the solution: the information matrix of every
// observation, wand length and principal point prior, the 3D points marginalised out, the gauge
// camera held, scaled by the residual variance), expressed for each camera as the expected
// error of its centre and rotation relative to the rig as a whole, i.e. after the rigid motion
// that best maps all camera centres onto their true places (the gauge the fixed camera sets
// is removed; a room alignment such as the L-frame's adds its own error). Unlike
// IntrinsicsUncertainty, nothing is held: errors that add up along a chain of narrow overlaps
// (a ring) are in it. Needs wand lengths (the scale); without any, every entry is not estimated.
struct PoseUncertainty {
  bool estimated = false;
  double centre_sd_mm = 0.0;    // RMS length of the centre's error vector
  double rotation_sd_deg = 0.0;  // RMS angle of the rotation error
  double focal_sd_percent = 0.0;  // of a refined camera's focal length (0 when held)
};
std::vector<PoseUncertainty> EstimatePoseUncertainty(const BundleProblem& problem,
                                                     const BundleAdjustmentOptions& options);

}  // namespace irmocap
