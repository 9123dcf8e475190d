#include "irmocap/skeleton/synthetic_actor.h"

#include <cmath>
#include <numbers>

#include "irmocap/skeleton/fitting_steps.h"

namespace irmocap {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

// Body (vest) frame, H-Anim: X left, Y up, Z forward; origin = the vest's central back marker.
const char* const kVestNames[] = {"sacrum", "l_hip", "r_hip", "l_shoulder", "r_shoulder", "sternum", "back", "chest"};
const Vec3d kVestMarkers[] = {
    {0.0, 0.0, 0.0},       {125.0, -70.0, 120.0}, {-125.0, -70.0, 120.0}, {175.0, 470.0, 10.0},
    {-175.0, 470.0, 10.0}, {0.0, 360.0, 125.0},   {35.0, 300.0, -55.0},   {-60.0, 215.0, 120.0},
};
// Head frame: same axes; markers around the cap at different heights, so that cameras below the
// head (the thesis' rig) do not see them collapse onto one image row and merge.
const char* const kCapNames[] = {"front_left", "front_right", "back_left", "back_right"};
const Vec3d kCapMarkers[] = {{70.0, 0.0, 55.0}, {-62.0, 35.0, 48.0}, {25.0, 75.0, -60.0}, {-58.0, 10.0, -62.0}};
const Vec3d kHeadInBody{0.0, 740.0, 40.0};  // head frame origin in the body frame

constexpr double kUpperArm = 290.0, kForearm = 250.0, kThigh = 430.0, kShank = 410.0, kFoot = 150.0;

// Direction in the body frame from abduction (away from the body, in the frontal plane, to
// the side `s` = +1 left / -1 right) and flexion (forward swing, about the body's X axis).
Vec3d LimbDirection(double s, double abduction_rad, double flexion_rad) {
  return Vec3d(s * std::sin(abduction_rad), -std::cos(abduction_rad) * std::cos(flexion_rad),
               std::cos(abduction_rad) * std::sin(flexion_rad));
}

}  // namespace

SyntheticActor::SyntheticActor(SyntheticActorOptions options) : options_(options) {}

std::vector<RigidModel> SyntheticActor::Models() const {
  RigidModel head{"head", {std::begin(kCapMarkers), std::end(kCapMarkers)}, 4.0, -1,
                  {std::begin(kCapNames), std::end(kCapNames)}};
  RigidModel vest{"vest", {std::begin(kVestMarkers), std::end(kVestMarkers)}, 6.0, 0,
                  {std::begin(kVestNames), std::end(kVestNames)}};
  return {head, vest};
}

MocapConfig SyntheticActor::Config() const {
  MocapConfig config;
  config.actor = "synthetic";
  for (LimbDistances* d : {&config.left, &config.right}) {
    *d = LimbDistances{kUpperArm, kForearm, kThigh, kShank, kFoot};
  }
  config.head_model = "head";
  config.body_model = "vest";
  config.arm_accuracy_mm = 30.0;
  config.leg_accuracy_mm = 30.0;
  config.ik_enabled = false;  // the markers sit on the joints: the found elbow is the truth
  return config;
}

void SyntheticActor::Pose(ActorMotion motion, double t, ActorFrame* frame) const {
  frame->markers_mm.clear();
  frame->labels.clear();
  frame->truth.Clear();
  const double phase = 2.0 * kPi * options_.step_hz * t;
  const bool walking = motion == ActorMotion::kWalking;
  // Vest placement: facing +X (rotated by heading), vertical bob while walking.
  const double heading = options_.heading_deg * kDeg;
  const Vec3d forward(std::cos(heading), std::sin(heading), 0.0);
  const Vec3d left(-std::sin(heading), std::cos(heading), 0.0);
  Rigid3 world_from_body;
  world_from_body.rotation = Mat3d(left, Vec3d(0, 0, 1), forward);  // columns: X, Y, Z
  const double travel = walking ? options_.walk_speed_mm_s * t : 0.0;
  world_from_body.translation =
      options_.start_mm + forward * travel + Vec3d(0, 0, 1000.0 + (walking ? 12.0 * std::cos(2.0 * phase) : 0.0));
  frame->world_from_vest = world_from_body;

  for (size_t i = 0; i < std::size(kVestMarkers); ++i) {
    frame->markers_mm.push_back(world_from_body * kVestMarkers[i]);
    frame->labels.push_back(std::string("vest/") + kVestNames[i]);
  }
  // Head: a slight nod while waving, a small sway while walking.
  const double nod = motion == ActorMotion::kWaving ? 8.0 * kDeg * std::sin(phase) : 0.0;
  const double sway = walking ? 4.0 * kDeg * std::sin(phase) : 0.0;
  Rigid3 body_from_head{fitting::RotationFromEulerXyzDeg(Vec3d(nod / kDeg, sway / kDeg, 0.0)), kHeadInBody};
  frame->world_from_head = world_from_body * body_from_head;
  for (size_t i = 0; i < std::size(kCapMarkers); ++i) {
    frame->markers_mm.push_back(frame->world_from_head * kCapMarkers[i]);
    frame->labels.push_back(std::string("head/") + kCapNames[i]);
  }

  const Joint shoulders[2] = {Joint::kLShoulder, Joint::kRShoulder};
  const Joint hips[2] = {Joint::kLHip, Joint::kRHip};
  const Joint arm[2][2] = {{Joint::kLElbow, Joint::kLWrist}, {Joint::kRElbow, Joint::kRWrist}};
  const Joint leg[2][3] = {{Joint::kLKnee, Joint::kLAnkle, Joint::kLMetatarsal},
                           {Joint::kRKnee, Joint::kRAnkle, Joint::kRMetatarsal}};
  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? 1.0 : -1.0;
    const Vec3d shoulder = kVestMarkers[side == 0 ? 3 : 4];
    const Vec3d hip = kVestMarkers[side == 0 ? 1 : 2];
    frame->truth.Set(shoulders[side], world_from_body * shoulder);
    frame->truth.Set(hips[side], world_from_body * hip);
    // Arms: opposite to the legs while walking; the right arm waves.
    const double swing = walking ? 22.0 * kDeg * std::sin(phase + (side == 0 ? kPi : 0.0)) : 0.0;
    Vec3d upper = LimbDirection(s, 14.0 * kDeg, swing);
    Vec3d fore = LimbDirection(s, 10.0 * kDeg, swing + 25.0 * kDeg);
    if (motion == ActorMotion::kTPose) {  // arms out, nearly straight
      upper = LimbDirection(s, 88.0 * kDeg, 0.0);
      fore = LimbDirection(s, 86.0 * kDeg, 6.0 * kDeg);
    }
    if (motion == ActorMotion::kWaving && side == 1) {
      upper = LimbDirection(s, 80.0 * kDeg, 15.0 * kDeg);
      const double wave = 25.0 * kDeg * std::sin(2.0 * phase);
      fore = LimbDirection(s, 170.0 * kDeg + wave, 10.0 * kDeg);
    }
    const Vec3d elbow = shoulder + kUpperArm * upper;
    const Vec3d wrist = elbow + kForearm * fore;
    // Legs: hip flexion, knee flexion in the swing phase, foot forward and slightly down.
    const double leg_phase = phase + (side == 0 ? 0.0 : kPi);
    const double hip_flexion = walking ? 20.0 * kDeg * std::sin(leg_phase) : 0.0;
    const double knee_flexion = walking ? 35.0 * kDeg * std::max(0.0, std::sin(leg_phase + 0.8)) : 0.0;
    const Vec3d knee = hip + kThigh * LimbDirection(s, 3.0 * kDeg, hip_flexion);
    const Vec3d ankle = knee + kShank * LimbDirection(s, 1.0 * kDeg, hip_flexion - knee_flexion);
    const double foot_pitch = 70.0 * kDeg + (hip_flexion - knee_flexion) * 0.5;
    const Vec3d foot = ankle + kFoot * LimbDirection(s, 0.0, foot_pitch);
    const Vec3d limb_points[5] = {elbow, wrist, knee, ankle, foot};
    const Joint limb_joints[5] = {arm[side][0], arm[side][1], leg[side][0], leg[side][1], leg[side][2]};
    for (int k = 0; k < 5; ++k) {
      const Vec3d world = world_from_body * limb_points[k];
      frame->markers_mm.push_back(world);
      frame->labels.push_back(std::string(JointName(limb_joints[k])));
      frame->truth.Set(limb_joints[k], world);
    }
  }
}

}  // namespace irmocap
