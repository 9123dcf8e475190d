#include "irmocap/geometry/rigid3.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/gtc/quaternion.hpp>

#include "irmocap/util/check.h"

namespace irmocap {

double RotationAngleDeg(const Mat3d& rotation) {
  // trace = 1 + 2 cos(angle)
  const double c = std::clamp((rotation[0][0] + rotation[1][1] + rotation[2][2] - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / std::numbers::pi;
}

Rigid3 InterpolatePose(const Rigid3& a, const Rigid3& b, double t) {
  const glm::dquat qa = glm::quat_cast(a.rotation), qb = glm::quat_cast(b.rotation);
  // glm::slerp takes the shorter way round (it flips qb's sign where the two disagree).
  return Rigid3{glm::mat3_cast(glm::slerp(qa, qb, t)), a.translation + t * (b.translation - a.translation)};
}

Mat3d RotationBetweenDirections(const Vec3d& from, const Vec3d& to) {
  const double from_length = glm::length(from), to_length = glm::length(to);
  if (from_length <= 0.0 || to_length <= 0.0) return Mat3d(1.0);
  const Vec3d a = from / from_length, b = to / to_length;
  const Vec3d axis = glm::cross(a, b);
  const double sine = glm::length(axis);
  if (sine < 1e-12) return Mat3d(1.0);
  return Rigid3::RotationFromAxisAngle(axis / sine * std::atan2(sine, glm::dot(a, b)));
}

Mat3d Rigid3::RotationFromRowMajor(const std::array<double, 9>& rows) {
  Mat3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m[c][r] = rows[static_cast<size_t>(r * 3 + c)];
  return m;
}

std::array<double, 9> Rigid3::RowMajorFromRotation(const Mat3d& rotation) {
  std::array<double, 9> rows{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rows[static_cast<size_t>(r * 3 + c)] = rotation[c][r];
  return rows;
}

Mat3d Rigid3::RotationFromAxisAngle(const Vec3d& axis_angle) {
  const double angle = glm::length(axis_angle);
  if (angle < 1e-15) return Mat3d(1.0);
  const Vec3d k = axis_angle / angle;
  const double c = std::cos(angle), s = std::sin(angle), v = 1.0 - c;
  Mat3d m;  // column-major
  m[0] = Vec3d(c + k.x * k.x * v, k.y * k.x * v + k.z * s, k.z * k.x * v - k.y * s);
  m[1] = Vec3d(k.x * k.y * v - k.z * s, c + k.y * k.y * v, k.z * k.y * v + k.x * s);
  m[2] = Vec3d(k.x * k.z * v + k.y * s, k.y * k.z * v - k.x * s, c + k.z * k.z * v);
  return m;
}

Rigid3 Rigid3::LookAt(const Vec3d& eye, const Vec3d& target, const Vec3d& up) {
  const Vec3d z = glm::normalize(target - eye);
  Vec3d x = glm::cross(z, up);
  IRMOCAP_THROW_CHECK(glm::length(x) > 1e-9) << "LookAt: viewing direction is parallel to 'up'";
  x = glm::normalize(x);
  const Vec3d y = glm::cross(z, x);  // image y points down, i.e. against `up`
  // Rows of cam_from_world are the camera axes expressed in world coordinates.
  Mat3d r;
  for (int c = 0; c < 3; ++c) {
    r[c][0] = x[c];
    r[c][1] = y[c];
    r[c][2] = z[c];
  }
  return Rigid3{r, -(r * eye)};
}

bool IsRotation(const Mat3d& rotation, double tolerance) {
  const Mat3d should_be_identity = glm::transpose(rotation) * rotation;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      if (std::abs(should_be_identity[c][r] - (r == c ? 1.0 : 0.0)) > tolerance) return false;
  return std::abs(glm::determinant(rotation) - 1.0) <= tolerance;
}

}  // namespace irmocap
