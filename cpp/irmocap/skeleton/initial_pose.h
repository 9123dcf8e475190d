#pragma once
// The initial pose (beyond the thesis, its §7.2 proposal): the actor stands in the thesis' suit
// with the arms out sideways (a T-pose); from one frame of unlabeled 3D markers this finds the
// cap, the vest and every limb marker by the pose's geometry, teaches the head and vest models
// (H-Anim frames) and measures all limb marker distances, instead of measuring by hand.
//
// What it relies on (and says when it does not hold): world Z is up; the actor is upright; the
// arms are out to the sides at shoulder height, so the wrists are the farthest markers left and
// right; the feet point forward; the cap carries the highest markers.
#include <array>
#include <span>
#include <string>
#include <vector>

#include "irmocap/skeleton/mocap_config.h"
#include "irmocap/skeleton/skeleton.h"
#include "irmocap/track/rigid_model.h"

namespace irmocap {

struct InitialPoseOptions {
  int cap_markers = 4;          // markers on the cap
  double cap_radius_mm = 200.0; // the cap's markers lie this close to its highest marker
  double head_tolerance_mm = 4.0;
  double vest_tolerance_mm = 6.0;
  std::string actor = "actor";
};

struct InitialPose {
  std::vector<RigidModel> models;  // "head" and "vest"
  MocapConfig config;              // the measured distances, the model names, defaults otherwise
  // Which point is what: for every limb joint (elbow, wrist, knee, ankle, metatarsal) its point.
  std::array<int32_t, kNumJoints> point_of_joint{};
  std::vector<int32_t> cap_points, vest_points;
  std::vector<std::string> notes;  // what was assumed or looked odd, in words
};

// Throws std::invalid_argument with what is wrong and what to do (too few markers, no arms out,
// the cap not found, ...).
InitialPose TeachFromInitialPose(std::span<const Vec3d> points_mm, const InitialPoseOptions& options = {});

}  // namespace irmocap
