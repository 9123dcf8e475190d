#pragma once
// BVH (Biovision hierarchy) export of the skeleton: the H-Anim hierarchy of the 20 joints, with
// offsets from the actor's measured segments and per-frame joint rotations, so that the motion
// plays on a character in Blender, MotionBuilder or Unity.
//
// Coordinates: BVH is Y up. The file's frame is the world frame turned so that world Z (up)
// becomes BVH Y and world -Y becomes BVH Z: (x, y, z)_world -> (x, z, -y)_bvh. Blender's BVH
// importer (forward -Z, up Y) turns it back into the world frame exactly.
// Rest pose: every joint frame of joint_rotations.h equals the BVH axes (the H-Anim default pose:
// upright, facing +Z, arms hanging). A joint's OFFSET is its position in its parent's joint frame,
// the median over the take, so limbs point down (0, -length, 0). Channels: the root has
// Xposition Yposition Zposition Zrotation Xrotation Yrotation, every other joint Zrotation
// Xrotation Yrotation (local = Rz Rx Ry, degrees). A joint whose offset is not rigid over the take
// (it moves more than `rigid_tolerance_mm` in its parent's frame: skullbase, whose head model
// moves against the vest) gets position channels too, carrying its position in the parent's
// frame in each frame (they replace the OFFSET, as Blender and bvhio read them). A joint whose
// rotation is unknown in a frame keeps its last known one; unknown from the start, it stays at
// the rest pose.
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "irmocap/skeleton/joint_rotations.h"
#include "irmocap/skeleton/skeleton.h"

namespace irmocap {

struct BvhFrame {
  Skeleton skeleton;         // joint positions, world mm
  JointRotations rotations;  // world_from_joint per joint
};

struct BvhWriteOptions {
  double rate_hz = 100.0;
  double unit_mm = 10.0;  // one file unit in mm: 10 = centimetres (what most BVH readers expect)
  bool overwrite = false;
  double rigid_tolerance_mm = 0.5;  // a joint whose offset varies more gets position channels
  void Check() const;  // throws std::invalid_argument
};

// The rest pose the take implies: per joint, its offset in its parent's joint frame (mm, median
// over the frames where both are known), and how far it strays from that median (mm). Joints
// never seen get a default H-Anim proportion.
struct BvhRestPose {
  std::array<Vec3d, kNumJoints> offset_mm{};
  std::array<double, kNumJoints> spread_mm{};
};
BvhRestPose BvhRestOffsets(std::span<const BvhFrame> frames);

// The whole file as text. Throws std::invalid_argument for an empty take.
std::string BvhText(std::span<const BvhFrame> frames, const BvhWriteOptions& options = {});

// Atomic (temporary file + rename); refuses to overwrite unless asked. Throws FileError (exists,
// disk full, permission), naming the file.
void WriteBvh(const std::filesystem::path& path, std::span<const BvhFrame> frames, const BvhWriteOptions& options = {});

// The BVH frame's rotation of world axes: bvh_from_world.
Mat3d BvhFromWorld();

}  // namespace irmocap
