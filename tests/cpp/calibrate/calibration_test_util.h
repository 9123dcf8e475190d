#pragma once
// Shared by the wand calibration tests: the studio rig and wave, the L-frame the calibrated rig is
// aligned to, and the comparison with the truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "irmocap/calibrate/reference_frame.h"
#include "irmocap/calibrate/wand_simulation.h"
#include "irmocap/camera/rig.h"
#include "irmocap/camera/ring_rig.h"

namespace irmocap::testing {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

inline double RotationAngleDeg(const Mat3d& a, const Mat3d& b) {
  const Mat3d d = glm::transpose(a) * b;
  const double c = (d[0][0] + d[1][1] + d[2][2] - 1.0) / 2.0;
  return std::acos(std::clamp(c, -1.0, 1.0)) * kDegPerRad;
}

// The L-frame of these tests: on a stand in the middle of the volume, turned by 20 degrees.
// Its frame is the room frame the calibrated rig is aligned to.
inline Rigid3 WorldFromLFrame() {
  return Rigid3{Rigid3::RotationFromAxisAngle(Vec3d(0.0, 0.0, 20.0 * std::numbers::pi / 180.0)),
                Vec3d(-200.0, -100.0, 750.0)};
}

// The calibrated rig put into the room frame with an L-frame observed for 100 frames.
inline Rig AlignWithLFrame(const Rig& truth, const Rig& calibrated, double noise_px, bool estimate_scale = false) {
  const LFrameSpec spec;
  const std::vector<Vec3d> markers = LFrameMarkers(spec, WorldFromLFrame());
  WandSimulationOptions observe;
  observe.noise_px = noise_px;
  observe.seed = 99;
  const std::vector<std::vector<Vec3d>> still(100, markers);
  const WandRecording seen = ObserveMarkers(truth, still, observe);
  std::vector<std::vector<std::vector<Vec2d>>> blobs;
  for (const WandFrame& f : seen.frames) blobs.push_back(f.blobs_px);
  const ReferenceFrameResult reference = ReferenceFromLFrameObservations(calibrated, blobs, spec, estimate_scale);
  EXPECT_TRUE(reference.ok) << (reference.reasons.empty() ? "" : reference.reasons[0]) << " legs "
                            << reference.x_leg_mm << " " << reference.y_leg_mm << " angle " << reference.corner_angle_deg;
  return TransformRig(calibrated, reference.world_from_rig, reference.scale);
}

struct RigError {
  double max_centre_mm = 0.0;
  double max_rotation_deg = 0.0;
};

// Compares in the L-frame's frame.
inline RigError Compare(const Rig& truth_in_world, const Rig& estimate) {
  const Rig truth = TransformRig(truth_in_world, WorldFromLFrame().Inverse());
  RigError e;
  for (size_t c = 0; c < truth.size(); ++c) {
    e.max_centre_mm = std::max(e.max_centre_mm, glm::length(truth[c].CenterInWorld() - estimate[c].CenterInWorld()));
    e.max_rotation_deg = std::max(e.max_rotation_deg, RotationAngleDeg(truth[c].cam_from_world.rotation,
                                                                       estimate[c].cam_from_world.rotation));
  }
  return e;
}

}  // namespace irmocap::testing
