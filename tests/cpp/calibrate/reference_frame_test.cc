// Reference frames (L-frame, 4 points), the accuracy check and the saved report.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numbers>

#include "irmocap/calibrate/accuracy_check.h"
#include "irmocap/calibrate/reference_frame.h"
#include "irmocap/calibrate/wand_calibration.h"
#include "irmocap/calibrate/wand_simulation.h"
#include "irmocap/camera/ring_rig.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

Rigid3 SomePose() {
  return Rigid3{Rigid3::RotationFromAxisAngle(Vec3d(0.1, -0.2, 0.7)), Vec3d(120.0, -40.0, 800.0)};
}

void ExpectSameRigid(const Rigid3& a, const Rigid3& b, double tolerance) {
  for (int c = 0; c < 3; ++c) {
    for (int r = 0; r < 3; ++r) EXPECT_NEAR(a.rotation[c][r], b.rotation[c][r], tolerance);
    EXPECT_NEAR(a.translation[c], b.translation[c], tolerance * 1000.0);
  }
}

TEST(ReferenceFrame, LFrameInAnyOrderGivesItsFrame) {
  LFrameSpec spec;
  spec.marker_height_mm = 8.0;
  const Rigid3 world_from_lframe = SomePose();
  std::vector<Vec3d> markers = LFrameMarkers(spec, world_from_lframe);
  std::swap(markers[0], markers[2]);  // the order the rig reports them in is arbitrary
  const ReferenceFrameResult result = ReferenceFromLFrame(markers, spec);
  ASSERT_TRUE(result.ok) << result.reasons[0];
  // The origin is on the floor, marker_height below the corner marker.
  ExpectSameRigid(result.world_from_rig, world_from_lframe.Inverse(), 1e-9);
  EXPECT_NEAR(result.x_leg_mm, 500.0, 1e-9);
  EXPECT_NEAR(result.corner_angle_deg, 90.0, 1e-9);
}

TEST(ReferenceFrame, LFrameOfTheWrongSizeIsRefusedWithBothLengths) {
  const LFrameSpec spec;
  LFrameSpec other = spec;
  other.x_leg_mm = 600.0;
  const ReferenceFrameResult result = ReferenceFromLFrame(LFrameMarkers(other), spec);
  EXPECT_FALSE(result.ok);
  ASSERT_FALSE(result.reasons.empty());
  EXPECT_NE(result.reasons[0].find("600"), std::string::npos) << result.reasons[0];
  EXPECT_NE(result.reasons[0].find("500"), std::string::npos) << result.reasons[0];
  EXPECT_FALSE(ReferenceFromLFrame({Vec3d(0.0), Vec3d(1.0)}, spec).ok);
}

TEST(ReferenceFrame, LFrameSetsTheScaleOfASingleMarkerRig) {
  const LFrameSpec spec;
  std::vector<Vec3d> markers = LFrameMarkers(spec, SomePose());
  for (Vec3d& m : markers) m *= 0.25;  // a rig in quarter-millimetres
  const ReferenceFrameResult result = ReferenceFromLFrame(markers, spec, /*estimate_scale=*/true);
  ASSERT_TRUE(result.ok);
  EXPECT_NEAR(result.scale, 4.0, 1e-9);
}

TEST(ReferenceFrame, FourPointsGiveARightHandedFrameWithZTowardsTheFourthPoint) {
  const Rigid3 world_from_reference = SomePose();
  const Vec3d origin = world_from_reference * Vec3d(0.0), on_x = world_from_reference * Vec3d(700.0, 0.0, 0.0);
  const Vec3d on_y = world_from_reference * Vec3d(30.0, 400.0, 0.0);  // not exactly at a right angle
  const Vec3d above = world_from_reference * Vec3d(100.0, 100.0, 300.0);
  const ReferenceFrameResult result = ReferenceFromFourPoints(origin, on_x, on_y, above);
  ASSERT_TRUE(result.ok);
  ExpectSameRigid(result.world_from_rig, world_from_reference.Inverse(), 1e-9);
  // The fourth point below the plane: Z flips to it, and the user is told Y flipped with it.
  const Vec3d below = world_from_reference * Vec3d(100.0, 100.0, -300.0);
  const ReferenceFrameResult flipped = ReferenceFromFourPoints(origin, on_x, on_y, below);
  ASSERT_TRUE(flipped.ok);
  EXPECT_FALSE(flipped.reasons.empty());
  EXPECT_GT((flipped.world_from_rig * below).z, 0.0);
  EXPECT_NEAR(glm::determinant(flipped.world_from_rig.rotation), 1.0, 1e-12);
  // In the plane: refused.
  EXPECT_FALSE(ReferenceFromFourPoints(origin, on_x, on_y, world_from_reference * Vec3d(50.0, 50.0, 1.0)).ok);
}

TEST(ReferenceFrame, TransformRigKeepsProjections) {
  const Rig rig = RingRig(3);
  const Rigid3 new_from_old = SomePose();
  const Rig moved = TransformRig(rig, new_from_old, 2.0);
  const Vec3d point_old(100.0, 200.0, 900.0);
  const Vec3d point_new = 2.0 * (new_from_old * point_old);
  for (size_t c = 0; c < rig.size(); ++c) {
    const Vec2d a = rig[c].ProjectWorld(point_old), b = moved[c].ProjectWorld(point_new);
    EXPECT_NEAR(a.x, b.x, 1e-9);
    EXPECT_NEAR(a.y, b.y, 1e-9);
  }
}

TEST(AccuracyCheck, TrueRigPassesAndAMovedCameraIsNamed) {
  const Rig truth = RingRig(4);
  WandSimulationOptions options;
  options.volume_half_size_mm = Vec3d(900.0, 900.0, 600.0);
  options.seed = 5;
  const SimulatedWandSession session = SimulateWandSession(truth, options);
  const AccuracyReport good = CheckWandAccuracy(truth, session.recording);
  EXPECT_FALSE(good.drifted) << (good.reasons.empty() ? "" : good.reasons[0]);
  EXPECT_LT(std::abs(good.overall.mean_mm - 500.0), 0.1);
  EXPECT_EQ(good.regions.size(), 8u);
  size_t frames = 0;
  for (const AccuracyRegion& r : good.regions) frames += r.length.frames;
  EXPECT_EQ(frames, good.overall.frames);

  // cam2 knocked: turned by 0.2 degrees about its own centre (a pan of about 2 px).
  std::vector<Camera> cameras = truth.cameras();
  const Rigid3 knock{Rigid3::RotationFromAxisAngle(Vec3d(0.0, 0.2 * std::numbers::pi / 180.0, 0.0)), Vec3d(0.0)};
  cameras[2].cam_from_world = knock * cameras[2].cam_from_world;
  const AccuracyReport knocked = CheckWandAccuracy(Rig(cameras), session.recording);
  EXPECT_TRUE(knocked.drifted) << knocked.ToJson();
  bool named = false;
  for (const std::string& reason : knocked.reasons) named |= reason.find("cam2") != std::string::npos;
  EXPECT_TRUE(named);
  // A scale change (the whole rig 1 % too large) shows as a wand measured too long.
  const Rig scaled = TransformRig(truth, Rigid3{}, 1.01);
  const AccuracyReport stretched = CheckWandAccuracy(scaled, session.recording);
  EXPECT_TRUE(stretched.drifted);
  EXPECT_NEAR(stretched.overall.mean_mm, 505.0, 0.2);
  EXPECT_NE(stretched.ToJson().find("\"drifted\": true"), std::string::npos);
}

TEST(CalibrationReport, IsSavedBesideTheRigAsJsonAndPng) {
  const Rig truth = RingRig(2);
  WandSimulationOptions options;
  options.volume_half_size_mm = Vec3d(900.0, 900.0, 600.0);
  const WandCalibrationResult result = CalibrateWand(SimulateWandSession(truth, options).recording);
  ASSERT_TRUE(result.ok);
  const auto dir = FreshTestFolder("report");
  result.rig.Save(dir / "rig.toml");
  result.report.Save(dir / "rig.toml");
  std::ifstream json(dir / "rig.report.json");
  const std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"status\": \"good\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"name\": \"cam1\""), std::string::npos);
  std::ifstream png(dir / "rig.coverage.png", std::ios::binary);
  char magic[8] = {};
  png.read(magic, 8);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace irmocap
