// Intrinsics from the wand (issue 19, item 1): rendered waves through cameras with barrel
// distortion and off-centre principal points, calibrated from the lens' nominal focal length
// (10 % off), the image centre and no distortion, as a user without a chessboard session starts.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "calibration_test_util.h"
#include "irmocap/calibrate/wand_calibration.h"
#include "irmocap/camera/thesis_rig.h"

namespace irmocap {
namespace {

using testing::AlignWithLFrame;
using testing::Compare;
using testing::RigError;

// VGA cameras with 1000 px lenses and barrel distortion on a 1.8 m ring at 1.6 m height; each
// principal point a few pixels off the image centre, differently per camera.
Rig DistortedStudioRig(int num_cameras) {
  RingRigOptions options;
  options.focal_px = 1000.0;
  options.radius_mm = 1800.0;
  options.height_mm = 1600.0;
  options.distortion = {-0.22, 0.09, 0.0, 0.0, 0.0};
  std::vector<Camera> cameras = RingRig(num_cameras, options).cameras();
  for (size_t c = 0; c < cameras.size(); ++c) {
    cameras[c].model.cx += 6.0 * std::sin(1.3 * static_cast<double>(c) + 0.4);
    cameras[c].model.cy += 5.0 * std::cos(0.9 * static_cast<double>(c) + 1.1);
    cameras[c].model.fx = cameras[c].model.fy = 1000.0 * (1.0 + 0.01 * std::sin(2.1 * static_cast<double>(c)));
  }
  return Rig(std::move(cameras));
}

WandSimulationOptions Wave() {
  WandSimulationOptions options;  // 500 mm wand, 0.1 px noise per axis
  options.num_frames = 1000;  // 10 s at 100 frames/s
  options.volume_half_size_mm = Vec3d(600.0, 600.0, 500.0);
  return options;
}

// What the user knows: the lens' nominal focal length, 10 % off (alternately long and short),
// the principal point at the image centre, no distortion.
void UseNominalIntrinsics(WandRecording& recording) {
  for (size_t c = 0; c < recording.intrinsics.size(); ++c) {
    CameraModel& m = recording.intrinsics[c];
    m.fx = m.fy = m.fx * (c % 2 == 0 ? 1.10 : 0.90);
    m.cx = 0.5 * (m.width - 1);
    m.cy = 0.5 * (m.height - 1);
    m.distortion = {};
  }
}

WandCalibrationResult CalibrateFromNominal(int num_cameras, const Rig& truth, const WandSimulationOptions& wave,
                                           IntrinsicsMode mode) {
  SimulatedWandSession session = SimulateWandSession(truth, wave);
  UseNominalIntrinsics(session.recording);
  WandCalibrationOptions options;
  options.intrinsics = mode;
  (void)num_cameras;
  return CalibrateWand(session.recording, options);
}

void ExpectRecovered(int num_cameras) {
  const Rig truth = DistortedStudioRig(num_cameras);
  const WandSimulationOptions wave = Wave();
  const double injected_rms_px = wave.noise_px * std::sqrt(2.0);
  const WandCalibrationResult result = CalibrateFromNominal(num_cameras, truth, wave, IntrinsicsMode::kRefine);
  ASSERT_TRUE(result.ok) << (result.report.reasons.empty() ? "" : result.report.reasons[0]);
  for (const std::string& r : result.report.reasons) std::printf("reason: %s\n", r.c_str());
  EXPECT_EQ(result.report.status, CalibrationStatus::kGood);
  EXPECT_LE(result.report.adjustment.final_rms_px, 1.2 * injected_rms_px);
  double worst_focal = 0.0;
  for (size_t c = 0; c < truth.size(); ++c) {
    const CameraCalibrationQuality& q = result.report.cameras[c];
    const CameraModel& m = result.rig[c].model;
    EXPECT_LE(q.rms_px, 1.2 * injected_rms_px) << q.name;
    EXPECT_TRUE(q.intrinsics_refined) << q.name;
    EXPECT_TRUE(q.intrinsics_determined) << q.name << " corner sd " << q.uncertainty.corner_sd_px;
    EXPECT_EQ(result.rig[c].intrinsics_source, IntrinsicsSource::kWand);
    const double focal_error = std::abs(m.fx / truth[c].model.fx - 1.0);
    worst_focal = std::max(worst_focal, focal_error);
    EXPECT_LE(focal_error, 0.002) << q.name << " fx " << m.fx << " truth " << truth[c].model.fx;
    EXPECT_NEAR(m.cx, truth[c].model.cx, 1.5) << q.name;
    EXPECT_NEAR(m.cy, truth[c].model.cy, 1.5) << q.name;
    // The focal length's uncertainty explains its error (within 4 sigma, and a sigma that means something).
    EXPECT_LT(q.uncertainty.focal_sd_px, 2.0) << q.name;
    std::printf("%s: fx %.2f (truth %.2f, sd %.3f) cx %.2f (%.2f, sd %.3f) cy %.2f (%.2f, sd %.3f) k1 %.4f (%.4f, sd "
                "%.4f) k2 %.4f (%.4f, sd %.4f) corner sd %.3f px, rms %.4f px\n",
                q.name.c_str(), m.fx, truth[c].model.fx, q.uncertainty.focal_sd_px, m.cx, truth[c].model.cx,
                q.uncertainty.cx_sd_px, m.cy, truth[c].model.cy, q.uncertainty.cy_sd_px, m.distortion[0],
                truth[c].model.distortion[0], q.uncertainty.k1_sd, m.distortion[1], truth[c].model.distortion[1],
                q.uncertainty.k2_sd, q.uncertainty.corner_sd_px, q.rms_px);
  }
  const Rig aligned = AlignWithLFrame(truth, result.rig, wave.noise_px);
  const RigError error = Compare(truth, aligned);
  EXPECT_LE(error.max_centre_mm, 1.0);
  EXPECT_LE(error.max_rotation_deg, 0.05);
  std::printf("%d cameras from nominal intrinsics: centres within %.3f mm, rotations within %.4f deg, focal within "
              "%.3f %%, reprojection %.4f px (injected %.4f), wand RMS %.3f mm, %.2f s\n",
              num_cameras, error.max_centre_mm, error.max_rotation_deg, 100.0 * worst_focal,
              result.report.adjustment.final_rms_px, injected_rms_px, result.report.wand.rms_error_mm,
              result.report.time_s);
}

TEST(WandIntrinsics, FourDistortedCamerasFromNominalIntrinsics) { ExpectRecovered(4); }

TEST(WandIntrinsics, EightDistortedCamerasFromNominalIntrinsics) { ExpectRecovered(8); }

TEST(WandIntrinsics, HeldNominalIntrinsicsAreNotEnough) {
  // The starting point: with the intrinsics held the same wave fits far worse.
  const Rig truth = DistortedStudioRig(4);
  const WandCalibrationResult held = CalibrateFromNominal(4, truth, Wave(), IntrinsicsMode::kFixed);
  EXPECT_NE(held.report.status, CalibrationStatus::kGood);
  for (const CameraCalibrationQuality& q : held.report.cameras) EXPECT_FALSE(q.intrinsics_refined);
}

TEST(WandIntrinsics, SameResultBitForBit) {
  const Rig truth = DistortedStudioRig(4);
  const WandCalibrationResult a = CalibrateFromNominal(4, truth, Wave(), IntrinsicsMode::kRefine);
  const WandCalibrationResult b = CalibrateFromNominal(4, truth, Wave(), IntrinsicsMode::kRefine);
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_EQ(a.rig.ToToml(), b.rig.ToToml());
  for (size_t c = 0; c < truth.size(); ++c) {
    EXPECT_EQ(std::memcmp(&a.rig[c].cam_from_world, &b.rig[c].cam_from_world, sizeof(Rigid3)), 0) << c;
    EXPECT_EQ(std::memcmp(&a.rig[c].model, &b.rig[c].model, sizeof(CameraModel)), 0) << c;
  }
  EXPECT_EQ(a.report.ToJson().substr(0, 200), b.report.ToJson().substr(0, 200));
}

TEST(WandIntrinsics, AutoRefinesOnlyCamerasWithoutBoardIntrinsics) {
  const Rig truth = DistortedStudioRig(4);
  SimulatedWandSession session = SimulateWandSession(truth, Wave());
  // cam0 and cam2 come from `calibrate intrinsics` (exact); cam1 and cam3 are nominal.
  session.recording.intrinsics_sources = {IntrinsicsSource::kBoard, IntrinsicsSource::kUnknown,
                                          IntrinsicsSource::kBoard, IntrinsicsSource::kWand};
  for (size_t c : {1u, 3u}) {
    CameraModel& m = session.recording.intrinsics[c];
    m.fx = m.fy = m.fx * 1.1;
    m.distortion = {};
  }
  WandCalibrationOptions options;
  options.intrinsics = IntrinsicsMode::kAuto;
  const WandCalibrationResult result = CalibrateWand(session.recording, options);
  ASSERT_TRUE(result.ok) << (result.report.reasons.empty() ? "" : result.report.reasons[0]);
  for (size_t c = 0; c < 4; ++c) {
    const bool board = c % 2 == 0;
    EXPECT_EQ(result.report.cameras[c].intrinsics_refined, !board) << c;
    EXPECT_EQ(result.rig[c].intrinsics_source, board ? IntrinsicsSource::kBoard : IntrinsicsSource::kWand) << c;
    if (board) EXPECT_EQ(std::memcmp(&result.rig[c].model, &truth[c].model, sizeof(CameraModel)), 0) << c;
    EXPECT_NEAR(result.rig[c].model.fx / truth[c].model.fx, 1.0, 0.002) << c;
  }
  // The report says it per camera.
  const std::string json = result.report.ToJson();
  EXPECT_NE(json.find("\"refined\": true, \"source\": \"wand\""), std::string::npos);
  EXPECT_NE(json.find("\"refined\": false, \"source\": \"board\""), std::string::npos);
}

TEST(WandIntrinsics, AutoHoldsIntrinsicsTheWaveDoesNotDetermine) {
  // A single marker seen by two cameras: without the wand's length two views cannot tell focal
  // length and principal point from the pose (refined, they are reported as undetermined); auto
  // holds them as given and says why, with what to do.
  const Rig truth = ThesisRig(2);
  WandSimulationOptions wave;
  wave.wand_length_mm = 0.0;
  const SimulatedWandSession session = SimulateWandSession(truth, wave);
  WandCalibrationOptions refine;
  refine.intrinsics = IntrinsicsMode::kRefine;
  const WandCalibrationResult refined = CalibrateWand(session.recording, refine);
  ASSERT_TRUE(refined.ok);
  EXPECT_FALSE(refined.report.cameras[0].intrinsics_determined);
  WandCalibrationOptions automatic;
  automatic.intrinsics = IntrinsicsMode::kAuto;
  const WandCalibrationResult result = CalibrateWand(session.recording, automatic);
  ASSERT_TRUE(result.ok) << (result.report.reasons.empty() ? "" : result.report.reasons[0]);
  for (size_t c = 0; c < 2; ++c) {
    EXPECT_FALSE(result.report.cameras[c].intrinsics_refined) << c;
    EXPECT_EQ(std::memcmp(&result.rig[c].model, &truth[c].model, sizeof(CameraModel)), 0) << c;
  }
  ASSERT_FALSE(result.report.reasons.empty());
  EXPECT_NE(result.report.reasons[0].find("cam0's intrinsics were held as given: this wave does not determine them"),
            std::string::npos)
      << result.report.reasons[0];
}

}  // namespace
}  // namespace irmocap
