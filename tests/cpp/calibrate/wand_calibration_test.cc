// Wand calibration on simulator sessions with a known rig: accuracy after aligning to an
// L-frame, reprojection at the noise floor, wand length, determinism, and the reasons given
// when a camera sees too little.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>

#include "calibration_test_util.h"
#include "irmocap/calibrate/reference_frame.h"
#include "irmocap/calibrate/wand_calibration.h"
#include "irmocap/calibrate/wand_simulation.h"
#include "irmocap/camera/ring_rig.h"
#include "irmocap/camera/thesis_rig.h"

namespace irmocap {
namespace {

using testing::AlignWithLFrame;
using testing::Compare;
using testing::RigError;

// The studio of these tests: VGA cameras with 1000 px lenses (about 35 degrees wide) on a
// 1.8 m ring at 1.6 m height, the wand waved through a 1 x 1 x 0.8 m box. With 0.1 px noise a
// single frame's wand length is then measured to about 0.25 mm (the thesis' near-parallel pair
// at 3.5 m sees depth far worse: see BENCHMARKS.md).
Rig StudioRig(int num_cameras) {
  RingRigOptions options;
  options.focal_px = 1000.0;
  options.radius_mm = 1800.0;
  options.height_mm = 1600.0;
  return RingRig(num_cameras, options);
}

WandSimulationOptions StudioWave() {
  WandSimulationOptions options;  // 300 frames, 500 mm wand, 0.1 px noise per axis
  options.volume_half_size_mm = Vec3d(500.0, 500.0, 400.0);
  return options;
}

void ExpectAccurate(int num_cameras) {
  const Rig truth = StudioRig(num_cameras);
  const WandSimulationOptions options = StudioWave();
  // Noise of sigma per axis gives a 2D error whose RMS length is sigma * sqrt(2).
  const double injected_rms_px = options.noise_px * std::sqrt(2.0);
  const SimulatedWandSession session = SimulateWandSession(truth, options);
  const WandCalibrationResult result = CalibrateWand(session.recording);
  ASSERT_TRUE(result.ok) << (result.report.reasons.empty() ? "" : result.report.reasons[0]);
  EXPECT_EQ(result.report.status, CalibrationStatus::kGood);
  for (const CameraCalibrationQuality& q : result.report.cameras) {
    EXPECT_LE(q.rms_px, 1.2 * injected_rms_px) << q.name;
    EXPECT_GT(q.observations, 200u) << q.name;
  }
  EXPECT_LE(result.report.adjustment.final_rms_px, 1.2 * injected_rms_px);
  EXPECT_LE(result.report.wand.rms_error_mm, 0.3);
  EXPECT_GT(result.report.wand.frames, 100u);

  const Rig aligned = AlignWithLFrame(truth, result.rig, options.noise_px);
  const RigError error = Compare(truth, aligned);
  EXPECT_LT(error.max_centre_mm, 1.0);
  EXPECT_LT(error.max_rotation_deg, 0.05);
  std::printf("%d cameras: centres within %.3f mm, rotations within %.4f deg, reprojection %.4f px, wand RMS %.3f mm, "
              "%.3f s\n",
              num_cameras, error.max_centre_mm, error.max_rotation_deg, result.report.adjustment.final_rms_px,
              result.report.wand.rms_error_mm, result.report.time_s);
}

TEST(WandCalibration, TwoCamerasRecoverTheRig) { ExpectAccurate(2); }

TEST(WandCalibration, FourCamerasRecoverTheRig) { ExpectAccurate(4); }

TEST(WandCalibration, SameInputGivesTheSameRigBitForBit) {
  const Rig truth = StudioRig(3);
  const SimulatedWandSession session = SimulateWandSession(truth, StudioWave());
  const WandCalibrationResult a = CalibrateWand(session.recording);
  const WandCalibrationResult b = CalibrateWand(session.recording);
  ASSERT_TRUE(a.ok && b.ok);
  for (size_t c = 0; c < truth.size(); ++c) {
    EXPECT_EQ(std::memcmp(&a.rig[c].cam_from_world, &b.rig[c].cam_from_world, sizeof(Rigid3)), 0) << c;
  }
  EXPECT_EQ(a.rig.ToToml(), b.rig.ToToml());
}

TEST(WandCalibration, ToleratesDropsAndOutliers) {
  const Rig truth = StudioRig(4);
  WandSimulationOptions options = StudioWave();
  options.drop_probability = 0.05;
  SimulatedWandSession session = SimulateWandSession(truth, options);
  // Gross outliers: in 3 % of the frames one camera's blob is 15 px off (a glint merged with it).
  for (size_t f = 0; f < session.recording.frames.size(); f += 33) {
    auto& blobs = session.recording.frames[f].blobs_px[f % 4];
    if (!blobs.empty()) blobs[0] += Vec2d(15.0, -9.0);
  }
  const WandCalibrationResult result = CalibrateWand(session.recording);
  ASSERT_TRUE(result.ok);
  size_t outliers = 0;
  for (const auto& q : result.report.cameras) {
    EXPECT_LE(q.rms_px, 1.2 * options.noise_px * std::sqrt(2.0)) << q.name;
    outliers += q.outliers;
  }
  EXPECT_GE(outliers + result.report.frames_poor, 1u);
  const RigError error = Compare(truth, AlignWithLFrame(truth, result.rig, options.noise_px));
  EXPECT_LT(error.max_centre_mm, 1.5);
  EXPECT_LT(error.max_rotation_deg, 0.08);
}

TEST(WandCalibration, RefinesIntrinsicsThatAreSlightlyOff) {
  const Rig truth = StudioRig(4);
  SimulatedWandSession session = SimulateWandSession(truth, StudioWave());
  // The recording's intrinsics are 1 % off in focal length (fx and fy in opposite directions, so
  // the aspect ratio is refined too) and 3 px off in principal point.
  for (CameraModel& m : session.recording.intrinsics) {
    m.fx *= 1.01;
    m.fy *= 0.99;
    m.cx += 3.0;
  }
  const WandCalibrationResult fixed = CalibrateWand(session.recording);
  WandCalibrationOptions options;
  options.adjustment.refine_intrinsics = true;
  options.adjustment.refine_aspect = true;
  const WandCalibrationResult refined = CalibrateWand(session.recording, options);
  ASSERT_TRUE(fixed.ok && refined.ok);
  EXPECT_GT(fixed.report.adjustment.final_rms_px, 2.0 * refined.report.adjustment.final_rms_px);
  EXPECT_LE(refined.report.adjustment.final_rms_px, 1.2 * 0.1 * std::sqrt(2.0));
  for (size_t c = 0; c < truth.size(); ++c) {
    EXPECT_NEAR(refined.rig[c].model.fx / truth[c].model.fx, 1.0, 0.002) << c;
    EXPECT_NEAR(refined.rig[c].model.fy / truth[c].model.fy, 1.0, 0.002) << c;
    EXPECT_NEAR(refined.rig[c].model.cx, truth[c].model.cx, 1.0) << c;
  }
}

TEST(WandCalibration, SingleMarkerWithScaleFromTheLFrame) {
  const Rig truth = ThesisRig(2);
  WandSimulationOptions options;
  options.wand_length_mm = 0.0;  // the thesis' method: one marker
  const SimulatedWandSession session = SimulateWandSession(truth, options);
  const WandCalibrationResult result = CalibrateWand(session.recording);
  ASSERT_TRUE(result.ok) << (result.report.reasons.empty() ? "" : result.report.reasons[0]);
  EXPECT_LE(result.report.adjustment.final_rms_px, 1.2 * options.noise_px * std::sqrt(2.0));
  const Rig aligned = AlignWithLFrame(truth, result.rig, options.noise_px, /*estimate_scale=*/true);
  const RigError error = Compare(truth, aligned);
  // The scale comes from an 800 mm sum of legs measured once: a few mm at 3.5 m.
  EXPECT_LT(error.max_centre_mm, 10.0);
  EXPECT_LT(error.max_rotation_deg, 0.1);
}

TEST(WandCalibration, CameraThatSeesOnlyACornerIsNamedWithItsRegion) {
  // Wider lenses than the studio's, so that the whole wand fits into a corner of the image.
  const Rig truth = RingRig(3);
  WandSimulationOptions options;
  options.volume_half_size_mm = Vec3d(900.0, 900.0, 600.0);
  options.restricted_camera = 2;
  options.restricted_region[0] = 0.0;  // x0
  options.restricted_region[1] = 0.0;  // y0
  options.restricted_region[2] = 0.45;  // x1
  options.restricted_region[3] = 0.45;  // y1
  const SimulatedWandSession session = SimulateWandSession(truth, options);
  const WandCalibrationResult result = CalibrateWand(session.recording);
  EXPECT_NE(result.report.status, CalibrationStatus::kGood);
  ASSERT_FALSE(result.report.reasons.empty());
  bool named = false;
  for (const std::string& reason : result.report.reasons) {
    std::printf("reason: %s\n", reason.c_str());
    if (reason.find(truth[2].name) != std::string::npos && reason.find("top-left corner") != std::string::npos &&
        reason.find("wave the wand through the right side and the bottom") != std::string::npos)
      named = true;
  }
  EXPECT_TRUE(named);
}

TEST(WandCalibration, TooFewFramesFailsNamingTheCamera) {
  const Rig truth = ThesisRig(2);
  WandSimulationOptions options;
  options.num_frames = 20;
  const SimulatedWandSession session = SimulateWandSession(truth, options);
  const WandCalibrationResult result = CalibrateWand(session.recording);
  EXPECT_FALSE(result.ok);
  EXPECT_EQ(result.report.status, CalibrationStatus::kFailed);
  ASSERT_FALSE(result.report.reasons.empty());
  EXPECT_NE(result.report.reasons[0].find(truth[0].name), std::string::npos) << result.report.reasons[0];
  EXPECT_NE(result.report.reasons[0].find("20 frames"), std::string::npos) << result.report.reasons[0];
}

TEST(WandCalibration, BadInputIsRejectedWithAMessage) {
  WandRecording recording;
  recording.camera_names = {"cam0"};
  recording.intrinsics.resize(1);
  EXPECT_THROW(CalibrateWand(recording), std::invalid_argument);
  WandCalibrationOptions options;
  options.outlier_threshold_px = -1;
  const SimulatedWandSession session = SimulateWandSession(ThesisRig(2), WandSimulationOptions{});
  EXPECT_THROW(CalibrateWand(session.recording, options), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
