#pragma once
// Per-joint rotations (beyond the thesis, which gives positions only): a full frame for every
// joint, so that avatars (BVH, VMC, game engines) can be driven, with the H-Anim hierarchy.
//
// Convention (H-Anim 1.1): in the default pose the actor stands upright facing +Z with Y up,
// arms hanging, and every joint frame equals the body frame. A joint's frame is the orientation
// of the segment it moves: for a limb joint, local Y points from the child joint back to this
// joint (up along a hanging limb) and local X is the hinge axis of the limb (the normal of the
// plane through the joint, its child and its grandchild, signed to the actor's left), Z = X x Y.
// The foot (ankle, metatarsal) has Z along the foot, towards the toe. Torso joints take the pelvis
// (humanoidroot, sacroiliac, hips' reference), the chest (vt10, vc7, shoulders' reference) and the
// head model (skullbase) frames; vl15 lies half-way between pelvis and chest.
#include <array>
#include <optional>

#include "irmocap/geometry/rigid3.h"
#include "irmocap/skeleton/skeleton.h"

namespace irmocap {

// The H-Anim parent of a joint (humanoidroot has none).
std::optional<Joint> ParentOf(Joint joint);

struct JointRotations {
  std::array<Mat3d, kNumJoints> world_from_joint{};
  std::array<bool, kNumJoints> known{};
  // parent_from_joint (identity in the default pose); needs both frames known.
  std::optional<Mat3d> Local(Joint joint) const;
};

// Frames of every joint whose segment is known. `world_from_head` is the head model rotation
// (with the user offset), `world_from_chest` / `world_from_pelvis` the torso models' (the same
// for a rigid vest).
void ComputeJointRotations(const Skeleton& skeleton, const Mat3d& world_from_head, const Mat3d& world_from_chest,
                           const Mat3d& world_from_pelvis, JointRotations* out);

// The rotation half-way between two rotations (geodesic), for vl15.
Mat3d HalfwayRotation(const Mat3d& a, const Mat3d& b);

}  // namespace irmocap
