#include "irmocap/calibrate/bundle_adjustment.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>

#include <algorithm>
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

// Intrinsics estimated: a parameter block [f, cx, cy, k1, k2] with fy = aspect * f, or, with
// kAspect, [fx, fy, cx, cy, k1, k2]; p1, p2 and k3 are constants.
template <bool kAspect>
struct RefinedIntrinsicsReprojectionCost {
  static constexpr int kBlockSize = kAspect ? 6 : 5;
  RefinedIntrinsicsReprojectionCost(const Vec2d& observed, double aspect_ratio, double p1_, double p2_, double k3_)
      : observed_px(observed), aspect(aspect_ratio), p1(p1_), p2(p2_), k3(k3_) {}
  template <typename T>
  bool operator()(const T* pose, const T* k, const T* point, T* residual) const {
    constexpr int o = kAspect ? 1 : 0;
    const T full[9] = {k[0], kAspect ? k[1] : T(aspect) * k[0], k[1 + o], k[2 + o], k[3 + o], k[4 + o],
                       T(p1), T(p2), T(k3)};
    return ProjectResidual(pose, full, point, observed_px, residual);
  }
  Vec2d observed_px;
  double aspect, p1, p2, k3;
};

// The principal point's prior (see BundleAdjustmentOptions::principal_point_prior_px).
struct PrincipalPointPrior {
  PrincipalPointPrior(double cx, double cy, double sigma, int offset) : cx0(cx), cy0(cy), sigma_px(sigma), o(offset) {}
  template <typename T>
  bool operator()(const T* k, T* residual) const {
    residual[0] = (k[o] - T(cx0)) / T(sigma_px);
    residual[1] = (k[o + 1] - T(cy0)) / T(sigma_px);
    return true;
  }
  double cx0, cy0, sigma_px;
  int o;
};

// Every partial derivative of one projection (for the uncertainty estimate).
struct ProjectionCost {
  template <typename T>
  bool operator()(const T* pose, const T* intrinsics, const T* point, T* residual) const {
    return ProjectResidual(pose, intrinsics, point, Vec2d(0.0), residual);
  }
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

// The refined parameters of a camera, laid out as RefinedIntrinsicsReprojectionCost reads them.
std::vector<double> RefinedBlock(const CameraModel& m, bool aspect) {
  if (aspect) return {m.fx, m.fy, m.cx, m.cy, m.distortion[0], m.distortion[1]};
  return {m.fx, m.cx, m.cy, m.distortion[0], m.distortion[1]};
}

void CopyRefined(const std::vector<double>& b, bool aspect, CameraModel& m) {
  const double ratio = m.fy / m.fx;
  const int o = aspect ? 1 : 0;
  m.fx = b[0];
  m.fy = aspect ? b[1] : ratio * b[0];
  m.cx = b[1 + o];
  m.cy = b[2 + o];
  m.distortion[0] = b[3 + o];
  m.distortion[1] = b[4 + o];
}

std::array<double, kIntrinsicsSize> IntrinsicsBlock(const CameraModel& m) {
  return {m.fx, m.fy, m.cx, m.cy, m.distortion[0], m.distortion[1], m.distortion[2], m.distortion[3], m.distortion[4]};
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
  IRMOCAP_THROW_CHECK(principal_point_prior_px > 0.0)
      << "principal_point_prior_px must be > 0, got " << principal_point_prior_px;
}

bool BundleAdjustmentOptions::RefinesIntrinsicsOf(size_t camera) const {
  if (refine_intrinsics_of_camera.empty()) return refine_intrinsics;
  return camera < refine_intrinsics_of_camera.size() && refine_intrinsics_of_camera[camera];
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
  IRMOCAP_THROW_CHECK(options.refine_intrinsics_of_camera.empty() || options.refine_intrinsics_of_camera.size() == num_cameras)
      << "refine_intrinsics_of_camera has " << options.refine_intrinsics_of_camera.size() << " flags for "
      << num_cameras << " cameras";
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

  // Every parameter in one buffer, points first, then poses, then refined intrinsics, in index
  // order: Ceres orders the blocks of an elimination group by address, so separate allocations
  // (whose addresses differ from run to run) would change the order of the sums, and the last bits.
  const size_t refined_size = options.refine_aspect ? 6 : 5;
  const size_t num_points = problem.points.size();
  std::vector<double> parameters(3 * num_points + (kPoseSize + refined_size) * num_cameras, 0.0);
  std::vector<std::array<double, kIntrinsicsSize>> intrinsics(num_cameras);
  std::vector<bool> refines(num_cameras, false);
  double* const point_base = parameters.data();
  double* const pose_base = point_base + 3 * num_points;
  double* const refined_base = pose_base + kPoseSize * num_cameras;
  const auto point_block = [&](size_t i) { return point_base + 3 * i; };
  const auto pose_block = [&](size_t c) { return pose_base + kPoseSize * c; };
  const auto refined_block = [&](size_t c) { return refined_base + refined_size * c; };
  for (size_t c = 0; c < num_cameras; ++c) {
    const std::array<double, kPoseSize> pose = PoseBlock(problem.cameras[c].cam_from_world);
    std::copy(pose.begin(), pose.end(), pose_block(c));
    intrinsics[c] = IntrinsicsBlock(problem.cameras[c].model);
    refines[c] = options.RefinesIntrinsicsOf(c);
    const std::vector<double> r = RefinedBlock(problem.cameras[c].model, options.refine_aspect);
    std::copy(r.begin(), r.end(), refined_block(c));
  }
  for (size_t i = 0; i < num_points; ++i) {
    point_block(i)[0] = problem.points[i].x;
    point_block(i)[1] = problem.points[i].y;
    point_block(i)[2] = problem.points[i].z;
  }

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem ceres_problem(problem_options);
  // One loss object per residual: Ceres owns them (shared ownership is not allowed with TAKE_OWNERSHIP).
  for (const BundleObservation& o : problem.observations) {
    if (refines[o.camera]) {
      const CameraModel& m = problem.cameras[o.camera].model;
      const double aspect = m.fy / m.fx;
      ceres::CostFunction* cost = nullptr;
      if (options.refine_aspect) {
        using Cost = RefinedIntrinsicsReprojectionCost<true>;
        cost = new ceres::AutoDiffCostFunction<Cost, 2, kPoseSize, Cost::kBlockSize, 3>(
            new Cost(o.pixel, aspect, m.distortion[2], m.distortion[3], m.distortion[4]));
      } else {
        using Cost = RefinedIntrinsicsReprojectionCost<false>;
        cost = new ceres::AutoDiffCostFunction<Cost, 2, kPoseSize, Cost::kBlockSize, 3>(
            new Cost(o.pixel, aspect, m.distortion[2], m.distortion[3], m.distortion[4]));
      }
      ceres_problem.AddResidualBlock(cost, new ceres::HuberLoss(options.huber_px), pose_block(o.camera),
                                     refined_block(o.camera), point_block(o.point));
    } else {
      auto* cost = new ceres::AutoDiffCostFunction<FixedIntrinsicsReprojectionCost, 2, kPoseSize, 3>(
          new FixedIntrinsicsReprojectionCost(o.pixel, intrinsics[o.camera]));
      ceres_problem.AddResidualBlock(cost, new ceres::HuberLoss(options.huber_px), pose_block(o.camera),
                                     point_block(o.point));
    }
  }
  for (const BundleLengthConstraint& l : problem.lengths) {
    auto* cost = new ceres::AutoDiffCostFunction<LengthCost, 1, 3, 3>(
        new LengthCost(l.length_mm, options.length_weight_px_per_mm));
    ceres_problem.AddResidualBlock(cost, nullptr, point_block(l.point_a), point_block(l.point_b));
  }

  // Gauge: the fixed camera's pose; the scale from lengths or from one camera's distance.
  const int fixed = options.fixed_camera;
  for (size_t c = 0; c < num_cameras; ++c) {
    if (!ceres_problem.HasParameterBlock(pose_block(c))) continue;
    if (static_cast<int>(c) == fixed) ceres_problem.SetParameterBlockConstant(pose_block(c));
    for (int also : options.also_fixed_cameras)
      if (also == static_cast<int>(c)) ceres_problem.SetParameterBlockConstant(pose_block(c));
    if (refines[c] && ceres_problem.HasParameterBlock(refined_block(c))) {
      // Bounds and the principal point's prior: the gauge of the intrinsics (see the options).
      const CameraModel& m = problem.cameras[c].model;
      double* block = refined_block(c);
      const int o = options.refine_aspect ? 1 : 0;
      // (Widened to contain the start: Ceres refuses a start outside its bounds.)
      const auto bound = [&](int index, double lower, double upper) {
        ceres_problem.SetParameterLowerBound(block, index, std::min(lower, block[index]));
        ceres_problem.SetParameterUpperBound(block, index, std::max(upper, block[index]));
      };
      for (int f = 0; f <= o; ++f) bound(f, 0.5 * block[f], 2.0 * block[f]);
      bound(1 + o, 0.25 * m.width, 0.75 * m.width);
      bound(2 + o, 0.25 * m.height, 0.75 * m.height);
      bound(3 + o, -2.0, 2.0);
      bound(4 + o, -2.0, 2.0);
      auto* prior_functor = new PrincipalPointPrior(m.cx, m.cy, options.principal_point_prior_px, 1 + o);
      ceres::CostFunction* prior = nullptr;
      if (options.refine_aspect) {
        prior = new ceres::AutoDiffCostFunction<PrincipalPointPrior, 2, 6>(prior_functor);
      } else {
        prior = new ceres::AutoDiffCostFunction<PrincipalPointPrior, 2, 5>(prior_functor);
      }
      ceres_problem.AddResidualBlock(prior, nullptr, block);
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
    if (ceres_problem.HasParameterBlock(pose_block(scale_camera))) {
      ceres_problem.SetManifold(pose_block(scale_camera),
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
  std::vector<bool> second_end(num_points, false);
  for (const BundleLengthConstraint& l : problem.lengths) second_end[l.point_b] = true;
  solver_options.linear_solver_type = problem.lengths.empty() ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (size_t i = 0; i < num_points; ++i)
    if (ceres_problem.HasParameterBlock(point_block(i))) ordering->AddElementToGroup(point_block(i), second_end[i] ? 1 : 0);
  for (size_t c = 0; c < num_cameras; ++c) {
    if (ceres_problem.HasParameterBlock(pose_block(c))) ordering->AddElementToGroup(pose_block(c), 1);
    if (refines[c] && ceres_problem.HasParameterBlock(refined_block(c))) ordering->AddElementToGroup(refined_block(c), 1);
  }
  solver_options.linear_solver_ordering.reset(ordering);

  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &ceres_problem, &ceres_summary);

  for (size_t c = 0; c < num_cameras; ++c) {
    std::array<double, kPoseSize> pose;
    std::copy(pose_block(c), pose_block(c) + kPoseSize, pose.begin());
    problem.cameras[c].cam_from_world = RigidFromPoseBlock(pose);
    if (refines[c]) {
      CopyRefined(std::vector<double>(refined_block(c), refined_block(c) + refined_size), options.refine_aspect,
                  problem.cameras[c].model);
    }
  }
  for (size_t i = 0; i < num_points; ++i) problem.points[i] = Vec3d(point_block(i)[0], point_block(i)[1], point_block(i)[2]);

  summary.converged = ceres_summary.termination_type == ceres::CONVERGENCE;
  summary.iterations = static_cast<int>(ceres_summary.iterations.size());
  summary.message = ceres_summary.message;
  summary.final_rms_px = Rms(ReprojectionErrors(problem));
  summary.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

std::vector<IntrinsicsUncertainty> EstimateIntrinsicsUncertainty(const BundleProblem& problem,
                                                                 const BundleAdjustmentOptions& options) {
  using Matrix = Eigen::MatrixXd;
  const size_t num_cameras = problem.cameras.size();
  std::vector<IntrinsicsUncertainty> out(num_cameras);
  bool any = false;
  for (size_t c = 0; c < num_cameras; ++c) any = any || options.RefinesIntrinsicsOf(c);
  if (!any) return out;
  const bool aspect = options.refine_aspect;
  const int k = aspect ? 6 : 5;  // refined intrinsics per camera
  // The Jacobian of every observation w.r.t. pose (6), all 9 intrinsics and the point (3).
  ceres::AutoDiffCostFunction<ProjectionCost, 2, kPoseSize, kIntrinsicsSize, 3> projection(new ProjectionCost);
  struct Jacobians {
    Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor> pose;
    Eigen::Matrix<double, 2, kIntrinsicsSize, Eigen::RowMajor> intrinsics;
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> point;
    bool ok = false;
  };
  std::vector<std::array<double, kPoseSize>> poses(num_cameras);
  std::vector<std::array<double, kIntrinsicsSize>> intrinsics(num_cameras);
  for (size_t c = 0; c < num_cameras; ++c) {
    poses[c] = PoseBlock(problem.cameras[c].cam_from_world);
    intrinsics[c] = IntrinsicsBlock(problem.cameras[c].model);
  }
  const std::vector<double> errors = ReprojectionErrors(problem);
  std::vector<Jacobians> jacobians(problem.observations.size());
  std::vector<Eigen::Matrix3d> point_information(problem.points.size(), Eigen::Matrix3d::Zero());
  std::vector<double> sum_sq(num_cameras, 0.0);
  std::vector<size_t> count(num_cameras, 0);
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    if (!std::isfinite(errors[i])) continue;
    const BundleObservation& o = problem.observations[i];
    const double point[3] = {problem.points[o.point].x, problem.points[o.point].y, problem.points[o.point].z};
    const double* parameters[3] = {poses[o.camera].data(), intrinsics[o.camera].data(), point};
    double residual[2];
    Jacobians& j = jacobians[i];
    double* blocks[3] = {j.pose.data(), j.intrinsics.data(), j.point.data()};
    j.ok = projection.Evaluate(parameters, residual, blocks);
    if (!j.ok) continue;
    point_information[o.point] += j.point.transpose() * j.point;
    sum_sq[o.camera] += errors[i] * errors[i];
    ++count[o.camera];
  }
  // Each camera: its information matrix over [pose, refined intrinsics], points marginalised
  // (Schur complement), other cameras held. The gauge camera's pose is free here too: holding
  // the others and moving it is the same freedom as moving the world.
  for (size_t c = 0; c < num_cameras; ++c) {
    if (!options.RefinesIntrinsicsOf(c)) continue;
    IntrinsicsUncertainty& u = out[c];
    u.refined = true;
    u.aspect_refined = aspect;
    const CameraModel& m = problem.cameras[c].model;
    const double ratio = m.fy / m.fx;
    const int pose_size = kPoseSize;
    const int n = pose_size + k;
    // Intrinsics columns of the refined parameterization from the 9 full ones.
    const auto camera_jacobian = [&](const Jacobians& j) {
      Eigen::Matrix<double, 2, Eigen::Dynamic> jc(2, n);
      if (pose_size) jc.leftCols(kPoseSize) = j.pose;
      const int o = aspect ? 1 : 0;
      jc.col(pose_size) = aspect ? j.intrinsics.col(0) : Eigen::Vector2d(j.intrinsics.col(0) + ratio * j.intrinsics.col(1));
      if (aspect) jc.col(pose_size + 1) = j.intrinsics.col(1);
      for (int q = 0; q < 4; ++q) jc.col(pose_size + 1 + o + q) = j.intrinsics.col(2 + q);  // cx cy k1 k2
      return jc;
    };
    Matrix information = Matrix::Zero(n, n);
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, 3>> coupling(problem.points.size());
    std::vector<uint32_t> points_seen;
    for (size_t i = 0; i < problem.observations.size(); ++i) {
      const BundleObservation& o = problem.observations[i];
      if (o.camera != c || !jacobians[i].ok) continue;
      const Eigen::Matrix<double, 2, Eigen::Dynamic> jc = camera_jacobian(jacobians[i]);
      information += jc.transpose() * jc;
      if (coupling[o.point].size() == 0) {
        coupling[o.point] = Eigen::Matrix<double, Eigen::Dynamic, 3>::Zero(n, 3);
        points_seen.push_back(o.point);
      }
      coupling[o.point] += jc.transpose() * jacobians[i].point;
    }
    for (uint32_t p : points_seen) {
      Eigen::FullPivLU<Eigen::Matrix3d> lu(point_information[p]);
      if (!lu.isInvertible()) continue;
      information -= coupling[p] * lu.inverse() * coupling[p].transpose();
    }
    if (problem.lengths.empty() && num_cameras == 2) {
      // No wand and one other camera held: the baseline's length is the free scale (the
      // adjustment holds it, see scale_camera). Hold it here too: moving the centre along the
      // baseline moves the translation along R * baseline.
      const Camera& other = problem.cameras[1 - c];
      const Vec3d baseline = problem.cameras[c].CenterInWorld() - other.CenterInWorld();
      if (glm::length(baseline) > 0.0) {
        const Vec3d u = problem.cameras[c].cam_from_world.rotation * glm::normalize(baseline);
        const Eigen::Vector3d v(u.x, u.y, u.z);
        information.block<3, 3>(3, 3) += 1e6 * information.trace() * (v * v.transpose());
      }
    }
    const double variance_per_axis = count[c] > 0 ? sum_sq[c] / (2.0 * static_cast<double>(count[c])) : 0.0;
    Eigen::SelfAdjointEigenSolver<Matrix> eigen(information);
    const double largest = eigen.eigenvalues().maxCoeff();
    const double inf = std::numeric_limits<double>::infinity();
    if (!(largest > 0.0) || eigen.eigenvalues().minCoeff() <= 1e-12 * largest) {
      u.focal_sd_px = u.fy_sd_px = u.cx_sd_px = u.cy_sd_px = u.k1_sd = u.k2_sd = u.corner_sd_px = inf;
      continue;
    }
    const Matrix covariance = variance_per_axis * information.inverse();
    const Matrix intrinsics_covariance = covariance.bottomRightCorner(k, k);
    const int o = aspect ? 1 : 0;
    const auto sd = [&](int index) { return std::sqrt(std::max(0.0, intrinsics_covariance(index, index))); };
    u.focal_sd_px = sd(0);
    u.fy_sd_px = aspect ? sd(1) : ratio * sd(0);
    u.cx_sd_px = sd(1 + o);
    u.cy_sd_px = sd(2 + o);
    u.k1_sd = sd(3 + o);
    u.k2_sd = sd(4 + o);
    // What that means in the image: a point on the ray through each image corner, at the median
    // depth of the camera's observations, projected with the uncertain pose and intrinsics.
    std::vector<double> depths;
    for (const BundleObservation& o : problem.observations)
      if (o.camera == c) depths.push_back(problem.cameras[c].DepthOf(problem.points[o.point]));
    if (depths.empty()) continue;
    std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
    const double depth = depths[depths.size() / 2];
    const Rigid3 world_from_cam = problem.cameras[c].cam_from_world.Inverse();
    for (const Vec2d corner : {Vec2d(0.0, 0.0), Vec2d(m.width - 1.0, 0.0), Vec2d(0.0, m.height - 1.0),
                               Vec2d(m.width - 1.0, m.height - 1.0)}) {
      const Vec2d n = m.NormalizedFromPixel(corner);
      const Vec3d x = world_from_cam * (depth * Vec3d(n.x, n.y, 1.0));
      const double point[3] = {x.x, x.y, x.z};
      const double* parameters[3] = {poses[c].data(), intrinsics[c].data(), point};
      double residual[2];
      Jacobians j;
      double* blocks[3] = {j.pose.data(), j.intrinsics.data(), j.point.data()};
      if (!projection.Evaluate(parameters, residual, blocks)) continue;
      const Eigen::Matrix<double, 2, Eigen::Dynamic> g = camera_jacobian(j);
      const double var = (g * covariance * g.transpose()).trace();
      u.corner_sd_px = std::max(u.corner_sd_px, std::sqrt(std::max(0.0, var)));
    }
  }
  return out;
}

}  // namespace irmocap

namespace irmocap {
namespace {

// The centre (world) and the camera-frame rotation of a pose block, and their derivatives by
// its 6 parameters (central differences: the angle-axis map has no simple closed form here).
struct PoseDerivatives {
  Eigen::Matrix<double, 3, kPoseSize> centre;
  Eigen::Matrix<double, 3, kPoseSize> rotation;  // small-angle vector of R(p + dp) R(p)^T
};

PoseDerivatives DifferentiatePose(const std::array<double, kPoseSize>& block) {
  PoseDerivatives d;
  const Rigid3 at = RigidFromPoseBlock(block);
  for (int k = 0; k < kPoseSize; ++k) {
    const double h = k < 3 ? 1e-6 : 1e-3;  // radians, millimetres
    std::array<double, kPoseSize> plus = block, minus = block;
    plus[k] += h;
    minus[k] -= h;
    const Rigid3 p = RigidFromPoseBlock(plus), m = RigidFromPoseBlock(minus);
    const Vec3d dc = (p.Inverse().translation - m.Inverse().translation) / (2.0 * h);
    // R(p) R(at)^T - R(m) R(at)^T = [w]x: read w off the antisymmetric part.
    const Mat3d dr = (p.rotation - m.rotation) * glm::transpose(at.rotation);
    const Vec3d w(0.5 * (dr[1][2] - dr[2][1]), 0.5 * (dr[2][0] - dr[0][2]), 0.5 * (dr[0][1] - dr[1][0]));
    d.centre.col(k) = Eigen::Vector3d(dc.x, dc.y, dc.z);
    d.rotation.col(k) = Eigen::Vector3d(w.x, w.y, w.z) / (2.0 * h);
  }
  return d;
}

Eigen::Matrix3d Cross(const Vec3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0;
  return m;
}

}  // namespace

std::vector<PoseUncertainty> EstimatePoseUncertainty(const BundleProblem& problem,
                                                     const BundleAdjustmentOptions& options) {
  using Matrix = Eigen::MatrixXd;
  const size_t num_cameras = problem.cameras.size();
  std::vector<PoseUncertainty> out(num_cameras);
  if (problem.lengths.empty() || num_cameras < 2) return out;
  const bool aspect = options.refine_aspect;
  const int k = aspect ? 6 : 5;
  // Columns of the reduced camera system: each free pose (6), then each refined camera's intrinsics.
  std::vector<int> pose_column(num_cameras, -1), intrinsics_column(num_cameras, -1);
  int n = 0;
  for (size_t c = 0; c < num_cameras; ++c) {
    bool held = static_cast<int>(c) == options.fixed_camera;
    for (int also : options.also_fixed_cameras) held = held || also == static_cast<int>(c);
    if (!held) {
      pose_column[c] = n;
      n += kPoseSize;
    }
  }
  for (size_t c = 0; c < num_cameras; ++c) {
    if (!options.RefinesIntrinsicsOf(c)) continue;
    intrinsics_column[c] = n;
    n += k;
  }
  // Points tied by a wand length are marginalised together.
  const size_t num_points = problem.points.size();
  std::vector<int> partner(num_points, -1);
  for (const BundleLengthConstraint& l : problem.lengths) {
    partner[l.point_a] = static_cast<int>(l.point_b);
    partner[l.point_b] = static_cast<int>(l.point_a);
  }
  // group of a point = its own index or its partner's, whichever is smaller; slot 0 or 1 in it.
  const auto group_of = [&](size_t p) { return partner[p] >= 0 ? std::min<size_t>(p, partner[p]) : p; };
  const auto slot_of = [&](size_t p) { return partner[p] >= 0 && static_cast<size_t>(partner[p]) < p ? 1 : 0; };

  ceres::AutoDiffCostFunction<ProjectionCost, 2, kPoseSize, kIntrinsicsSize, 3> projection(new ProjectionCost);
  std::vector<std::array<double, kPoseSize>> poses(num_cameras);
  std::vector<std::array<double, kIntrinsicsSize>> intrinsics(num_cameras);
  for (size_t c = 0; c < num_cameras; ++c) {
    poses[c] = PoseBlock(problem.cameras[c].cam_from_world);
    intrinsics[c] = IntrinsicsBlock(problem.cameras[c].model);
  }
  const std::vector<double> errors = ReprojectionErrors(problem);
  Matrix camera_information = Matrix::Zero(n, n);
  // Per group: its 6 x 6 information and, per camera that saw it, the camera-by-point coupling.
  struct Coupling {
    uint32_t camera;
    Eigen::Matrix<double, Eigen::Dynamic, 6> block;  // (6 + k) x 6: the camera's pose, intrinsics
  };
  std::vector<Eigen::Matrix<double, 6, 6>> group_information(num_points, Eigen::Matrix<double, 6, 6>::Zero());
  std::vector<std::vector<Coupling>> couplings(num_points);
  double sum_sq = 0.0;
  size_t count = 0;
  Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor> j_pose;
  Eigen::Matrix<double, 2, kIntrinsicsSize, Eigen::RowMajor> j_intrinsics;
  Eigen::Matrix<double, 2, 3, Eigen::RowMajor> j_point;
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    if (!std::isfinite(errors[i])) continue;
    const BundleObservation& o = problem.observations[i];
    const double point[3] = {problem.points[o.point].x, problem.points[o.point].y, problem.points[o.point].z};
    const double* parameters[3] = {poses[o.camera].data(), intrinsics[o.camera].data(), point};
    double residual[2];
    double* blocks[3] = {j_pose.data(), j_intrinsics.data(), j_point.data()};
    if (!projection.Evaluate(parameters, residual, blocks)) continue;
    sum_sq += errors[i] * errors[i];
    ++count;
    // This observation's camera columns: [pose (6), refined intrinsics (k)].
    const CameraModel& m = problem.cameras[o.camera].model;
    Eigen::Matrix<double, 2, Eigen::Dynamic> jc(2, kPoseSize + k);
    jc.leftCols(kPoseSize) = j_pose;
    const int a = aspect ? 1 : 0;
    jc.col(kPoseSize) = aspect ? Eigen::Vector2d(j_intrinsics.col(0))
                               : Eigen::Vector2d(j_intrinsics.col(0) + (m.fy / m.fx) * j_intrinsics.col(1));
    if (aspect) jc.col(kPoseSize + 1) = j_intrinsics.col(1);
    for (int q = 0; q < 4; ++q) jc.col(kPoseSize + 1 + a + q) = j_intrinsics.col(2 + q);
    if (intrinsics_column[o.camera] < 0) jc.rightCols(k).setZero();
    if (pose_column[o.camera] < 0) jc.leftCols(kPoseSize).setZero();
    const size_t g = group_of(o.point);
    const int s = slot_of(o.point);
    Eigen::Matrix<double, 2, 6> jp = Eigen::Matrix<double, 2, 6>::Zero();
    jp.block<2, 3>(0, 3 * s) = j_point;
    group_information[g] += jp.transpose() * jp;
    const Matrix jtj = jc.transpose() * jc;
    const int pc = pose_column[o.camera], ic = intrinsics_column[o.camera];
    // Scatter the camera's (6 + k) x (6 + k) block into the reduced system's columns.
    const auto scatter = [&](int from_row, int to_row, int rows, int from_col, int to_col, int cols) {
      if (to_row >= 0 && to_col >= 0) camera_information.block(to_row, to_col, rows, cols) += jtj.block(from_row, from_col, rows, cols);
    };
    scatter(0, pc, kPoseSize, 0, pc, kPoseSize);
    scatter(0, pc, kPoseSize, kPoseSize, ic, k);
    scatter(kPoseSize, ic, k, 0, pc, kPoseSize);
    scatter(kPoseSize, ic, k, kPoseSize, ic, k);
    std::vector<Coupling>& list = couplings[g];
    auto it = std::find_if(list.begin(), list.end(), [&](const Coupling& cp) { return cp.camera == o.camera; });
    if (it == list.end()) {
      list.push_back({o.camera, Eigen::Matrix<double, Eigen::Dynamic, 6>::Zero(kPoseSize + k, 6)});
      it = list.end() - 1;
    }
    it->block += jc.transpose() * jp;
  }
  if (count == 0) return out;
  for (const BundleLengthConstraint& l : problem.lengths) {
    const Vec3d d = problem.points[l.point_a] - problem.points[l.point_b];
    const double norm = glm::length(d);
    if (!(norm > 0.0)) continue;
    const Vec3d u = d / norm * options.length_weight_px_per_mm;
    Eigen::Matrix<double, 1, 6> j;
    const int sa = slot_of(l.point_a);
    j.segment<3>(3 * sa) = Eigen::Vector3d(u.x, u.y, u.z);
    j.segment<3>(3 * (1 - sa)) = -Eigen::Vector3d(u.x, u.y, u.z);
    group_information[group_of(l.point_a)] += j.transpose() * j;
  }
  // The principal point's prior.
  for (size_t c = 0; c < num_cameras; ++c) {
    if (intrinsics_column[c] < 0) continue;
    const int a = aspect ? 1 : 0;
    const double w = 1.0 / (options.principal_point_prior_px * options.principal_point_prior_px);
    camera_information(intrinsics_column[c] + 1 + a, intrinsics_column[c] + 1 + a) += w;
    camera_information(intrinsics_column[c] + 2 + a, intrinsics_column[c] + 2 + a) += w;
  }
  // Marginalise the points (Schur complement), group by group, in index order.
  const auto columns_of = [&](uint32_t c, std::vector<int>& from, std::vector<int>& to) {
    from.clear();
    to.clear();
    for (int q = 0; q < kPoseSize; ++q)
      if (pose_column[c] >= 0) from.push_back(q), to.push_back(pose_column[c] + q);
    for (int q = 0; q < k; ++q)
      if (intrinsics_column[c] >= 0) from.push_back(kPoseSize + q), to.push_back(intrinsics_column[c] + q);
  };
  std::vector<int> from_a, to_a, from_b, to_b;
  for (size_t g = 0; g < num_points; ++g) {
    if (couplings[g].empty()) continue;
    const bool pair = partner[g] >= 0;
    const int size = pair ? 6 : 3;
    // A pseudo-inverse: a point left with one observation (after outlier removal) tells nothing
    // about the cameras, and its unobserved direction is absent from the coupling too.
    const Eigen::SelfAdjointEigenSolver<Matrix> eigen(group_information[g].topLeftCorner(size, size));
    const double largest = eigen.eigenvalues().maxCoeff();
    if (!(largest > 0.0)) continue;
    Eigen::VectorXd inverse_values = eigen.eigenvalues();
    for (int q = 0; q < size; ++q) inverse_values[q] = inverse_values[q] > 1e-10 * largest ? 1.0 / inverse_values[q] : 0.0;
    const Matrix inverse = eigen.eigenvectors() * inverse_values.asDiagonal() * eigen.eigenvectors().transpose();
    for (const Coupling& ca : couplings[g]) {
      const Matrix left = inverse * Matrix(ca.block.leftCols(size).transpose());  // size x (6 + k)
      columns_of(ca.camera, from_a, to_a);
      for (const Coupling& cb : couplings[g]) {
        const Matrix product = Matrix(cb.block.leftCols(size)) * left;  // (6 + k)_b x (6 + k)_a
        columns_of(cb.camera, from_b, to_b);
        for (size_t r = 0; r < from_b.size(); ++r)
          for (size_t q = 0; q < from_a.size(); ++q) camera_information(to_b[r], to_a[q]) -= product(from_b[r], from_a[q]);
      }
    }
  }
  Eigen::LDLT<Matrix> reduced(camera_information);
  if (reduced.info() != Eigen::Success || n == 0) return out;
  const Eigen::VectorXd d = reduced.vectorD();
  if (!(d.minCoeff() > 1e-12 * d.maxCoeff())) return out;
  const double variance_per_axis = sum_sq / (2.0 * static_cast<double>(count));
  const Matrix covariance = variance_per_axis * reduced.solve(Matrix::Identity(n, n));

  // Each camera's centre (world) and rotation (camera frame) error from the pose parameters, then
  // the rigid motion that best maps the centres (linearised Kabsch) taken out.
  const int m6 = 6 * static_cast<int>(num_cameras);
  Matrix to_errors = Matrix::Zero(m6, n);
  for (size_t c = 0; c < num_cameras; ++c) {
    if (pose_column[c] < 0) continue;
    const PoseDerivatives dp = DifferentiatePose(poses[c]);
    to_errors.block(6 * c, pose_column[c], 3, kPoseSize) = dp.centre;
    to_errors.block(6 * c + 3, pose_column[c], 3, kPoseSize) = dp.rotation;
  }
  Vec3d centroid(0.0);
  for (const Camera& camera : problem.cameras) centroid += camera.CenterInWorld() / static_cast<double>(num_cameras);
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  for (const Camera& camera : problem.cameras) {
    const Eigen::Matrix3d x = Cross(camera.CenterInWorld() - centroid);
    spread += x.transpose() * x;
  }
  // aligned = e_i - [d_i]x w, w = spread^-1 sum_j [d_j]x^T e_j, e_i = dC_i - mean(dC); rotations a_i - R_i w.
  Matrix alignment = Matrix::Identity(m6, m6);
  const Eigen::FullPivLU<Eigen::Matrix3d> spread_lu(spread);
  if (!spread_lu.isInvertible()) return out;
  const Eigen::Matrix3d spread_inverse = spread_lu.inverse();
  Matrix centred = Matrix::Identity(3 * num_cameras, 3 * num_cameras);  // e from dC
  for (size_t i = 0; i < num_cameras; ++i)
    for (size_t j = 0; j < num_cameras; ++j) centred.block<3, 3>(3 * i, 3 * j) -= Eigen::Matrix3d::Identity() / num_cameras;
  Matrix omega = Matrix::Zero(3, 3 * num_cameras);  // w from dC
  for (size_t j = 0; j < num_cameras; ++j) {
    const Eigen::Matrix3d x = Cross(problem.cameras[j].CenterInWorld() - centroid);
    for (size_t i = 0; i < num_cameras; ++i)
      omega.block<3, 3>(0, 3 * i) += spread_inverse * x.transpose() * centred.block<3, 3>(3 * j, 3 * i);
  }
  for (size_t i = 0; i < num_cameras; ++i) {
    const Eigen::Matrix3d x = Cross(problem.cameras[i].CenterInWorld() - centroid);
    const Mat3d& r = problem.cameras[i].cam_from_world.rotation;
    Eigen::Matrix3d rotation;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) rotation(a, b) = r[b][a];  // glm is column-major
    for (size_t j = 0; j < num_cameras; ++j) {
      alignment.block<3, 3>(6 * i, 6 * j) = centred.block<3, 3>(3 * i, 3 * j) - x * omega.block<3, 3>(0, 3 * j);
      alignment.block<3, 3>(6 * i + 3, 6 * j) = -rotation * omega.block<3, 3>(0, 3 * j);
    }
  }
  const Matrix map = alignment * to_errors;
  const Matrix aligned = map * covariance * map.transpose();
  constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;
  for (size_t c = 0; c < num_cameras; ++c) {
    PoseUncertainty& u = out[c];
    u.estimated = true;
    u.centre_sd_mm = std::sqrt(std::max(0.0, aligned.block<3, 3>(6 * c, 6 * c).trace()));
    u.rotation_sd_deg = std::sqrt(std::max(0.0, aligned.block<3, 3>(6 * c + 3, 6 * c + 3).trace())) * kDegPerRad;
    if (intrinsics_column[c] >= 0)
      u.focal_sd_percent =
          100.0 * std::sqrt(std::max(0.0, covariance(intrinsics_column[c], intrinsics_column[c]))) / problem.cameras[c].model.fx;
  }
  return out;
}

}  // namespace irmocap
