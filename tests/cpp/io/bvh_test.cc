// BVH export: hierarchy, rest offsets from the take, which joints carry positions, Euler angles
// that reproduce the local rotations, atomic writing. (Blender and bvhio read our files in
// tests/python/test_bvh.py.)
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <sstream>

#include "irmocap/io/bvh.h"
#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

Mat3d Rotation(const Vec3d& axis_angle) { return Rigid3::RotationFromAxisAngle(axis_angle); }

// A take whose every joint frame turns a little each frame and whose segments are rigid, except
// skullbase, which slides 3 mm up and down in vc7's frame.
std::vector<BvhFrame> Take(int frames) {
  std::vector<BvhFrame> take(frames);
  for (int f = 0; f < frames; ++f) {
    BvhFrame& out = take[f];
    std::array<Mat3d, kNumJoints> world{};
    std::array<Vec3d, kNumJoints> position{};
    // Parents come before children in the enum order except where noted, so iterate until set.
    std::array<bool, kNumJoints> done{};
    for (int pass = 0; pass < 6; ++pass) {
      for (size_t j = 0; j < kNumJoints; ++j) {
        const auto joint = static_cast<Joint>(j);
        const auto parent = ParentOf(joint);
        const Mat3d turn = Rotation(Vec3d(0.01 * f, 0.02 * (j % 3), -0.015 * f + 0.1 * (j % 2)));
        if (!parent) {
          world[j] = turn;
          position[j] = Vec3d(10.0 * f, 5.0, 950.0);
          done[j] = true;
        } else if (done[static_cast<size_t>(*parent)] && !done[j]) {
          const auto p = static_cast<size_t>(*parent);
          Vec3d offset(20.0 + j, -100.0 - 10.0 * j, 5.0);
          if (joint == Joint::kSkullbase) offset.y += 3.0 * std::sin(0.3 * f);
          world[j] = world[p] * turn;
          position[j] = position[p] + world[p] * offset;
          done[j] = true;
        }
      }
    }
    for (size_t j = 0; j < kNumJoints; ++j) {
      out.skeleton.Set(static_cast<Joint>(j), position[j]);
      out.rotations.world_from_joint[j] = world[j];
      out.rotations.known[j] = true;
    }
  }
  return take;
}

TEST(Bvh, RestOffsetsAreTheMediansAndOnlyNonRigidJointsCarryPositions) {
  const std::vector<BvhFrame> take = Take(50);
  const BvhRestPose rest = BvhRestOffsets(take);
  const auto elbow = static_cast<size_t>(Joint::kLElbow);
  EXPECT_NEAR(rest.offset_mm[elbow].x, 20.0 + elbow, 1e-9);
  EXPECT_NEAR(rest.offset_mm[elbow].y, -100.0 - 10.0 * elbow, 1e-9);
  EXPECT_LT(rest.spread_mm[elbow], 1e-9);
  // +-3 mm around a median that is not exactly 0.
  EXPECT_GT(rest.spread_mm[static_cast<size_t>(Joint::kSkullbase)], 2.9);
  EXPECT_LT(rest.spread_mm[static_cast<size_t>(Joint::kSkullbase)], 6.1);

  const std::string text = BvhText(take);
  EXPECT_EQ(text.rfind("HIERARCHY\nROOT humanoidroot\n", 0), 0u);
  size_t six = 0;
  for (size_t at = text.find("CHANNELS 6"); at != std::string::npos; at = text.find("CHANNELS 6", at + 1)) ++six;
  EXPECT_EQ(six, 2u);  // the root and skullbase
  EXPECT_NE(text.find("End Site"), std::string::npos);
  EXPECT_NE(text.find("Frames: 50\nFrame Time: 0.01\n"), std::string::npos);
}

// Reads the motion line back and rebuilds a joint's local rotation from its Z X Y angles.
TEST(Bvh, EulerAnglesReproduceTheLocalRotations) {
  const std::vector<BvhFrame> take = Take(3);
  BvhWriteOptions options;
  options.rigid_tolerance_mm = 1e9;  // rotations only, apart from the root
  const std::string text = BvhText(take, options);
  std::istringstream lines(text.substr(text.find("Frame Time:")));
  std::string line;
  std::getline(lines, line);
  std::getline(lines, line);  // frame 0
  std::istringstream values(line);
  std::vector<double> v;
  for (double x; values >> x;) v.push_back(x);
  ASSERT_EQ(v.size(), 6u + 3u * 19u);
  // Channel order is the hierarchy's depth-first order: humanoidroot, vl15, vt10, ...
  const double deg = std::numbers::pi / 180.0;
  auto rz = [](double a) { return Rotation(Vec3d(0, 0, a)); };
  auto rx = [](double a) { return Rotation(Vec3d(a, 0, 0)); };
  auto ry = [](double a) { return Rotation(Vec3d(0, a, 0)); };
  const Mat3d root = rz(v[3] * deg) * rx(v[4] * deg) * ry(v[5] * deg);
  const Mat3d expected_root = BvhFromWorld() * take[0].rotations.world_from_joint[static_cast<size_t>(Joint::kHumanoidRoot)];
  const Mat3d vl15 = rz(v[6] * deg) * rx(v[7] * deg) * ry(v[8] * deg);
  const Mat3d expected_vl15 = *take[0].rotations.Local(Joint::kVl15);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(root[c][r], expected_root[c][r], 1e-7);
      EXPECT_NEAR(vl15[c][r], expected_vl15[c][r], 1e-7);
    }
  // The root position in centimetres, Y up.
  const Vec3d p = *take[0].skeleton.Get(Joint::kHumanoidRoot);
  EXPECT_NEAR(v[0], p.x / 10.0, 1e-7);
  EXPECT_NEAR(v[1], p.z / 10.0, 1e-7);
  EXPECT_NEAR(v[2], -p.y / 10.0, 1e-7);
}

TEST(Bvh, WritesAtomicallyAndRefusesToOverwrite) {
  const auto dir = FreshTestFolder("bvh");
  const std::vector<BvhFrame> take = Take(5);
  WriteBvh(dir / "take.bvh", take);
  EXPECT_THROW(WriteBvh(dir / "take.bvh", take), FileError);
  BvhWriteOptions overwrite;
  overwrite.overwrite = true;
  EXPECT_NO_THROW(WriteBvh(dir / "take.bvh", take, overwrite));
  EXPECT_THROW(WriteBvh(dir / "missing_folder" / "take.bvh", take), FileError);
  EXPECT_THROW(BvhText({}), std::invalid_argument);
  BvhWriteOptions bad;
  bad.rate_hz = 0.0;
  EXPECT_THROW(BvhText(take, bad), std::invalid_argument);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace irmocap
