#include "irmocap/skeleton/initial_pose.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "irmocap/skeleton/skeleton_fitter.h"
#include "irmocap/skeleton/synthetic_actor.h"

namespace irmocap {
namespace {

constexpr Joint kLimbs[] = {Joint::kLElbow, Joint::kRElbow, Joint::kLWrist,      Joint::kRWrist,
                            Joint::kLKnee,  Joint::kRKnee,  Joint::kLAnkle,      Joint::kRAnkle,
                            Joint::kLMetatarsal, Joint::kRMetatarsal};

// The actor's markers in a random order with noise; `label_of[i]` names point i.
std::vector<Vec3d> Shuffled(const ActorFrame& frame, uint64_t seed, std::vector<std::string>* label_of) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::vector<size_t> order(frame.markers_mm.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<Vec3d> points;
  label_of->clear();
  for (size_t i : order) {
    points.push_back(frame.markers_mm[i] + Vec3d(noise(rng), noise(rng), noise(rng)));
    label_of->push_back(frame.labels[i]);
  }
  return points;
}

TEST(InitialPose, ATPoseTeachesTheCapTheVestAndEveryDistance) {
  for (double heading : {0.0, 70.0, -150.0}) {
    const SyntheticActor actor(SyntheticActorOptions{.heading_deg = heading});
    ActorFrame frame;
    actor.Pose(ActorMotion::kTPose, 0.0, &frame);
    std::vector<std::string> label_of;
    const std::vector<Vec3d> points = Shuffled(frame, 5, &label_of);
    const InitialPose pose = TeachFromInitialPose(points);
    for (Joint joint : kLimbs) {
      const int32_t p = pose.point_of_joint[static_cast<size_t>(joint)];
      ASSERT_GE(p, 0) << JointName(joint);
      EXPECT_EQ(label_of[static_cast<size_t>(p)], JointName(joint)) << "heading " << heading;
    }
    ASSERT_EQ(pose.models.size(), 2u);
    EXPECT_EQ(pose.models[0].markers_mm.size(), 4u);
    EXPECT_EQ(pose.models[1].markers_mm.size(), 8u);
    for (int32_t p : pose.cap_points) EXPECT_TRUE(label_of[static_cast<size_t>(p)].starts_with("head/"));
    for (int32_t p : pose.vest_points) EXPECT_TRUE(label_of[static_cast<size_t>(p)].starts_with("vest/"));
    // The vest frame is H-Anim's: its origin is the central back marker, X to the left.
    const RigidModel& vest = pose.models[1];
    EXPECT_EQ(vest.marker_names[static_cast<size_t>(vest.position_marker)], "origin");
    EXPECT_EQ(label_of[static_cast<size_t>(pose.vest_points[static_cast<size_t>(vest.position_marker)])], "vest/sacrum");
    const Vec3d l_hip = vest.markers_mm[static_cast<size_t>(vest.MarkerIndex("l_hip"))];
    EXPECT_GT(l_hip.x, 100.0);
    EXPECT_LT(l_hip.y, 0.0);
    // The distances, as the actor was built (the T-pose keeps marker-to-marker distances).
    const MocapConfig truth = actor.Config();
    for (auto [measured, expected] : {std::pair{&pose.config.left, &truth.left}, std::pair{&pose.config.right, &truth.right}}) {
      EXPECT_NEAR(measured->shoulder_elbow_mm, expected->shoulder_elbow_mm, 1.5);
      EXPECT_NEAR(measured->elbow_wrist_mm, expected->elbow_wrist_mm, 1.5);
      EXPECT_NEAR(measured->hip_knee_mm, expected->hip_knee_mm, 1.5);
      EXPECT_NEAR(measured->knee_ankle_mm, expected->knee_ankle_mm, 1.5);
      EXPECT_NEAR(measured->ankle_foot_mm, expected->ankle_foot_mm, 1.5);
    }
  }
}

TEST(InitialPose, TheTaughtActorIsFittedWhileWalking) {
  const SyntheticActor actor;
  ActorFrame frame;
  actor.Pose(ActorMotion::kTPose, 0.0, &frame);
  std::vector<std::string> label_of;
  InitialPose pose = TeachFromInitialPose(Shuffled(frame, 9, &label_of));
  pose.config.arm_accuracy_mm = pose.config.leg_accuracy_mm = 30.0;
  pose.config.ik_enabled = false;
  SkeletonFitter fitter(pose.models, pose.config);
  for (int i = 0; i < 40; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
    const std::vector<Vec3d> points = Shuffled(frame, 100 + static_cast<uint64_t>(i), &label_of);
    const SkeletonFit& fit = fitter.Fit(points, static_cast<uint64_t>(i));
    ASSERT_TRUE(fit.skeleton.IsComplete()) << "frame " << i;
    for (Joint joint : kLimbs) {
      EXPECT_EQ(label_of[static_cast<size_t>(fit.point_of_joint[static_cast<size_t>(joint)])], JointName(joint))
          << "frame " << i;
    }
  }
}

TEST(InitialPose, ArmsDownOrMissingMarkersAreRefusedWithTheReason) {
  const SyntheticActor actor;
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  std::vector<std::string> label_of;
  try {
    TeachFromInitialPose(Shuffled(frame, 1, &label_of));
    FAIL() << "arms down must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("T-pose"), std::string::npos) << e.what();
  }
  actor.Pose(ActorMotion::kTPose, 0.0, &frame);
  std::vector<Vec3d> few(frame.markers_mm.begin(), frame.markers_mm.begin() + 12);
  EXPECT_THROW(TeachFromInitialPose(few), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
