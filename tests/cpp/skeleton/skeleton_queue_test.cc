#include "irmocap/skeleton/skeleton_queue.h"

#include <gtest/gtest.h>

#include <array>

namespace irmocap {
namespace {

Skeleton WristAt(double x) {
  Skeleton s;
  s.Set(Joint::kLWrist, Vec3d(x, 0, 1000));
  return s;
}

MaxStep Steps() {
  MaxStep steps;
  steps.wrist_mm = 100.0;
  steps.body_mm = 50.0;
  return steps;
}

TEST(SkeletonQueue, DropsAJointThatMovedFartherThanItsClassAllows) {
  SkeletonQueue queue(5);
  queue.Push(WristAt(0), 10);
  Skeleton near = WristAt(99), far = WristAt(101);
  EXPECT_EQ(queue.Filter(near, 11, Steps(), 1.0), 0);
  EXPECT_TRUE(near.IsSet(Joint::kLWrist));
  EXPECT_EQ(queue.Filter(far, 11, Steps(), 1.0), 1);
  EXPECT_FALSE(far.IsSet(Joint::kLWrist));
  // The factor scales the allowance; the joint class decides the step.
  Skeleton scaled = WristAt(150);
  EXPECT_EQ(queue.Filter(scaled, 11, Steps(), 2.0), 0);
  EXPECT_EQ(MaxStepOf(Joint::kLShoulder, Steps()), 50.0);
  EXPECT_EQ(MaxStepOf(Joint::kRMetatarsal, MaxStep{}), MaxStep{}.foot_mm);
  // A joint flagged exempt (its marker identity changed on better evidence) is not checked.
  std::array<bool, kNumJoints> exempt{};
  exempt[static_cast<size_t>(Joint::kLWrist)] = true;
  Skeleton moved = WristAt(500);
  EXPECT_EQ(queue.Filter(moved, 11, Steps(), 1.0, exempt), 0);
  EXPECT_TRUE(moved.IsSet(Joint::kLWrist));
}

TEST(SkeletonQueue, ComparesWithTheYoungestSkeletonWhereTheJointWasSetAndScalesWithAge) {
  SkeletonQueue queue(5);
  queue.Push(WristAt(0), 10);
  queue.Push(Skeleton{}, 11);  // wrist not found in frame 11
  queue.Push(Skeleton{}, 12);
  Skeleton current = WristAt(250);  // frame 13: age 3 -> allowance 300 mm
  EXPECT_EQ(queue.Filter(current, 13, Steps(), 1.0), 0);
  Skeleton too_far = WristAt(301);
  EXPECT_EQ(queue.Filter(too_far, 13, Steps(), 1.0), 1);
  // A younger skeleton with the joint set is the one that counts.
  queue.Push(WristAt(290), 13);
  Skeleton next = WristAt(301);
  EXPECT_EQ(queue.Filter(next, 14, Steps(), 1.0), 0);
}

TEST(SkeletonQueue, AcceptsWithoutAComparablePastJointAndForgetsBeyondDepth) {
  SkeletonQueue queue(2);
  Skeleton first = WristAt(1000);
  EXPECT_EQ(queue.Filter(first, 0, Steps(), 1.0), 0) << "nothing to compare with";
  queue.Push(WristAt(0), 0);
  queue.Push(Skeleton{}, 1);
  queue.Push(Skeleton{}, 2);  // the wrist of frame 0 fell out (depth 2)
  EXPECT_EQ(queue.size(), 2u);
  Skeleton current = WristAt(5000);
  EXPECT_EQ(queue.Filter(current, 3, Steps(), 1.0), 0);
}

TEST(SkeletonQueue, DepthZeroOrLessDisablesTheCheck) {
  for (int depth : {0, -3}) {
    SkeletonQueue queue(depth);
    queue.Push(WristAt(0), 0);
    Skeleton current = WristAt(5000);
    EXPECT_EQ(queue.Filter(current, 1, Steps(), 1.0), 0);
    EXPECT_EQ(queue.size(), 0u);
  }
}

}  // namespace
}  // namespace irmocap
