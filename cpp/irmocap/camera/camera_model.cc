#include "irmocap/camera/camera_model.h"

#include <cmath>
#include <limits>

#include "irmocap/util/check.h"

namespace irmocap {

bool CameraModel::HasDistortion() const {
  for (double d : distortion)
    if (d != 0.0) return true;
  return false;
}

void CameraModel::Check() const {
  IRMOCAP_THROW_CHECK(width > 0 && height > 0) << "camera image size must be positive, got " << width << "x" << height;
  IRMOCAP_THROW_CHECK(fx > 0.0 && fy > 0.0 && std::isfinite(fx) && std::isfinite(fy))
      << "focal lengths fx, fy must be positive, got " << fx << ", " << fy;
  IRMOCAP_THROW_CHECK(std::isfinite(cx) && std::isfinite(cy)) << "principal point must be finite";
  for (double d : distortion) IRMOCAP_THROW_CHECK(std::isfinite(d)) << "distortion coefficients must be finite";
}

Vec2d CameraModel::Distort(const Vec2d& p) const {
  const auto [k1, k2, p1, p2, k3] = distortion;
  const double x = p.x, y = p.y;
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
          y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
}

Vec2d CameraModel::Undistort(const Vec2d& target) const {
  if (!HasDistortion()) return target;
  const auto [k1, k2, p1, p2, k3] = distortion;
  Vec2d p = target;
  for (int iteration = 0; iteration < 20; ++iteration) {
    const double x = p.x, y = p.y;
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double d_radial_d_r2 = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
    const Vec2d f = Distort(p) - target;
    // Jacobian of Distort.
    const double j00 = radial + 2.0 * x * x * d_radial_d_r2 + 2.0 * p1 * y + 6.0 * p2 * x;
    const double j01 = 2.0 * x * y * d_radial_d_r2 + 2.0 * p1 * x + 2.0 * p2 * y;
    const double j10 = 2.0 * x * y * d_radial_d_r2 + 2.0 * p1 * x + 2.0 * p2 * y;
    const double j11 = radial + 2.0 * y * y * d_radial_d_r2 + 6.0 * p1 * y + 2.0 * p2 * x;
    const double det = j00 * j11 - j01 * j10;
    if (std::abs(det) < 1e-12) break;
    const Vec2d step{(j11 * f.x - j01 * f.y) / det, (-j10 * f.x + j00 * f.y) / det};
    p -= step;
    if (std::abs(step.x) + std::abs(step.y) < 1e-15) break;
  }
  return p;
}

Vec2d CameraModel::Project(const Vec3d& q) const {
  if (!(q.z > 0.0)) return Vec2d(std::numeric_limits<double>::quiet_NaN());
  const Vec2d d = Distort({q.x / q.z, q.y / q.z});
  return {fx * d.x + cx, fy * d.y + cy};
}

Vec2d CameraModel::NormalizedFromPixel(const Vec2d& pixel) const {
  return Undistort({(pixel.x - cx) / fx, (pixel.y - cy) / fy});
}

Vec3d CameraModel::RayFromPixel(const Vec2d& pixel) const {
  const Vec2d n = NormalizedFromPixel(pixel);
  return glm::normalize(Vec3d(n.x, n.y, 1.0));
}

}  // namespace irmocap
