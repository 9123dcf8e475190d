#include "irmocap/geometry/sphere_shell.h"

#include <algorithm>
#include <cmath>

#include "irmocap/util/check.h"

namespace irmocap {

SphereShell::SphereShell(const Vec3d& center_mm, double radius_a_mm, double radius_b_mm) : center_(center_mm) {
  IRMOCAP_THROW_CHECK(std::isfinite(radius_a_mm) && std::isfinite(radius_b_mm) && radius_a_mm >= 0.0 &&
                      radius_b_mm >= 0.0)
      << "SphereShell radii must be finite and not negative, got " << radius_a_mm << " and " << radius_b_mm;
  inner_ = std::min(radius_a_mm, radius_b_mm);
  outer_ = std::max(radius_a_mm, radius_b_mm);
  inner2_ = inner_ * inner_;
  outer2_ = outer_ * outer_;
}

bool SphereShell::IsOnEdge(const Vec3d& point_mm, double edge_tolerance_mm) const {
  const double d = glm::length(point_mm - center_);
  return std::abs(d - inner_) <= edge_tolerance_mm || std::abs(d - outer_) <= edge_tolerance_mm;
}

}  // namespace irmocap
