#include "irmocap/geometry/two_bone_ik.h"

#include <cmath>

namespace irmocap {

std::optional<Vec3d> SolveTwoBoneIk(const Vec3d& root, const Vec3d& end, double l1, double l2, const Vec3d& target,
                                    double epsilon) {
  if (!(l1 > 0.0) || !(l2 > 0.0)) return std::nullopt;
  const Vec3d axis = end - root;
  const double d = glm::length(axis);
  if (d < epsilon || d > l1 + l2 || d < std::abs(l1 - l2)) return std::nullopt;
  const Vec3d u = axis / d;
  // Circle centre at distance a from the root along the axis, radius h.
  const double a = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d);
  const double h2 = l1 * l1 - a * a;
  if (h2 <= epsilon * epsilon) return std::nullopt;  // collinear: straight arm
  const double h = std::sqrt(h2);
  const Vec3d center = root + u * a;
  const Vec3d to_target = target - center;
  const Vec3d radial = to_target - u * glm::dot(to_target, u);
  const double radial_length = glm::length(radial);
  if (radial_length < epsilon) return std::nullopt;  // every point of the circle is as near
  return center + radial * (h / radial_length);
}

}  // namespace irmocap
