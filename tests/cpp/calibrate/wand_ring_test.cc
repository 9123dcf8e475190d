// Any layout (issue 19, item 2): a ring of 12 inward-looking cameras where each camera sees the
// wand only together with its neighbours: at most two at once (so no third camera ever shares a
// frame with a placed pair: only the graph of pairs places them), or at most a camera and its two
// neighbours, from nominal intrinsics (a long wave meets the bounds, a short one is
// reported as not determining the poses, with how much longer to wave); and a camera that never
// shares the wand with another, named.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>

#include "calibration_test_util.h"
#include "ring_wave.h"
#include "irmocap/calibrate/wand_calibration.h"
#include "irmocap/geometry/rigid_fit.h"

namespace irmocap {
namespace {

using testing::kRingCameras;
using testing::Ring;
using testing::RingWave;

struct RingError {
  double centre_mm = 0.0, rotation_deg = 0.0, focal = 0.0;
};

// The whole rig compared after the rigid motion that best maps its centres onto the truth's (no
// L-frame is seen by all cameras); the wand fixed the scale.
RingError CompareRing(const Rig& truth, const WandCalibrationResult& result) {
  std::vector<Vec3d> estimated, expected;
  for (size_t c = 0; c < truth.size(); ++c) {
    estimated.push_back(result.rig[c].CenterInWorld());
    expected.push_back(truth[c].CenterInWorld());
  }
  const auto fit = FitRigid(estimated, expected);
  EXPECT_TRUE(fit.has_value());
  const Rig aligned = TransformRig(result.rig, fit ? fit->target_from_source : Rigid3{});
  RingError e;
  for (size_t c = 0; c < truth.size(); ++c) {
    e.centre_mm = std::max(e.centre_mm, glm::length(aligned[c].CenterInWorld() - truth[c].CenterInWorld()));
    e.rotation_deg = std::max(
        e.rotation_deg, testing::RotationAngleDeg(aligned[c].cam_from_world.rotation, truth[c].cam_from_world.rotation));
    e.focal = std::max(e.focal, std::abs(aligned[c].model.fx / truth[c].model.fx - 1.0));
  }
  std::printf("12-camera ring: centres within %.3f mm, rotations within %.4f deg, focal within %.3f %%, reprojection "
              "%.4f px, wand RMS %.3f mm, %.2f s\n",
              e.centre_mm, e.rotation_deg, 100.0 * e.focal, result.report.adjustment.final_rms_px,
              result.report.wand.rms_error_mm, result.report.time_s);
  std::printf("frames: %zu used, %zu ambiguous, %zu poor of %zu\n", result.report.frames_used,
              result.report.frames_ambiguous, result.report.frames_poor, result.report.frames_total);
  return e;
}

TEST(WandRing, TwelveCamerasSeeingTheWandOnlyInPairsOfNeighboursCalibrate) {
  const Rig truth = Ring(800.0);
  const SimulatedWandSession session = RingWave(truth, 3600, 0.98);
  // No frame is seen by more than two cameras, and those two are neighbours.
  for (const WandFrame& frame : session.recording.frames) {
    std::vector<int> seen;
    for (int c = 0; c < kRingCameras; ++c)
      if (!frame.blobs_px[c].empty()) seen.push_back(c);
    ASSERT_LE(seen.size(), 2u);
    if (seen.size() == 2) {
      ASSERT_TRUE(seen[1] - seen[0] == 1 || (seen[0] == 0 && seen[1] == kRingCameras - 1));
    }
  }
  // Intrinsics from a board (exact), held.
  const WandCalibrationResult result = CalibrateWand(session.recording);
  ASSERT_TRUE(result.ok) << (result.report.reasons.empty() ? "" : result.report.reasons[0]);
  EXPECT_LE(result.report.adjustment.final_rms_px, 1.2 * std::sqrt(2.0) * 0.1);
  const RingError e = CompareRing(truth, result);
  EXPECT_LE(e.centre_mm, 1.0);
  EXPECT_LE(e.rotation_deg, 0.05);
}

// The ring of TwelveCamerasSeeingTheWandWithTheirTwoNeighbours..., seen by at most three
// neighbours at once, from the lens' nominal values as in wand_intrinsics_test.
WandRecording NominalRingRecording(const SimulatedWandSession& session) {
  for (const WandFrame& frame : session.recording.frames) {
    size_t seen = 0;
    for (int c = 0; c < kRingCameras; ++c) seen += !frame.blobs_px[c].empty();
    EXPECT_LE(seen, 3u);
  }
  return testing::WithNominalIntrinsics(session.recording);
}

WandCalibrationResult CalibrateRefining(const WandRecording& recording) {
  WandCalibrationOptions options;
  options.intrinsics = IntrinsicsMode::kRefine;
  return CalibrateWand(recording, options);
}

// The bounds. Each camera shares the wand only with its neighbours, so its pose is tied to
// the rest through a chain of narrow overlaps, and with intrinsics estimated too (focal length
// trades against the distance along the optical axis, the principal point against the rotation)
// that takes a longer wave than a rig whose cameras all see the middle: 14400 frames, two minutes
// at 120 Hz walking twice round the ring. (3600 frames are not enough: see the next test.)
TEST(WandRing, TwelveCamerasSeeingTheWandWithTheirTwoNeighboursFromNominalIntrinsics) {
  const Rig truth = Ring(600.0);
  const SimulatedWandSession session = RingWave(truth, 14400, 1.48);
  const WandCalibrationResult result = CalibrateRefining(NominalRingRecording(session));
  ASSERT_TRUE(result.ok) << (result.report.reasons.empty() ? "" : result.report.reasons[0]);
  const RingError e = CompareRing(truth, result);
  for (size_t c = 0; c < truth.size(); ++c) {
    const CameraCalibrationQuality& q = result.report.cameras[c];
    EXPECT_LE(q.rms_px, 1.2 * std::sqrt(2.0) * 0.1) << truth[c].name;
    // The report knows these poses are determined well enough.
    EXPECT_TRUE(q.pose_determined) << truth[c].name << " expected " << q.pose_uncertainty.centre_sd_mm << " mm";
  }
  EXPECT_LE(e.focal, 0.002);
  EXPECT_LE(e.centre_mm, 1.0);
  EXPECT_LE(e.rotation_deg, 0.05);
}

// A quarter of that wave: the calibration still reaches what the data allow (the adjustment
// started at the truth gives the same errors within 0.03 mm; see BENCHMARKS.md), but that is not the
// issue's bounds, and the report says so: its expected errors match the real ones, it names the
// cameras whose pose is not determined well enough, and it says how much longer to wave.
TEST(WandRing, AShortWaveRoundTheRingIsReportedAsNotDeterminingThePoses) {
  const Rig truth = Ring(600.0);
  const SimulatedWandSession session = RingWave(truth, 3600, 1.48);
  const WandRecording recording = NominalRingRecording(session);
  const WandCalibrationResult result = CalibrateRefining(recording);
  ASSERT_TRUE(result.ok) << (result.report.reasons.empty() ? "" : result.report.reasons[0]);
  const RingError e = CompareRing(truth, result);
  EXPECT_LE(e.focal, 0.002);
  EXPECT_LE(e.centre_mm, 1.5);
  EXPECT_LE(e.rotation_deg, 0.07);
  // The expected errors (relative to the rig as a whole, as CompareRing aligns) against the real
  // ones: over the 12 cameras the RMS of each agrees within a factor 1.6. (Without the 3D points
  // marginalised out the expected errors come out 2.6 to 2.9 times too small.)
  std::vector<Vec3d> estimated, expected;
  for (size_t c = 0; c < truth.size(); ++c) {
    estimated.push_back(result.rig[c].CenterInWorld());
    expected.push_back(truth[c].CenterInWorld());
  }
  const Rig aligned = TransformRig(result.rig, FitRigid(estimated, expected)->target_from_source);
  double centre_sq = 0.0, rotation_sq = 0.0, expected_centre_sq = 0.0, expected_rotation_sq = 0.0;
  size_t undetermined = 0;
  for (size_t c = 0; c < truth.size(); ++c) {
    const double centre = glm::length(aligned[c].CenterInWorld() - truth[c].CenterInWorld());
    const double rotation =
        testing::RotationAngleDeg(aligned[c].cam_from_world.rotation, truth[c].cam_from_world.rotation);
    const PoseUncertainty& u = result.report.cameras[c].pose_uncertainty;
    ASSERT_TRUE(u.estimated);
    centre_sq += centre * centre;
    rotation_sq += rotation * rotation;
    expected_centre_sq += u.centre_sd_mm * u.centre_sd_mm;
    expected_rotation_sq += u.rotation_sd_deg * u.rotation_sd_deg;
    undetermined += !result.report.cameras[c].pose_determined;
  }
  const double centre_ratio = std::sqrt(centre_sq / expected_centre_sq);
  const double rotation_ratio = std::sqrt(rotation_sq / expected_rotation_sq);
  std::printf("real / expected error RMS: centres %.2f, rotations %.2f; %zu poses not determined\n", centre_ratio,
              rotation_ratio, undetermined);
  EXPECT_GT(centre_ratio, 1.0 / 1.6);
  EXPECT_LT(centre_ratio, 1.6);
  EXPECT_GT(rotation_ratio, 1.0 / 1.6);
  EXPECT_LT(rotation_ratio, 1.6);
  EXPECT_GE(undetermined, 3u);
  EXPECT_EQ(result.report.status, CalibrationStatus::kWeak);
  bool says_wave_longer = false;
  for (const std::string& reason : result.report.reasons)
    says_wave_longer |= reason.find("'s pose is determined to about") != std::string::npos &&
                        reason.find("times as long") != std::string::npos;
  EXPECT_TRUE(says_wave_longer);
  // Bit for bit the same on a second run.
  const WandCalibrationResult again = CalibrateRefining(recording);
  EXPECT_EQ(again.rig.ToToml(), result.rig.ToToml());
  for (size_t c = 0; c < truth.size(); ++c) {
    EXPECT_EQ(std::memcmp(&again.rig[c].cam_from_world, &result.rig[c].cam_from_world, sizeof(Rigid3)), 0) << c;
    EXPECT_EQ(std::memcmp(&again.rig[c].model, &result.rig[c].model, sizeof(CameraModel)), 0) << c;
    const PoseUncertainty &a = again.report.cameras[c].pose_uncertainty, &b = result.report.cameras[c].pose_uncertainty;
    EXPECT_EQ(std::memcmp(&a.centre_sd_mm, &b.centre_sd_mm, sizeof(double)), 0) << c;
    EXPECT_EQ(std::memcmp(&a.rotation_sd_deg, &b.rotation_sd_deg, sizeof(double)), 0) << c;
  }
}

TEST(WandRing, ACameraWithNoOverlapIsNamedWithWhatToDo) {
  const Rig truth = Ring(800.0);
  SimulatedWandSession session = RingWave(truth, 3600, 0.98);
  // ring5 sees the wand only when ring4 and ring6 do not: it never shares a frame.
  for (WandFrame& frame : session.recording.frames) {
    if (!frame.blobs_px[5].empty()) {
      frame.blobs_px[4].clear();
      frame.blobs_px[6].clear();
    }
  }
  const WandCalibrationResult result = CalibrateWand(session.recording);
  EXPECT_FALSE(result.ok);
  ASSERT_FALSE(result.report.reasons.empty());
  bool named = false;
  for (const std::string& reason : result.report.reasons) {
    std::printf("reason: %s\n", reason.c_str());
    named |= reason.find("ring5 has no path to the other cameras") != std::string::npos &&
             reason.find("wave the wand where its view overlaps a neighbour's") != std::string::npos;
  }
  EXPECT_TRUE(named);
}

}  // namespace
}  // namespace irmocap

