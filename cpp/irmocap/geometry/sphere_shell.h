#pragma once
// A sphere shell (SYSTEM.md §5.5, thesis §5.6.4.1): two concentric spheres. The limb search
// looks for a child joint in the shell around its parent: inner radius = segment length -
// tolerance, outer = length + tolerance.
//
// Contains(p): inside the outer sphere and not strictly inside the inner one; both surfaces
// count as inside.
// IsOnEdge(p): on either surface, within `edge_tolerance_mm`.
#include "irmocap/geometry/types.h"

namespace irmocap {

class SphereShell {
 public:
  // The radii may be given in any order: the smaller becomes the inner sphere. Throws
  // std::invalid_argument for a negative or non-finite radius.
  SphereShell(const Vec3d& center_mm, double radius_a_mm, double radius_b_mm);

  bool Contains(const Vec3d& point_mm) const {
    const Vec3d d = point_mm - center_;
    const double d2 = glm::dot(d, d);
    // Inside the outer sphere and not strictly inside the inner one; both tests, no branch (the
    // limb search asks of every candidate, and the answer is hard to predict).
    return static_cast<bool>(static_cast<int>(d2 <= outer2_) & static_cast<int>(d2 >= inner2_));
  }
  bool IsOnEdge(const Vec3d& point_mm, double edge_tolerance_mm = 1e-6) const;

  const Vec3d& center() const { return center_; }
  double inner_radius_mm() const { return inner_; }
  double outer_radius_mm() const { return outer_; }

 private:
  Vec3d center_;
  double inner_, outer_, inner2_, outer2_;
};

}  // namespace irmocap
