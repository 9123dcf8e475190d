#include "irmocap/geometry/rigid3.h"

#include <numbers>

#include <gtest/gtest.h>

namespace irmocap {
namespace {

void ExpectNear(const Vec3d& a, const Vec3d& b, double tolerance) {
  EXPECT_NEAR(a.x, b.x, tolerance);
  EXPECT_NEAR(a.y, b.y, tolerance);
  EXPECT_NEAR(a.z, b.z, tolerance);
}

TEST(Rigid3, InverseAndCompose) {
  const Rigid3 b_from_a{Rigid3::RotationFromAxisAngle(Vec3d(0.3, -0.2, 1.1)), Vec3d(10, -20, 30)};
  const Vec3d x(1, 2, 3);
  ExpectNear(b_from_a.Inverse() * (b_from_a * x), x, 1e-12);
  ExpectNear((b_from_a * b_from_a.Inverse()) * x, x, 1e-12);
  EXPECT_TRUE(IsRotation(b_from_a.rotation));
}

TEST(Rigid3, RotationAngleIsTheAngleAboutTheAxis) {
  EXPECT_NEAR(RotationAngleDeg(Mat3d(1.0)), 0.0, 1e-9);
  for (const double deg : {1.0, 15.0, 90.0, 135.0, 179.0}) {
    const Mat3d r = Rigid3::RotationFromAxisAngle(glm::normalize(Vec3d(1, 2, 3)) * (deg * std::numbers::pi / 180.0));
    EXPECT_NEAR(RotationAngleDeg(r), deg, 1e-6) << deg;
    EXPECT_NEAR(RotationAngleDeg(glm::transpose(r)), deg, 1e-6) << "the inverse turns as far";
  }
}

TEST(Rigid3, RowMajorRoundTrip) {
  const Mat3d r = Rigid3::RotationFromAxisAngle(Vec3d(0.1, 0.5, -0.7));
  const Mat3d back = Rigid3::RotationFromRowMajor(Rigid3::RowMajorFromRotation(r));
  for (int c = 0; c < 3; ++c) ExpectNear(back[c], r[c], 0.0);
  // Row-major means rows[1] is the second row: r[0][1] (column 0, row 1).
  EXPECT_EQ(Rigid3::RowMajorFromRotation(r)[3], r[0][1]);
}

TEST(Rigid3, RotationBetweenDirectionsIsTheSmallestTurn) {
  const Vec3d from(100, 0, 0), to(0, 3, 3);
  const Mat3d r = RotationBetweenDirections(from, to);
  EXPECT_TRUE(IsRotation(r));
  const Vec3d turned = r * from;
  ExpectNear(turned, 100.0 * glm::normalize(to), 1e-9);
  EXPECT_NEAR(RotationAngleDeg(r), 90.0, 1e-9);
  // About the common perpendicular: a vector along it stays.
  const Vec3d axis = glm::cross(from, to);
  ExpectNear(r * axis, axis, 1e-9);
  // A small turn, parallel, zero and opposite directions.
  EXPECT_NEAR(RotationAngleDeg(RotationBetweenDirections(Vec3d(1, 0, 0), Vec3d(1, 1e-4, 0))), 1e-4 * 180.0 / 3.141592653589793, 1e-9);
  for (const Vec3d& other : {Vec3d(7, 0, 0), Vec3d(0.0), Vec3d(-2, 0, 0)}) {
    const Mat3d same = RotationBetweenDirections(from, other);
    for (int c = 0; c < 3; ++c) ExpectNear(same[c], Mat3d(1.0)[c], 0.0);
  }
}

TEST(Rigid3, LookAtPutsTheTargetOnTheOpticalAxisWithUpUp) {
  const Vec3d eye(3000, 500, 1500), target(0, 0, 1000);
  const Rigid3 cam_from_world = Rigid3::LookAt(eye, target, Vec3d(0, 0, 1));
  const Vec3d t = cam_from_world * target;
  EXPECT_NEAR(t.x, 0.0, 1e-9);
  EXPECT_NEAR(t.y, 0.0, 1e-9);
  EXPECT_NEAR(t.z, glm::length(target - eye), 1e-9);
  // A point above the target appears higher in the image: smaller y (OpenCV y down).
  EXPECT_LT((cam_from_world * (target + Vec3d(0, 0, 100))).y, 0.0);
  EXPECT_TRUE(IsRotation(cam_from_world.rotation));
  EXPECT_THROW(Rigid3::LookAt(Vec3d(0, 0, 5), Vec3d(0, 0, 0), Vec3d(0, 0, 1)), std::invalid_argument);
}

TEST(Rigid3, InterpolatePoseTurnsAndMovesThatFractionOfTheWay) {
  const Rigid3 a{Rigid3::RotationFromAxisAngle(Vec3d(0.2, -0.1, 0.3)), Vec3d(10, 20, 30)};
  const Vec3d axis = glm::normalize(Vec3d(1, 2, -1));
  const Rigid3 b{a.rotation * Rigid3::RotationFromAxisAngle(0.9 * axis), Vec3d(40, -10, 90)};
  for (const double t : {0.0, 0.25, 0.5, 1.0}) {
    const Rigid3 m = InterpolatePose(a, b, t);
    EXPECT_TRUE(IsRotation(m.rotation));
    // The turn from a is t of a's turn to b, about the same axis.
    const Mat3d turn = glm::transpose(a.rotation) * m.rotation;
    EXPECT_NEAR(RotationAngleDeg(turn), t * 0.9 * 180.0 / std::numbers::pi, 1e-9) << t;
    if (t > 0.0) {
      const Vec3d turned = turn * Vec3d(1, 0, 0) - Vec3d(1, 0, 0);
      EXPECT_NEAR(glm::dot(turned, axis), 0.0, 1e-9) << "turned about another axis, t " << t;
    }
    EXPECT_LT(glm::length(m.translation - (a.translation + t * (b.translation - a.translation))), 1e-12) << t;
  }
  // The shorter way round: 350 degrees one way is 10 the other.
  const Rigid3 c{Rigid3::RotationFromAxisAngle(Vec3d(0, 0, 350.0 * std::numbers::pi / 180.0)), Vec3d(0.0)};
  EXPECT_NEAR(RotationAngleDeg(InterpolatePose(Rigid3{}, c, 0.5).rotation), 5.0, 1e-9);
}

}  // namespace
}  // namespace irmocap
