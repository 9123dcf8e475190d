#pragma once
// Least-squares rigid fit (Kabsch): the rotation and translation that best map points given in
// one frame onto the same points measured in another, with optional per-point weights.
// Used to pose a recognized rigid model from all its matched markers.
#include <optional>
#include <span>

#include "irmocap/geometry/rigid3.h"

namespace irmocap {

struct RigidFit {
  Rigid3 target_from_source;
  double rms_error_mm = 0.0;  // RMS distance between mapped source and target points
};

// Needs >= 3 points that are not collinear (else std::nullopt). Throws std::invalid_argument
// when the spans differ in length or a weight is negative.
std::optional<RigidFit> FitRigid(std::span<const Vec3d> points_in_source, std::span<const Vec3d> points_in_target,
                                 std::span<const double> weights = {});

}  // namespace irmocap
