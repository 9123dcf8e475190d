#include "irmocap/geometry/two_bone_ik.h"

#include <gtest/gtest.h>

#include <random>

namespace irmocap {
namespace {

TEST(TwoBoneIk, SolutionHasTheSegmentLengthsAndFacesTheTarget) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const Vec3d shoulder(u(rng) * 100, u(rng) * 100, 1400 + u(rng) * 100);
    const double l1 = 280 + 40 * u(rng), l2 = 250 + 40 * u(rng);
    const Vec3d direction = glm::normalize(Vec3d(u(rng), u(rng), u(rng)));
    const Vec3d wrist = shoulder + direction * ((0.2 + 0.35 * (u(rng) + 1.0)) * (l1 + l2));
    const Vec3d target = shoulder + Vec3d(-300, 300, u(rng) * 200);
    const auto elbow = SolveTwoBoneIk(shoulder, wrist, l1, l2, target);
    ASSERT_TRUE(elbow.has_value());
    EXPECT_NEAR(glm::length(*elbow - shoulder), l1, 1e-6);
    EXPECT_NEAR(glm::length(*elbow - wrist), l2, 1e-6);
    // Nearest to the target among points of the solution circle (sampled).
    const Vec3d axis = glm::normalize(wrist - shoulder);
    const Vec3d center = shoulder + axis * glm::dot(*elbow - shoulder, axis);
    const Vec3d e1 = *elbow - center;
    const Vec3d e2 = glm::cross(axis, e1);
    const double best = glm::length(*elbow - target);
    for (int s = 1; s < 36; ++s) {
      const double angle = s * 2.0 * 3.14159265358979 / 36.0;
      const Vec3d other = center + e1 * std::cos(angle) + e2 * std::sin(angle);
      EXPECT_LE(best, glm::length(other - target) + 1e-9);
    }
  }
}

TEST(TwoBoneIk, NoAnswerWhenStraightOutOfReachOrTargetOnTheAxis) {
  const Vec3d shoulder(0, 0, 0), target(-300, 300, 0);
  EXPECT_FALSE(SolveTwoBoneIk(shoulder, Vec3d(550, 0, 0), 300, 250, target)) << "collinear: straight arm";
  EXPECT_FALSE(SolveTwoBoneIk(shoulder, Vec3d(600, 0, 0), 300, 250, target)) << "out of reach";
  EXPECT_FALSE(SolveTwoBoneIk(shoulder, Vec3d(30, 0, 0), 300, 250, target)) << "closer than |l1 - l2|";
  EXPECT_FALSE(SolveTwoBoneIk(shoulder, Vec3d(400, 0, 0), 300, 250, Vec3d(900, 0, 0))) << "target on the axis";
  EXPECT_TRUE(SolveTwoBoneIk(shoulder, Vec3d(400, 0, 0), 300, 250, target));
}

}  // namespace
}  // namespace irmocap
