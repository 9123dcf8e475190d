#pragma once
// Two-bone inverse kinematics (thesis §5.6.5.1 and appendix C): given the fixed joint R
// (shoulder), the end effector P (wrist) and the segment lengths l1 = |RQ|, l2 = |QP|, the
// middle joint Q (elbow) lies on a circle around the axis RP. Of that circle the point
// nearest to a target point T is chosen.
#include <optional>

#include "irmocap/geometry/types.h"

namespace irmocap {

// std::nullopt when there is no single answer: P out of reach (|RP| > l1 + l2 or
// < |l1 - l2|), R, Q and P collinear (the circle shrinks to a point: the arm is straight),
// or T on the axis RP. The caller then keeps the joint it found (SYSTEM.md §5.9).
std::optional<Vec3d> SolveTwoBoneIk(const Vec3d& root_mm, const Vec3d& end_mm, double upper_length_mm,
                                    double lower_length_mm, const Vec3d& target_mm, double epsilon_mm = 1e-6);

}  // namespace irmocap
