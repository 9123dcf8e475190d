#include "irmocap/net/vmc_server.h"

#include <oscpack/osc/OscOutboundPacketStream.h>

#include <algorithm>
#include <stdexcept>

#include "irmocap/skeleton/joint_rotations.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

constexpr size_t kBufferBytes = 8192;  // 20 bones + trackers: about 1.5 kB

// World (right-handed, Z up) -> Unity (left-handed, Y up): swap Y and Z.
const Mat3d kUnityFromWorld(Vec3d(1, 0, 0), Vec3d(0, 0, 1), Vec3d(0, 1, 0));
// Unity bone axes (X right) <-> H-Anim joint axes (X to the actor's left).
const Mat3d kMirrorX(Vec3d(-1, 0, 0), Vec3d(0, 1, 0), Vec3d(0, 0, 1));

// The bone a joint's pose is expressed in (Unity's humanoid hierarchy).
std::optional<Joint> BoneParent(Joint joint) {
  switch (joint) {
    case Joint::kHumanoidRoot: return std::nullopt;
    case Joint::kLHip: case Joint::kRHip: return Joint::kHumanoidRoot;  // H-Anim: sacroiliac, the same pelvis frame
    default: return ParentOf(joint);
  }
}

VmcPose Pose(const Vec3d& position_m, const Mat3d& rotation) {
  const Quatd q = glm::quat_cast(rotation);
  VmcPose pose;
  pose.position = {static_cast<float>(position_m.x), static_cast<float>(position_m.y), static_cast<float>(position_m.z)};
  pose.rotation = {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z), static_cast<float>(q.w)};
  return pose;
}

}  // namespace

const char* VmcBoneName(Joint joint) {
  switch (joint) {
    case Joint::kHumanoidRoot: return "Hips";
    case Joint::kVl15: return "Spine";
    case Joint::kVt10: return "Chest";
    case Joint::kVc7: return "UpperChest";
    case Joint::kSkullbase: return "Head";
    case Joint::kLShoulder: return "LeftUpperArm";
    case Joint::kRShoulder: return "RightUpperArm";
    case Joint::kLElbow: return "LeftLowerArm";
    case Joint::kRElbow: return "RightLowerArm";
    case Joint::kLWrist: return "LeftHand";
    case Joint::kRWrist: return "RightHand";
    case Joint::kLHip: return "LeftUpperLeg";
    case Joint::kRHip: return "RightUpperLeg";
    case Joint::kLKnee: return "LeftLowerLeg";
    case Joint::kRKnee: return "RightLowerLeg";
    case Joint::kLAnkle: return "LeftFoot";
    case Joint::kRAnkle: return "RightFoot";
    case Joint::kLMetatarsal: return "LeftToes";
    case Joint::kRMetatarsal: return "RightToes";
    case Joint::kSacroiliac: return nullptr;
  }
  return nullptr;
}

std::vector<std::pair<std::string, VmcPose>> VmcBonePoses(const StreamSkeleton& frame) {
  std::vector<std::pair<std::string, VmcPose>> bones;
  if (!frame.has_skeleton) return bones;
  for (size_t j = 0; j < kNumJoints; ++j) {
    const auto joint = static_cast<Joint>(j);
    const char* name = VmcBoneName(joint);
    if (!name || !frame.joint_known[j]) continue;
    const Mat3d world_from_joint = glm::mat3_cast(frame.joint_rotation[j]);
    const auto parent = BoneParent(joint);
    if (!parent) {  // Hips: relative to the root, which sits at the world origin
      bones.emplace_back(name, Pose(kUnityFromWorld * frame.joint_mm[j] / 1000.0,
                                    kUnityFromWorld * world_from_joint * kMirrorX));
      continue;
    }
    const auto p = static_cast<size_t>(*parent);
    if (!frame.joint_known[p]) continue;
    const Mat3d parent_from_world = glm::transpose(glm::mat3_cast(frame.joint_rotation[p]));
    const Vec3d local = parent_from_world * (frame.joint_mm[j] - frame.joint_mm[p]);
    bones.emplace_back(name, Pose(kMirrorX * local / 1000.0, kMirrorX * parent_from_world * world_from_joint * kMirrorX));
  }
  return bones;
}

VmcPose VmcTrackerPose(const StreamRigidBody& body) {
  return Pose(kUnityFromWorld * body.position_mm / 1000.0,
              kUnityFromWorld * glm::mat3_cast(body.rotation) * kUnityFromWorld);
}

std::vector<UdpEndpoint> VmcServerOptions::Targets(size_t num_skeletons) const {
  std::vector<UdpEndpoint> targets;
  for (size_t k = 0; k < std::max<size_t>(num_skeletons, 1); ++k)
    targets.push_back(UdpEndpoint{target.host, static_cast<uint16_t>(target.port + k)});
  return targets;
}

void VmcServerOptions::Check() const {
  IRMOCAP_THROW_CHECK(target.port > 0) << "VMC: the target port must be > 0";
  ToSockaddr(target.host, target.port);
  ToSockaddr(local_host, 0);
}

VmcServer::VmcServer(StreamDescription description, VmcServerOptions options)
    : StreamServer(std::move(description), options.queue_frames), options_(std::move(options)), buffer_(kBufferBytes) {
  options_.Check();
  skeleton_names_ = this->description().SkeletonNames();
  const size_t num_skeletons = skeleton_names_.size();
  IRMOCAP_THROW_CHECK(options_.target.port + std::max<size_t>(num_skeletons, 1) - 1 <= 65535)
      << "VMC: " << num_skeletons << " actors need the ports " << options_.target.port << " to "
      << options_.target.port + num_skeletons - 1 << " (one avatar application each): give a lower port";
}

VmcServer::~VmcServer() { Stop(); }

void VmcServer::Open() {
  socket_.Bind(UdpEndpoint{options_.local_host, 0});
  targets_.clear();
  for (const UdpEndpoint& t : options_.Targets(description().NumSkeletons())) targets_.push_back(ToSockaddr(t.host, t.port));
  first_ = true;
}

void VmcServer::Close() { socket_.Close(); }

void VmcServer::Send(const StreamFrame& frame) {
  if (first_) {
    first_timestamp_ns_ = frame.timestamp_ns;
    first_ = false;
  }
  // One bundle per avatar: skeleton k (or none) to targets_[k].
  const std::vector<std::string>& skeletons = skeleton_names_;
  for (size_t k = 0; k < targets_.size(); ++k) {
    const StreamSkeleton* skeleton = k < frame.NumSkeletons() ? &frame.skeleton(k) : nullptr;
    osc::OutboundPacketStream p(buffer_.data(), buffer_.size());
    p << osc::BeginBundleImmediate;
    p << osc::BeginMessage("/VMC/Ext/OK") << 1 << osc::EndMessage;
    p << osc::BeginMessage("/VMC/Ext/T")
      << static_cast<float>(static_cast<double>(frame.timestamp_ns - first_timestamp_ns_) * 1e-9) << osc::EndMessage;
    p << osc::BeginMessage("/irmocap/frame") << static_cast<osc::int64>(frame.frame_number)
      << static_cast<osc::int64>(frame.timestamp_ns) << osc::EndMessage;
    // Which actor this avatar is (several actors only: one actor's bundle is as it always was).
    if (skeletons.size() > 1) p << osc::BeginMessage("/irmocap/actor") << skeletons[k].c_str() << osc::EndMessage;
    p << osc::BeginMessage("/VMC/Ext/Root/Pos") << "root" << 0.0f << 0.0f << 0.0f << 0.0f << 0.0f << 0.0f << 1.0f
      << osc::EndMessage;
    if (skeleton != nullptr) {
      for (const auto& [name, pose] : VmcBonePoses(*skeleton)) {
        p << osc::BeginMessage("/VMC/Ext/Bone/Pos") << name.c_str() << pose.position[0] << pose.position[1]
          << pose.position[2] << pose.rotation[0] << pose.rotation[1] << pose.rotation[2] << pose.rotation[3]
          << osc::EndMessage;
      }
    }
    const auto& names = description().rigid_bodies;
    for (const StreamRigidBody& body : frame.rigid_bodies) {
      if (!body.tracked || body.id < 1 || static_cast<size_t>(body.id) > names.size()) continue;
      const VmcPose pose = VmcTrackerPose(body);
      p << osc::BeginMessage("/VMC/Ext/Tra/Pos") << names[static_cast<size_t>(body.id - 1)].c_str() << pose.position[0]
        << pose.position[1] << pose.position[2] << pose.rotation[0] << pose.rotation[1] << pose.rotation[2]
        << pose.rotation[3] << osc::EndMessage;
    }
    p << osc::EndBundle;
    if (!socket_.SendTo(targets_[k], std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(p.Data()), p.Size())))
      CountSendError();  // the receiver is gone or its buffer is full: this frame is lost, the next one goes
  }
}

}  // namespace irmocap
