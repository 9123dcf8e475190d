#include "irmocap/calibrate/bundle_adjustment.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

// Parameter blocks: pose = [angle-axis (3), translation (3)] cam_from_world;
// intrinsics = [fx, fy, cx, cy, k1, k2, p1, p2, k3].
constexpr int kPoseSize = 6;
constexpr int kIntrinsicsSize = 9;

// Projection of camera_model.h (OpenCV's pinhole + Brown-Conrady), written for Ceres' jets.
// intrinsics = [fx, fy, cx, cy, k1, k2, p1, p2, k3].
template <typename T, typename K>
bool ProjectResidual(const T* pose, const K* intrinsics, const T* point, const Vec2d& observed_px, T* residual) {
  T p[3];
  ceres::AngleAxisRotatePoint(pose, point, p);
  p[0] += pose[3];
  p[1] += pose[4];
  p[2] += pose[5];
  if (p[2] <= T(0)) {
    residual[0] = residual[1] = T(1e3);  // behind the camera: a large, smooth penalty
    return true;
  }
  const T x = p[0] / p[2], y = p[1] / p[2];
  const T r2 = x * x + y * y;
  const T radial = T(1) + r2 * (intrinsics[4] + r2 * (intrinsics[5] + r2 * intrinsics[8]));
  const T xd = x * radial + T(2) * intrinsics[6] * x * y + intrinsics[7] * (r2 + T(2) * x * x);
  const T yd = y * radial + intrinsics[6] * (r2 + T(2) * y * y) + T(2) * intrinsics[7] * x * y;
  residual[0] = intrinsics[0] * xd + intrinsics[2] - T(observed_px.x);
  residual[1] = intrinsics[1] * yd + intrinsics[3] - T(observed_px.y);
  return true;
}

// Intrinsics estimated too: a parameter block.
struct ReprojectionCost {
  explicit ReprojectionCost(const Vec2d& observed) : observed_px(observed) {}
  template <typename T>
  bool operator()(const T* pose, const T* intrinsics, const T* point, T* residual) const {
    return ProjectResidual(pose, intrinsics, point, observed_px, residual);
  }
  Vec2d observed_px;
};

// Intrinsics held: constants in the functor, so automatic differentiation carries 9 partials
// per residual instead of 18 (about twice as fast).
struct FixedIntrinsicsReprojectionCost {
  FixedIntrinsicsReprojectionCost(const Vec2d& observed, const std::array<double, 9>& k)
      : observed_px(observed), intrinsics(k) {}
  template <typename T>
  bool operator()(const T* pose, const T* point, T* residual) const {
    return ProjectResidual(pose, intrinsics.data(), point, observed_px, residual);
  }
  Vec2d observed_px;
  std::array<double, 9> intrinsics;
};

struct LengthCost {
  LengthCost(double length, double weight) : length_mm(length), weight_px_per_mm(weight) {}
  template <typename T>
  bool operator()(const T* a, const T* b, T* residual) const {
    const T dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    residual[0] = T(weight_px_per_mm) * (ceres::sqrt(dx * dx + dy * dy + dz * dz + T(1e-12)) - T(length_mm));
    return true;
  }
  double length_mm;
  double weight_px_per_mm;
};

std::array<double, kPoseSize> PoseBlock(const Rigid3& cam_from_world) {
  // ceres' rotation helpers take row-major matrices via RotationMatrixToAngleAxis(ColumnMajor...).
  double column_major[9];
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) column_major[c * 3 + r] = cam_from_world.rotation[c][r];
  std::array<double, kPoseSize> block{};
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(static_cast<const double*>(column_major)),
                                   block.data());
  block[3] = cam_from_world.translation.x;
  block[4] = cam_from_world.translation.y;
  block[5] = cam_from_world.translation.z;
  return block;
}

Rigid3 RigidFromPoseBlock(const std::array<double, kPoseSize>& block) {
  double column_major[9];
  ceres::AngleAxisToRotationMatrix(block.data(), ceres::ColumnMajorAdapter3x3(column_major));
  Rigid3 pose;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) pose.rotation[c][r] = column_major[c * 3 + r];
  pose.translation = Vec3d(block[3], block[4], block[5]);
  return pose;
}

std::array<double, kIntrinsicsSize> IntrinsicsBlock(const CameraModel& m) {
  return {m.fx, m.fy, m.cx, m.cy, m.distortion[0], m.distortion[1], m.distortion[2], m.distortion[3], m.distortion[4]};
}

void CopyIntrinsics(const std::array<double, kIntrinsicsSize>& b, CameraModel& m) {
  m.fx = b[0];
  m.fy = b[1];
  m.cx = b[2];
  m.cy = b[3];
  for (int k = 0; k < 5; ++k) m.distortion[k] = b[4 + k];
}

double Rms(const std::vector<double>& errors) {
  double sum = 0.0;
  size_t n = 0;
  for (double e : errors) {
    if (!std::isfinite(e)) continue;
    sum += e * e;
    ++n;
  }
  return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

}  // namespace

void BundleAdjustmentOptions::Check() const {
  IRMOCAP_THROW_CHECK(huber_px > 0.0) << "huber_px must be > 0, got " << huber_px;
  IRMOCAP_THROW_CHECK(length_weight_px_per_mm > 0.0)
      << "length_weight_px_per_mm must be > 0, got " << length_weight_px_per_mm;
  IRMOCAP_THROW_CHECK(max_iterations > 0) << "max_iterations must be > 0, got " << max_iterations;
}

std::vector<double> ReprojectionErrors(const BundleProblem& problem) {
  std::vector<double> errors;
  errors.reserve(problem.observations.size());
  for (const BundleObservation& o : problem.observations) {
    const Camera& camera = problem.cameras[o.camera];
    const Vec3d point = problem.points[o.point];
    if (camera.DepthOf(point) <= 0.0) {
      errors.push_back(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    errors.push_back(glm::length(camera.ProjectWorld(point) - o.pixel));
  }
  return errors;
}

BundleAdjustmentSummary BundleAdjust(BundleProblem& problem, const BundleAdjustmentOptions& options) {
  options.Check();
  const size_t num_cameras = problem.cameras.size();
  IRMOCAP_THROW_CHECK(num_cameras >= 1) << "bundle adjustment needs cameras";
  IRMOCAP_THROW_CHECK(options.fixed_camera >= 0 && static_cast<size_t>(options.fixed_camera) < num_cameras)
      << "fixed_camera " << options.fixed_camera << " is not a camera index";
  for (int also : options.also_fixed_cameras)
    IRMOCAP_THROW_CHECK(also >= 0 && static_cast<size_t>(also) < num_cameras) << "also_fixed_cameras: " << also
                                                                                << " is not a camera index";
  for (const BundleObservation& o : problem.observations) {
    IRMOCAP_THROW_CHECK(o.camera < num_cameras && o.point < problem.points.size())
        << "an observation refers to camera " << o.camera << " / point " << o.point << " which does not exist";
  }
  for (const BundleLengthConstraint& l : problem.lengths) {
    IRMOCAP_THROW_CHECK(l.point_a < problem.points.size() && l.point_b < problem.points.size() && l.length_mm > 0)
        << "a length constraint refers to a missing point or has a length <= 0";
  }
  {
    std::vector<bool> in_length(problem.points.size(), false);
    for (const BundleLengthConstraint& l : problem.lengths) {
      IRMOCAP_THROW_CHECK(l.point_a != l.point_b && !in_length[l.point_a] && !in_length[l.point_b])
          << "each point may be in at most one length constraint (one wand per point)";
      in_length[l.point_a] = in_length[l.point_b] = true;
    }
  }
  const auto start = std::chrono::steady_clock::now();
  BundleAdjustmentSummary summary;
  summary.initial_rms_px = Rms(ReprojectionErrors(problem));

  std::vector<std::array<double, kPoseSize>> poses(num_cameras);
  std::vector<std::array<double, kIntrinsicsSize>> intrinsics(num_cameras);
  for (size_t c = 0; c < num_cameras; ++c) {
    poses[c] = PoseBlock(problem.cameras[c].cam_from_world);
    intrinsics[c] = IntrinsicsBlock(problem.cameras[c].model);
  }
  std::vector<std::array<double, 3>> points(problem.points.size());
  for (size_t i = 0; i < points.size(); ++i) points[i] = {problem.points[i].x, problem.points[i].y, problem.points[i].z};

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem ceres_problem(problem_options);
  // One loss object per residual: Ceres owns them (shared ownership is not allowed with TAKE_OWNERSHIP).
  for (const BundleObservation& o : problem.observations) {
    if (options.refine_intrinsics) {
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, kPoseSize, kIntrinsicsSize, 3>(
          new ReprojectionCost(o.pixel));
      ceres_problem.AddResidualBlock(cost, new ceres::HuberLoss(options.huber_px), poses[o.camera].data(),
                                     intrinsics[o.camera].data(), points[o.point].data());
    } else {
      auto* cost = new ceres::AutoDiffCostFunction<FixedIntrinsicsReprojectionCost, 2, kPoseSize, 3>(
          new FixedIntrinsicsReprojectionCost(o.pixel, intrinsics[o.camera]));
      ceres_problem.AddResidualBlock(cost, new ceres::HuberLoss(options.huber_px), poses[o.camera].data(),
                                     points[o.point].data());
    }
  }
  for (const BundleLengthConstraint& l : problem.lengths) {
    auto* cost = new ceres::AutoDiffCostFunction<LengthCost, 1, 3, 3>(
        new LengthCost(l.length_mm, options.length_weight_px_per_mm));
    ceres_problem.AddResidualBlock(cost, nullptr, points[l.point_a].data(), points[l.point_b].data());
  }

  // Gauge: the fixed camera's pose; the scale from lengths or from one camera's distance.
  const int fixed = options.fixed_camera;
  for (size_t c = 0; c < num_cameras; ++c) {
    if (!ceres_problem.HasParameterBlock(poses[c].data())) continue;
    if (static_cast<int>(c) == fixed) ceres_problem.SetParameterBlockConstant(poses[c].data());
    for (int also : options.also_fixed_cameras)
      if (also == static_cast<int>(c)) ceres_problem.SetParameterBlockConstant(poses[c].data());
    if (options.refine_intrinsics && ceres_problem.HasParameterBlock(intrinsics[c].data())) {
      ceres_problem.SetManifold(intrinsics[c].data(), new ceres::SubsetManifold(kIntrinsicsSize, {6, 7, 8}));
    }
  }
  if (problem.lengths.empty() && num_cameras >= 2 && options.also_fixed_cameras.empty()) {
    int scale_camera = options.scale_camera;
    if (scale_camera < 0) scale_camera = fixed == 0 ? 1 : 0;
    IRMOCAP_THROW_CHECK(static_cast<size_t>(scale_camera) < num_cameras && scale_camera != fixed)
        << "scale_camera " << scale_camera << " must be a camera other than the fixed one";
    IRMOCAP_CHECK(IsRotation(problem.cameras[fixed].cam_from_world.rotation, 1e-6));
    // With the fixed camera at the world origin the scale camera's translation norm is its
    // distance from it; hold that norm (a sphere manifold on the translation). Otherwise only
    // the direction moves, which in general also holds the distance within the gauge.
    if (ceres_problem.HasParameterBlock(poses[scale_camera].data())) {
      ceres_problem.SetManifold(poses[scale_camera].data(),
                                new ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::SphereManifold<3>>(
                                    ceres::EuclideanManifold<3>(), ceres::SphereManifold<3>()));
    }
  }

  ceres::Solver::Options solver_options;
  solver_options.num_threads = 1;  // bit-for-bit repeatable
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = 1e-14;
  solver_options.parameter_tolerance = 1e-12;
  solver_options.logging_type = ceres::SILENT;
  // Schur elimination needs an independent first group. Without length terms all points are;
  // with them, a length ties two points, so the second end of every wand joins the cameras and
  // the reduced system is large but sparse.
  std::vector<bool> second_end(points.size(), false);
  for (const BundleLengthConstraint& l : problem.lengths) second_end[l.point_b] = true;
  solver_options.linear_solver_type = problem.lengths.empty() ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (size_t i = 0; i < points.size(); ++i)
    if (ceres_problem.HasParameterBlock(points[i].data())) ordering->AddElementToGroup(points[i].data(), second_end[i] ? 1 : 0);
  for (size_t c = 0; c < num_cameras; ++c) {
    if (ceres_problem.HasParameterBlock(poses[c].data())) ordering->AddElementToGroup(poses[c].data(), 1);
    if (ceres_problem.HasParameterBlock(intrinsics[c].data())) ordering->AddElementToGroup(intrinsics[c].data(), 1);
  }
  solver_options.linear_solver_ordering.reset(ordering);

  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &ceres_problem, &ceres_summary);

  for (size_t c = 0; c < num_cameras; ++c) {
    problem.cameras[c].cam_from_world = RigidFromPoseBlock(poses[c]);
    CopyIntrinsics(intrinsics[c], problem.cameras[c].model);
  }
  for (size_t i = 0; i < points.size(); ++i) problem.points[i] = Vec3d(points[i][0], points[i][1], points[i][2]);

  summary.converged = ceres_summary.termination_type == ceres::CONVERGENCE;
  summary.iterations = static_cast<int>(ceres_summary.iterations.size());
  summary.message = ceres_summary.message;
  summary.final_rms_px = Rms(ReprojectionErrors(problem));
  summary.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace irmocap
