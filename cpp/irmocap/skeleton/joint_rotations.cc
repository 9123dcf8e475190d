#include "irmocap/skeleton/joint_rotations.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace irmocap {
namespace {

constexpr double kEps = 1e-9;

// A frame whose column `axis` (1: Y, 2: Z) points along `direction`, with X as close to
// `x_hint` as orthogonality allows; nullopt when degenerate.
std::optional<Mat3d> FrameAlong(int axis, const Vec3d& direction, const Vec3d& x_hint) {
  const double length = glm::length(direction);
  if (length < kEps) return std::nullopt;
  const Vec3d d = direction / length;
  Vec3d x = x_hint - d * glm::dot(x_hint, d);
  const double lx = glm::length(x);
  if (lx < 1e-6 * std::max(1.0, glm::length(x_hint))) return std::nullopt;
  x /= lx;
  return axis == 1 ? Mat3d(x, d, glm::cross(x, d)) : Mat3d(x, glm::cross(d, x), d);
}

// The hinge axis of joint -> child -> grandchild, signed towards `left`; the body's left when
// the limb is straight.
Vec3d HingeAxis(const Vec3d& joint, const Vec3d& child, const std::optional<Vec3d>& grandchild, const Vec3d& left) {
  if (grandchild) {
    const Vec3d n = glm::cross(child - joint, *grandchild - child);
    const double ln = glm::length(n);
    // A nearly straight limb (under ~3 degrees) has no usable hinge plane.
    if (ln > 0.05 * glm::length(child - joint) * glm::length(*grandchild - child)) {
      return glm::dot(n, left) >= 0.0 ? n / ln : -n / ln;
    }
  }
  return left;
}

}  // namespace

std::optional<Joint> ParentOf(Joint joint) {
  switch (joint) {
    case Joint::kHumanoidRoot: return std::nullopt;
    case Joint::kSacroiliac: case Joint::kVl15: return Joint::kHumanoidRoot;
    case Joint::kVt10: return Joint::kVl15;
    case Joint::kVc7: return Joint::kVt10;
    case Joint::kSkullbase: case Joint::kLShoulder: case Joint::kRShoulder: return Joint::kVc7;
    case Joint::kLElbow: return Joint::kLShoulder;
    case Joint::kRElbow: return Joint::kRShoulder;
    case Joint::kLWrist: return Joint::kLElbow;
    case Joint::kRWrist: return Joint::kRElbow;
    case Joint::kLHip: case Joint::kRHip: return Joint::kSacroiliac;
    case Joint::kLKnee: return Joint::kLHip;
    case Joint::kRKnee: return Joint::kRHip;
    case Joint::kLAnkle: return Joint::kLKnee;
    case Joint::kRAnkle: return Joint::kRKnee;
    case Joint::kLMetatarsal: return Joint::kLAnkle;
    case Joint::kRMetatarsal: return Joint::kRAnkle;
  }
  return std::nullopt;
}

std::optional<Mat3d> JointRotations::Local(Joint joint) const {
  const auto j = static_cast<size_t>(joint);
  if (!known[j]) return std::nullopt;
  const auto parent = ParentOf(joint);
  if (!parent) return world_from_joint[j];  // the root: relative to the world
  const auto p = static_cast<size_t>(*parent);
  if (!known[p]) return std::nullopt;
  return glm::transpose(world_from_joint[p]) * world_from_joint[j];
}

Mat3d HalfwayRotation(const Mat3d& a, const Mat3d& b) {
  // a * exp(0.5 * log(a^T b)), via the axis-angle of the relative rotation.
  const Mat3d r = glm::transpose(a) * b;
  const double c = std::clamp((r[0][0] + r[1][1] + r[2][2] - 1.0) / 2.0, -1.0, 1.0);
  const double angle = std::acos(c);
  if (angle < 1e-12) return a;
  // Axis from the skew part (glm: r[col][row]).
  Vec3d axis(r[1][2] - r[2][1], r[2][0] - r[0][2], r[0][1] - r[1][0]);
  const double la = glm::length(axis);
  if (la < 1e-12) {
    // 180 degrees: the axis is the eigenvector of r + I with the largest column.
    const Mat3d s = r + Mat3d(1.0);
    axis = glm::length(s[0]) > glm::length(s[1]) ? (glm::length(s[0]) > glm::length(s[2]) ? s[0] : s[2])
                                                  : (glm::length(s[1]) > glm::length(s[2]) ? s[1] : s[2]);
  }
  return a * Rigid3::RotationFromAxisAngle(glm::normalize(axis) * (0.5 * angle));
}

void ComputeJointRotations(const Skeleton& s, const Mat3d& world_from_head, const Mat3d& world_from_chest,
                           const Mat3d& world_from_pelvis, JointRotations* out) {
  out->known.fill(false);
  auto set = [&](Joint joint, const Mat3d& r) {
    out->world_from_joint[static_cast<size_t>(joint)] = r;
    out->known[static_cast<size_t>(joint)] = true;
  };
  // Torso and head: the models' frames.
  set(Joint::kHumanoidRoot, world_from_pelvis);
  set(Joint::kSacroiliac, world_from_pelvis);
  set(Joint::kVl15, HalfwayRotation(world_from_pelvis, world_from_chest));
  set(Joint::kVt10, world_from_chest);
  set(Joint::kVc7, world_from_chest);
  if (s.IsSet(Joint::kSkullbase)) set(Joint::kSkullbase, world_from_head);
  // Limbs: Y along the segment (child -> joint), X the hinge axis.
  const Vec3d chest_left = world_from_chest[0], pelvis_left = world_from_pelvis[0];
  struct Limb {
    Joint joint, child;
    std::optional<Joint> grandchild;
    bool leg;
  };
  const Limb limbs[] = {
      {Joint::kLShoulder, Joint::kLElbow, Joint::kLWrist, false}, {Joint::kRShoulder, Joint::kRElbow, Joint::kRWrist, false},
      {Joint::kLElbow, Joint::kLWrist, std::nullopt, false},      {Joint::kRElbow, Joint::kRWrist, std::nullopt, false},
      {Joint::kLHip, Joint::kLKnee, Joint::kLAnkle, true},        {Joint::kRHip, Joint::kRKnee, Joint::kRAnkle, true},
      {Joint::kLKnee, Joint::kLAnkle, std::nullopt, true},        {Joint::kRKnee, Joint::kRAnkle, std::nullopt, true},
  };
  for (const Limb& limb : limbs) {
    const auto joint = s.Get(limb.joint), child = s.Get(limb.child);
    if (!joint || !child) continue;
    // The elbow and knee take the hinge of parent -> joint -> child (their own segment is the last).
    std::optional<Vec3d> grandchild, hinge_parent;
    if (limb.grandchild) {
      grandchild = s.Get(*limb.grandchild);
    } else if (const auto parent = ParentOf(limb.joint)) {
      hinge_parent = s.Get(*parent);
    }
    const Vec3d left = limb.leg ? pelvis_left : chest_left;
    const Vec3d hinge = limb.grandchild ? HingeAxis(*joint, *child, grandchild, left)
                                        : (hinge_parent ? HingeAxis(*hinge_parent, *joint, child, left) : left);
    if (const auto frame = FrameAlong(1, *joint - *child, hinge)) set(limb.joint, *frame);
  }
  // Wrists: no hand marker, so the hand keeps the forearm's frame.
  for (auto [wrist, elbow] : {std::pair{Joint::kLWrist, Joint::kLElbow}, std::pair{Joint::kRWrist, Joint::kRElbow}}) {
    if (s.IsSet(wrist) && out->known[static_cast<size_t>(elbow)])
      set(wrist, out->world_from_joint[static_cast<size_t>(elbow)]);
  }
  // Feet: Z along the foot, X the body's left (the foot's hinge is the ankle's).
  for (auto [ankle, toe] : {std::pair{Joint::kLAnkle, Joint::kLMetatarsal}, std::pair{Joint::kRAnkle, Joint::kRMetatarsal}}) {
    const auto a = s.Get(ankle), t = s.Get(toe);
    if (!a || !t) continue;
    if (const auto frame = FrameAlong(2, *t - *a, pelvis_left)) {
      set(ankle, *frame);
      set(toe, *frame);
    }
  }
}

}  // namespace irmocap
