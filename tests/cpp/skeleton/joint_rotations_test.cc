#include "irmocap/skeleton/joint_rotations.h"

#include <gtest/gtest.h>

#include <numbers>

namespace irmocap {
namespace {

constexpr double kPi = std::numbers::pi;

double AngleDeg(const Mat3d& r) {
  return std::acos(std::clamp((r[0][0] + r[1][1] + r[2][2] - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / kPi;
}

// The body frame of an actor facing world +X (left = +Y, up = +Z): H-Anim's axes in our world.
const Mat3d kBody(Vec3d(0, 1, 0), Vec3d(0, 0, 1), Vec3d(1, 0, 0));

// Default pose: upright, limbs hanging straight down, feet pointing forward.
Skeleton DefaultPose() {
  Skeleton s;
  s.Set(Joint::kHumanoidRoot, {0, 0, 1000});
  s.Set(Joint::kSacroiliac, {0, 0, 1000});
  s.Set(Joint::kVl15, {0, 0, 1150});
  s.Set(Joint::kVt10, {0, 0, 1300});
  s.Set(Joint::kVc7, {0, 0, 1450});
  s.Set(Joint::kSkullbase, {0, 0, 1600});
  for (double side : {1.0, -1.0}) {
    const bool left = side > 0;
    s.Set(left ? Joint::kLShoulder : Joint::kRShoulder, {0, 180 * side, 1450});
    s.Set(left ? Joint::kLElbow : Joint::kRElbow, {0, 180 * side, 1160});
    s.Set(left ? Joint::kLWrist : Joint::kRWrist, {0, 180 * side, 910});
    s.Set(left ? Joint::kLHip : Joint::kRHip, {0, 100 * side, 950});
    s.Set(left ? Joint::kLKnee : Joint::kRKnee, {0, 100 * side, 520});
    s.Set(left ? Joint::kLAnkle : Joint::kRAnkle, {0, 100 * side, 100});
    s.Set(left ? Joint::kLMetatarsal : Joint::kRMetatarsal, {150, 100 * side, 100});  // a level foot
  }
  return s;
}

TEST(JointRotations, TheHierarchyIsHAnimsAndEndsAtTheRoot) {
  int roots = 0;
  for (size_t j = 0; j < kNumJoints; ++j) {
    auto joint = static_cast<Joint>(j);
    int depth = 0;
    while (auto parent = ParentOf(joint)) {
      joint = *parent;
      ASSERT_LT(++depth, 10) << "a cycle";
    }
    EXPECT_EQ(joint, Joint::kHumanoidRoot);
    roots += !ParentOf(static_cast<Joint>(j)).has_value();
  }
  EXPECT_EQ(roots, 1);
  EXPECT_EQ(ParentOf(Joint::kLWrist), Joint::kLElbow);
  EXPECT_EQ(ParentOf(Joint::kRHip), Joint::kSacroiliac);
}

TEST(JointRotations, InTheDefaultPoseEveryJointFrameIsTheBodyFrame) {
  JointRotations r;
  ComputeJointRotations(DefaultPose(), kBody, kBody, kBody, &r);
  for (size_t j = 0; j < kNumJoints; ++j) {
    ASSERT_TRUE(r.known[j]) << JointName(static_cast<Joint>(j));
    EXPECT_TRUE(IsRotation(r.world_from_joint[j]));
    EXPECT_NEAR(AngleDeg(glm::transpose(kBody) * r.world_from_joint[j]), 0.0, 1e-6) << JointName(static_cast<Joint>(j));
    if (j != static_cast<size_t>(Joint::kHumanoidRoot)) {
      EXPECT_NEAR(AngleDeg(*r.Local(static_cast<Joint>(j))), 0.0, 1e-6) << JointName(static_cast<Joint>(j));
    }
  }
}

TEST(JointRotations, AKneeFlexionIsARotationAboutTheHingeAxis) {
  Skeleton s = DefaultPose();
  const double flexion = 40.0 * kPi / 180.0;
  // Shank swung backwards (-X) by 40 degrees about the knee, the foot with it.
  const Vec3d knee = *s.Get(Joint::kLKnee);
  const Mat3d bend = Rigid3::RotationFromAxisAngle(Vec3d(0, 1, 0) * -flexion);  // about world Y = body X
  s.Set(Joint::kLAnkle, knee + bend * (*s.Get(Joint::kLAnkle) - knee));
  s.Set(Joint::kLMetatarsal, knee + bend * (*s.Get(Joint::kLMetatarsal) - knee));
  JointRotations r;
  ComputeJointRotations(s, kBody, kBody, kBody, &r);
  const Mat3d local = *r.Local(Joint::kLKnee);
  EXPECT_NEAR(AngleDeg(local), 40.0, 1e-6);
  // The axis is the knee's X (hinge): X stays X.
  EXPECT_NEAR(glm::length(local * Vec3d(1, 0, 0) - Vec3d(1, 0, 0)), 0.0, 1e-6);
  EXPECT_NEAR(AngleDeg(*r.Local(Joint::kLHip)), 0.0, 1e-6) << "the thigh did not move";
  EXPECT_NEAR(AngleDeg(*r.Local(Joint::kLAnkle)), 0.0, 1e-6) << "the foot moved with the shank";
}

TEST(JointRotations, TurningTheWholeActorTurnsEveryFrame) {
  Skeleton s = DefaultPose();
  // Some bent limbs so that the hinges come from the markers.
  s.Set(Joint::kLElbow, {40, 200, 1170});
  s.Set(Joint::kRKnee, {60, -100, 530});
  const Rigid3 turn{Rigid3::RotationFromAxisAngle(Vec3d(0.2, -0.4, 1.1)), Vec3d(300, -200, 50)};
  Skeleton turned;
  for (size_t j = 0; j < kNumJoints; ++j) turned.Set(static_cast<Joint>(j), turn * *s.Get(static_cast<Joint>(j)));
  JointRotations a, b;
  ComputeJointRotations(s, kBody, kBody, kBody, &a);
  const Mat3d body = turn.rotation * kBody;
  ComputeJointRotations(turned, body, body, body, &b);
  for (size_t j = 0; j < kNumJoints; ++j) {
    EXPECT_NEAR(AngleDeg(glm::transpose(turn.rotation * a.world_from_joint[j]) * b.world_from_joint[j]), 0.0, 1e-6)
        << JointName(static_cast<Joint>(j));
  }
}

TEST(JointRotations, MissingJointsLeaveTheirFramesUnknownAndVl15IsHalfway) {
  Skeleton s = DefaultPose();
  s.Unset(Joint::kLElbow);
  JointRotations r;
  const Mat3d chest = Rigid3::RotationFromAxisAngle(Vec3d(0, 0.6, 0)) * kBody;  // the chest leans 34 degrees
  ComputeJointRotations(s, kBody, chest, kBody, &r);
  EXPECT_FALSE(r.known[static_cast<size_t>(Joint::kLShoulder)]);
  EXPECT_FALSE(r.known[static_cast<size_t>(Joint::kLWrist)]);
  EXPECT_TRUE(r.known[static_cast<size_t>(Joint::kRWrist)]);
  EXPECT_NEAR(AngleDeg(*r.Local(Joint::kVl15)), 0.3 * 180 / kPi, 1e-6);
  EXPECT_NEAR(AngleDeg(glm::transpose(r.world_from_joint[static_cast<size_t>(Joint::kVl15)]) * chest), 0.3 * 180 / kPi,
              1e-6);
}

}  // namespace
}  // namespace irmocap
