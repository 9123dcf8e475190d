// Never a mirrored or buried world (issue 19, item 3): after the floor step the world is
// right-handed, the cameras are above the floor and the take's markers on or above it. These
// build the two ways it goes wrong: an L-frame seen as the mirror image of the spec's (lying
// face down, or its legs given swapped), which puts every camera below the floor, and floors that
// cannot be right (a camera or a marker under it, a reflection).
#include <gtest/gtest.h>

#include <numbers>

#include "irmocap/calibrate/reference_frame.h"
#include "irmocap/calibrate/wand_simulation.h"
#include "irmocap/camera/ring_rig.h"

namespace irmocap {
namespace {

// The rig as a wand calibration leaves it: in the frame of its first camera.
Rig InFrameOfFirstCamera(const Rig& truth) { return TransformRig(truth, truth[0].cam_from_world); }

// 100 frames of still markers seen by `truth`.
std::vector<std::vector<std::vector<Vec2d>>> Observe(const Rig& truth, const std::vector<Vec3d>& markers) {
  WandSimulationOptions observe;
  observe.noise_px = 0.05;
  observe.seed = 3;
  const WandRecording seen = ObserveMarkers(truth, std::vector<std::vector<Vec3d>>(100, markers), observe);
  std::vector<std::vector<std::vector<Vec2d>>> blobs;
  for (const WandFrame& f : seen.frames) blobs.push_back(f.blobs_px);
  return blobs;
}

Rigid3 FloorPose() {
  return Rigid3{Rigid3::RotationFromAxisAngle(Vec3d(0.0, 0.0, 0.3)), Vec3d(100.0, -50.0, 0.0)};
}

void ExpectUpright(const Rig& rig, const ReferenceFrameResult& result) {
  ASSERT_TRUE(result.ok) << (result.reasons.empty() ? "" : result.reasons[0]);
  EXPECT_NEAR(glm::determinant(result.world_from_rig.rotation), 1.0, 1e-9);
  const Rig world = TransformRig(rig, result.world_from_rig, result.scale);
  for (const Camera& c : world.cameras()) EXPECT_GT(c.CenterInWorld().z, 1000.0) << c.name;
}

TEST(UprightWorld, AnLFrameSeenFaceDownIsTurnedOverWithTheReason) {
  const Rig truth = RingRig(4);  // cameras 2.2 m up
  LFrameSpec spec;
  spec.marker_height_mm = 8.0;
  // The mirror image of the L: its Y marker on the -Y side of the X leg.
  std::vector<Vec3d> markers = LFrameMarkers(spec, FloorPose());
  markers[2] = FloorPose() * Vec3d(0.0, -spec.y_leg_mm, spec.marker_height_mm);
  const Rig rig = InFrameOfFirstCamera(truth);
  const ReferenceFrameResult result = ReferenceFromLFrameObservations(rig, Observe(truth, markers), spec);
  ExpectUpright(rig, result);
  ASSERT_FALSE(result.reasons.empty());
  EXPECT_NE(result.reasons[0].find("turned over"), std::string::npos) << result.reasons[0];
  // X still along the X leg; the markers still marker_height above the floor; the truth's frame
  // up to the turn about X (so the truth's +Y is the result's -Y).
  const Rig world = TransformRig(rig, result.world_from_rig, result.scale);
  const Rig expected = TransformRig(truth, FloorPose().Inverse());
  for (size_t c = 0; c < truth.size(); ++c) {
    const Vec3d a = world[c].CenterInWorld(), b = expected[c].CenterInWorld();
    EXPECT_NEAR(a.x, b.x, 2.0) << c;
    EXPECT_NEAR(a.y, b.y, 2.0) << c;
    EXPECT_NEAR(a.z, b.z, 2.0) << c;
  }
}

TEST(UprightWorld, LegsGivenSwappedAreTurnedOverToo) {
  const Rig truth = RingRig(4);
  LFrameSpec spec;
  const std::vector<Vec3d> markers = LFrameMarkers(spec, FloorPose());
  LFrameSpec swapped = spec;
  std::swap(swapped.x_leg_mm, swapped.y_leg_mm);
  const Rig rig = InFrameOfFirstCamera(truth);
  const ReferenceFrameResult result = ReferenceFromLFrameObservations(rig, Observe(truth, markers), swapped);
  ExpectUpright(rig, result);
  ASSERT_FALSE(result.reasons.empty());
  EXPECT_NE(result.reasons[0].find("swap --x-leg-mm and --y-leg-mm"), std::string::npos) << result.reasons[0];
}

TEST(UprightWorld, ARightLFrameNeedsNoFix) {
  const Rig truth = RingRig(4);
  const LFrameSpec spec;
  const Rig rig = InFrameOfFirstCamera(truth);
  const ReferenceFrameResult result =
      ReferenceFromLFrameObservations(rig, Observe(truth, LFrameMarkers(spec, FloorPose())), spec);
  ExpectUpright(rig, result);
  EXPECT_TRUE(result.reasons.empty()) << result.reasons[0];
}

TEST(UprightWorld, ACameraBelowTheFloorIsRefusedByName) {
  // The L-frame on a table 1.2 m up, a camera at 0.6 m looking up at the volume: the floor the
  // L-frame gives would bury it.
  std::vector<Camera> cameras = RingRig(4).cameras();
  cameras[3].cam_from_world = Rigid3::LookAt(Vec3d(0.0, -2500.0, 600.0), Vec3d(0.0, 0.0, 1300.0), Vec3d(0, 0, 1));
  const Rig truth(cameras);
  const LFrameSpec spec;
  const Rigid3 on_table{FloorPose().rotation, Vec3d(100.0, -50.0, 1200.0)};
  const Rig rig = InFrameOfFirstCamera(truth);
  const ReferenceFrameResult result =
      ReferenceFromLFrameObservations(rig, Observe(truth, LFrameMarkers(spec, on_table)), spec);
  EXPECT_FALSE(result.ok);
  ASSERT_FALSE(result.reasons.empty());
  EXPECT_NE(result.reasons[0].find("cam3 is"), std::string::npos) << result.reasons[0];
  EXPECT_NE(result.reasons[0].find("below the floor"), std::string::npos) << result.reasons[0];
}

TEST(UprightWorld, MarkersOfTheTakeUnderTheFloorAreRefused) {
  const Rig rig = RingRig(4);
  ReferenceFrameResult result;
  result.ok = true;  // the rig's own frame: Z up, floor at 0
  EnsureUpright(rig, {Vec3d(0.0, 0.0, 10.0), Vec3d(0.0, 0.0, -5.0)}, 0.0, result);  // 5 mm: within tolerance
  EXPECT_TRUE(result.ok);
  EnsureUpright(rig, {Vec3d(0.0, 0.0, 10.0), Vec3d(300.0, 0.0, -150.0)}, 0.0, result);
  EXPECT_FALSE(result.ok);
  ASSERT_FALSE(result.reasons.empty());
  EXPECT_NE(result.reasons[0].find("1 marker(s) of the take are below the floor (the lowest 150 mm)"),
            std::string::npos)
      << result.reasons[0];
}

TEST(UprightWorld, AReflectionIsRefused) {
  const Rig rig = RingRig(4);
  ReferenceFrameResult result;
  result.ok = true;
  result.world_from_rig.rotation = Mat3d(Vec3d(1.0, 0.0, 0.0), Vec3d(0.0, -1.0, 0.0), Vec3d(0.0, 0.0, 1.0));  // Y mirrored
  EnsureUpright(rig, {}, 0.0, result);
  EXPECT_FALSE(result.ok);
  ASSERT_FALSE(result.reasons.empty());
  EXPECT_NE(result.reasons[0].find("mirrored"), std::string::npos);
}

}  // namespace
}  // namespace irmocap
