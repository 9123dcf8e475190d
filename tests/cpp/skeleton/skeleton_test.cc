#include "irmocap/skeleton/skeleton.h"

#include <gtest/gtest.h>

namespace irmocap {
namespace {

TEST(Skeleton, TwentyHAnimJointsWithNamesBothWays) {
  for (size_t i = 0; i < kNumJoints; ++i) {
    const auto joint = static_cast<Joint>(i);
    EXPECT_EQ(JointFromName(JointName(joint)), joint) << JointName(joint);
  }
  EXPECT_EQ(JointName(Joint::kLMetatarsal), "l_metatarsal");
  EXPECT_EQ(JointFromName("Skulbase"), Joint::kSkullbase) << "the thesis' spelling";
  EXPECT_EQ(JointFromName("HumanoidRoot"), Joint::kHumanoidRoot);
  EXPECT_FALSE(JointFromName("l_finger").has_value());
}

TEST(Skeleton, SetStatusAndCompleteness) {
  Skeleton skeleton;
  EXPECT_FALSE(skeleton.IsComplete());
  EXPECT_FALSE(skeleton.Get(Joint::kLWrist).has_value());
  for (size_t i = 0; i < kNumJoints; ++i) skeleton.Set(static_cast<Joint>(i), Vec3d(static_cast<double>(i)));
  EXPECT_TRUE(skeleton.IsComplete());
  EXPECT_EQ(skeleton.Get(Joint::kRKnee)->x, static_cast<double>(Joint::kRKnee));
  skeleton.Unset(Joint::kRKnee);
  EXPECT_FALSE(skeleton.IsComplete());
  EXPECT_EQ(skeleton.NumSet(), kNumJoints - 1);
  skeleton.Clear();
  EXPECT_EQ(skeleton.NumSet(), 0u);
}

}  // namespace
}  // namespace irmocap
