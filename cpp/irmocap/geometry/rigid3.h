#pragma once
// A rigid transform target_from_source: x_in_target = rotation * x_in_source + translation.
// Name variables after the frames they connect (cam_from_world, world_from_body).
#include <array>

#include "irmocap/geometry/types.h"

namespace irmocap {

struct Rigid3 {
  Mat3d rotation{1.0};  // orthonormal, det = +1
  Vec3d translation{0.0};

  Vec3d operator*(const Vec3d& x_in_source) const { return rotation * x_in_source + translation; }
  // (a_from_b * b_from_c) = a_from_c
  Rigid3 operator*(const Rigid3& b_from_c) const {
    return Rigid3{rotation * b_from_c.rotation, rotation * b_from_c.translation + translation};
  }
  Rigid3 Inverse() const {
    const Mat3d r_t = glm::transpose(rotation);
    return Rigid3{r_t, -(r_t * translation)};
  }

  // Row-major 3x3 <-> rotation (file formats store rows).
  static Mat3d RotationFromRowMajor(const std::array<double, 9>& rows);
  static std::array<double, 9> RowMajorFromRotation(const Mat3d& rotation);
  // Rodrigues rotation vector (axis * angle, radians) -> rotation matrix.
  static Mat3d RotationFromAxisAngle(const Vec3d& axis_angle);
  // Camera looking from `eye` towards `target`, with world `up` appearing upwards in the image:
  // returns cam_from_world in the OpenCV camera convention (x right, y down, z forward).
  static Rigid3 LookAt(const Vec3d& eye, const Vec3d& target, const Vec3d& up);
};

// The angle of a rotation about its axis, degrees in [0, 180]. The angle between two
// orientations a and b: RotationAngleDeg(transpose(a) * b).
double RotationAngleDeg(const Mat3d& rotation);

// The smallest rotation that turns direction `from` into direction `to` (about their common
// perpendicular). Identity where either is zero or they are parallel; for opposite directions the
// axis is undefined and it is identity too (callers use it for a segment's turn between frames).
Mat3d RotationBetweenDirections(const Vec3d& from, const Vec3d& to);

// The pose a fraction `t` of the way from `a` to `b`: the rotation turned that fraction of the way
// about the axis between them (slerp), the translation interpolated linearly. t = 0 gives a, 1 gives b.
Rigid3 InterpolatePose(const Rigid3& a, const Rigid3& b, double t);

// True if `rotation` is orthonormal with det +1 within `tolerance`.
bool IsRotation(const Mat3d& rotation, double tolerance = 1e-6);

}  // namespace irmocap
