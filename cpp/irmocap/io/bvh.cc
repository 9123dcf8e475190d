#include "irmocap/io/bvh.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <numbers>
#include <optional>
#include <sstream>

#include "irmocap/io/marker_trajectories.h"
#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// Children in H-Anim order, for writing the hierarchy depth first.
std::vector<Joint> ChildrenOf(Joint parent) {
  std::vector<Joint> children;
  for (size_t j = 0; j < kNumJoints; ++j) {
    const auto joint = static_cast<Joint>(j);
    const auto p = ParentOf(joint);
    if (p && *p == parent) children.push_back(joint);
  }
  return children;
}

// A stand-in when a joint was never seen: rough adult proportions (mm, parent frame).
Vec3d DefaultOffset(Joint joint) {
  switch (joint) {
    case Joint::kHumanoidRoot: return Vec3d(0.0);
    case Joint::kSacroiliac: return Vec3d(0.0, -30.0, 0.0);
    case Joint::kVl15: return Vec3d(0.0, 100.0, 0.0);
    case Joint::kVt10: return Vec3d(0.0, 150.0, 0.0);
    case Joint::kVc7: return Vec3d(0.0, 200.0, 0.0);
    case Joint::kSkullbase: return Vec3d(0.0, 120.0, 0.0);
    case Joint::kLShoulder: return Vec3d(180.0, -30.0, 0.0);
    case Joint::kRShoulder: return Vec3d(-180.0, -30.0, 0.0);
    case Joint::kLHip: return Vec3d(90.0, -60.0, 0.0);
    case Joint::kRHip: return Vec3d(-90.0, -60.0, 0.0);
    case Joint::kLElbow: case Joint::kRElbow: return Vec3d(0.0, -290.0, 0.0);
    case Joint::kLWrist: case Joint::kRWrist: return Vec3d(0.0, -260.0, 0.0);
    case Joint::kLKnee: case Joint::kRKnee: return Vec3d(0.0, -420.0, 0.0);
    case Joint::kLAnkle: case Joint::kRAnkle: return Vec3d(0.0, -410.0, 0.0);
    case Joint::kLMetatarsal: case Joint::kRMetatarsal: return Vec3d(0.0, -60.0, 140.0);
  }
  return Vec3d(0.0);
}

// The End Site of a leaf joint: where its segment ends (mm, joint frame).
Vec3d EndSite(Joint joint) {
  switch (joint) {
    case Joint::kSkullbase: return Vec3d(0.0, 180.0, 0.0);
    case Joint::kLWrist: case Joint::kRWrist: return Vec3d(0.0, -80.0, 0.0);
    case Joint::kLMetatarsal: case Joint::kRMetatarsal: return Vec3d(0.0, 0.0, 60.0);
    default: return Vec3d(0.0, 50.0, 0.0);
  }
}

// R = Rz(z) Rx(x) Ry(y): the BVH channel order "Zrotation Xrotation Yrotation". Angles in degrees.
Vec3d EulerZxyDeg(const Mat3d& r) {
  // glm is column-major: r[c][row]. With R = Rz Rx Ry: R(2,1) = sin x.
  const double r21 = r[1][2];
  const double x = std::asin(std::clamp(r21, -1.0, 1.0));
  double z, y;
  if (std::abs(r21) < 1.0 - 1e-12) {
    z = std::atan2(-r[1][0], r[1][1]);  // -R(0,1), R(1,1)
    y = std::atan2(-r[0][2], r[2][2]);  // -R(2,0), R(2,2)
  } else {  // gimbal lock: put everything into z
    z = std::atan2(r[0][1], r[0][0]);
    y = 0.0;
  }
  return Vec3d(z, x, y) * kDegPerRad;
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

void WriteJoint(std::ostringstream& out, Joint joint, int depth, const std::array<Vec3d, kNumJoints>& offsets,
                const std::array<bool, kNumJoints>& positioned, double unit_mm, std::vector<Joint>& order) {
  const std::string indent(2 * depth, ' ');
  const bool root = !ParentOf(joint);
  out << indent << (root ? "ROOT " : "JOINT ") << JointName(joint) << "\n" << indent << "{\n";
  const Vec3d o = offsets[static_cast<size_t>(joint)] / unit_mm;
  out << indent << "  OFFSET " << o.x << " " << o.y << " " << o.z << "\n";
  out << indent << "  CHANNELS " << (positioned[static_cast<size_t>(joint)] ? "6 Xposition Yposition Zposition " : "3 ")
      << "Zrotation Xrotation Yrotation\n";
  order.push_back(joint);
  const std::vector<Joint> children = ChildrenOf(joint);
  for (Joint child : children) WriteJoint(out, child, depth + 1, offsets, positioned, unit_mm, order);
  if (children.empty()) {
    const Vec3d e = EndSite(joint) / unit_mm;
    out << indent << "  End Site\n" << indent << "  {\n" << indent << "    OFFSET " << e.x << " " << e.y << " " << e.z
        << "\n" << indent << "  }\n";
  }
  out << indent << "}\n";
}

}  // namespace

void BvhWriteOptions::Check() const {
  IRMOCAP_THROW_CHECK(rate_hz > 0.0 && std::isfinite(rate_hz)) << "rate_hz must be > 0, got " << rate_hz;
  IRMOCAP_THROW_CHECK(unit_mm > 0.0 && std::isfinite(unit_mm)) << "unit_mm must be > 0, got " << unit_mm;
  IRMOCAP_THROW_CHECK(rigid_tolerance_mm >= 0.0) << "rigid_tolerance_mm must be >= 0, got " << rigid_tolerance_mm;
}

Mat3d BvhFromWorld() {
  // Columns are the images of world X, Y, Z: X -> X, Y -> -Z, Z -> Y.
  return Mat3d(Vec3d(1.0, 0.0, 0.0), Vec3d(0.0, 0.0, -1.0), Vec3d(0.0, 1.0, 0.0));
}

// A joint's position in its parent's joint frame in one frame (mm), if both are known.
std::optional<Vec3d> LocalOffset(const BvhFrame& f, Joint joint) {
  const auto parent = ParentOf(joint);
  if (!parent) return std::nullopt;
  const auto here = f.skeleton.Get(joint), there = f.skeleton.Get(*parent);
  const auto p = static_cast<size_t>(*parent);
  if (!here || !there || !f.rotations.known[p]) return std::nullopt;
  return glm::transpose(f.rotations.world_from_joint[p]) * (*here - *there);
}

BvhRestPose BvhRestOffsets(std::span<const BvhFrame> frames) {
  BvhRestPose rest;
  for (size_t j = 0; j < kNumJoints; ++j) {
    const auto joint = static_cast<Joint>(j);
    if (!ParentOf(joint)) continue;
    std::array<std::vector<double>, 3> samples;
    for (const BvhFrame& f : frames) {
      if (const auto local = LocalOffset(f, joint))
        for (int k = 0; k < 3; ++k) samples[k].push_back((*local)[k]);
    }
    if (samples[0].empty()) {
      rest.offset_mm[j] = DefaultOffset(joint);
      continue;
    }
    for (int k = 0; k < 3; ++k) rest.offset_mm[j][k] = Median(samples[k]);
    for (size_t i = 0; i < samples[0].size(); ++i) {
      const Vec3d d(samples[0][i] - rest.offset_mm[j].x, samples[1][i] - rest.offset_mm[j].y,
                    samples[2][i] - rest.offset_mm[j].z);
      rest.spread_mm[j] = std::max(rest.spread_mm[j], glm::length(d));
    }
  }
  return rest;
}

std::string BvhText(std::span<const BvhFrame> frames, const BvhWriteOptions& options) {
  options.Check();
  IRMOCAP_THROW_CHECK(!frames.empty()) << "a BVH file needs at least one frame";
  const BvhRestPose rest = BvhRestOffsets(frames);
  std::array<bool, kNumJoints> positioned{};
  for (size_t j = 0; j < kNumJoints; ++j)
    positioned[j] = !ParentOf(static_cast<Joint>(j)) || rest.spread_mm[j] > options.rigid_tolerance_mm;
  std::ostringstream out;
  out << std::setprecision(9);
  out << "HIERARCHY\n";
  std::vector<Joint> order;
  WriteJoint(out, Joint::kHumanoidRoot, 0, rest.offset_mm, positioned, options.unit_mm, order);
  out << "MOTION\nFrames: " << frames.size() << "\nFrame Time: " << 1.0 / options.rate_hz << "\n";
  const Mat3d bvh_from_world = BvhFromWorld();
  // What is held when a frame does not know: the root position and each joint's local rotation.
  Vec3d root_position(0.0);
  bool root_seen = false;
  std::array<Mat3d, kNumJoints> local;
  local.fill(Mat3d(1.0));
  std::array<Vec3d, kNumJoints> position = rest.offset_mm;  // positioned joints: in the parent's frame
  for (const BvhFrame& f : frames) {
    if (const auto p = f.skeleton.Get(Joint::kHumanoidRoot)) {
      root_position = bvh_from_world * *p;
      root_seen = true;
    }
    for (Joint joint : order) {
      const auto j = static_cast<size_t>(joint);
      if (const auto l = f.rotations.Local(joint)) local[j] = ParentOf(joint) ? *l : bvh_from_world * *l;
      if (positioned[j] && ParentOf(joint))
        if (const auto offset = LocalOffset(f, joint)) position[j] = *offset;
    }
    position[static_cast<size_t>(Joint::kHumanoidRoot)] = root_seen ? root_position : Vec3d(0.0);
    bool first = true;
    for (Joint joint : order) {
      const auto j = static_cast<size_t>(joint);
      if (positioned[j]) {
        const Vec3d p = position[j] / options.unit_mm;
        out << (first ? "" : " ") << p.x << " " << p.y << " " << p.z;
        first = false;
      }
      const Vec3d e = EulerZxyDeg(local[j]);
      out << (first ? "" : " ") << e.x << " " << e.y << " " << e.z;
      first = false;
    }
    out << "\n";
  }
  return out.str();
}

void WriteBvh(const std::filesystem::path& path, std::span<const BvhFrame> frames, const BvhWriteOptions& options) {
  RefuseOverwrite(path, options.overwrite);
  WriteFileAtomically(path, BvhText(frames, options));
}

}  // namespace irmocap
