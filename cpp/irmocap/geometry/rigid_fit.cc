#include "irmocap/geometry/rigid_fit.h"

#include <Eigen/Dense>
#include <cmath>

#include "irmocap/util/check.h"

namespace irmocap {

namespace {

// The rotation R maximizing trace(R^T C) (Kabsch; no reflection) for C = sum t s^T, or nullopt
// when the points are collinear. C = U S V^T gives R = U diag(1, 1, det(U V^T)) V^T. Fast path:
// V and S^2 from the closed-form eigen decomposition of C^T C, U = C V S^-1 (its third column
// the cross product of the first two, so a flat set, S3 = 0, needs nothing more). Both bases
// made right-handed give Kabsch's R directly. A poorly conditioned C (the second singular value
// below 1 % of the first: nearly collinear points) goes to the Jacobi SVD, which the closed form
// cannot match there; elsewhere the two agree to 1e-7 rad. Called ~10 times per frame by the
// model tracker: the closed form takes half the Jacobi SVD's time.
std::optional<Eigen::Matrix3d> RotationFromCovariance(const Eigen::Matrix3d& c) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(c.transpose() * c);  // eigenvalues ascending: S3^2, S2^2, S1^2
  const Eigen::Vector3d& squared = eigen.eigenvalues();
  if (squared(1) > 1e-4 * squared(2) && squared(2) > 0.0) {
    const Eigen::Vector3d v1 = eigen.eigenvectors().col(2);
    Eigen::Vector3d v2 = eigen.eigenvectors().col(1);
    v2 = (v2 - v2.dot(v1) * v1).normalized();
    const Eigen::Vector3d u1 = (c * v1).normalized();
    Eigen::Vector3d u2 = c * v2;
    u2 = (u2 - u2.dot(u1) * u1).normalized();
    Eigen::Matrix3d u, v;
    u << u1, u2, u1.cross(u2);
    v << v1, v2, v1.cross(v2);
    return u * v.transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(c, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d singular = svd.singularValues();
  // Collinear (or coincident) points leave the rotation about their line undetermined.
  if (singular(1) <= 1e-9 * std::max(1.0, singular(0))) return std::nullopt;
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) d(2, 2) = -1.0;  // no reflection
  return svd.matrixU() * d * svd.matrixV().transpose();
}

}  // namespace

std::optional<RigidFit> FitRigid(std::span<const Vec3d> source, std::span<const Vec3d> target,
                                 std::span<const double> weights) {
  IRMOCAP_THROW_CHECK(source.size() == target.size())
      << "FitRigid: " << source.size() << " source points but " << target.size() << " target points";
  IRMOCAP_THROW_CHECK(weights.empty() || weights.size() == source.size()) << "FitRigid: one weight per point";
  if (source.size() < 3) return std::nullopt;
  double total = 0.0;
  Vec3d source_mean(0.0), target_mean(0.0);
  for (size_t i = 0; i < source.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    IRMOCAP_THROW_CHECK(w >= 0.0 && std::isfinite(w)) << "FitRigid: weights must be finite and not negative";
    total += w;
    source_mean += w * source[i];
    target_mean += w * target[i];
  }
  if (!(total > 0.0)) return std::nullopt;
  source_mean /= total;
  target_mean /= total;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // sum w (t - t_mean)(s - s_mean)^T
  for (size_t i = 0; i < source.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    const Vec3d s = source[i] - source_mean, t = target[i] - target_mean;
    covariance += w * Eigen::Vector3d(t.x, t.y, t.z) * Eigen::Vector3d(s.x, s.y, s.z).transpose();
  }
  const std::optional<Eigen::Matrix3d> rotation = RotationFromCovariance(covariance);
  if (!rotation) return std::nullopt;
  const Eigen::Matrix3d& r = *rotation;
  RigidFit fit;
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col) fit.target_from_source.rotation[col][row] = r(row, col);
  fit.target_from_source.translation = target_mean - fit.target_from_source.rotation * source_mean;
  double sum_sq = 0.0;
  for (size_t i = 0; i < source.size(); ++i) {
    const Vec3d e = fit.target_from_source * source[i] - target[i];
    sum_sq += glm::dot(e, e);
  }
  fit.rms_error_mm = std::sqrt(sum_sq / static_cast<double>(source.size()));
  return fit;
}

}  // namespace irmocap
