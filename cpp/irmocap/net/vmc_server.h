#pragma once
// VMC (Virtual Motion Capture protocol, OSC over UDP) for avatar applications: per frame one OSC
// bundle to the avatar application (the "marionette"), built with oscpack into a fixed buffer:
//   /VMC/Ext/OK 1                       a model is loaded
//   /VMC/Ext/T <float s>                time: the mid-exposure timestamp, seconds since the first frame
//   /irmocap/frame <int64 frame> <int64 timestamp_ns>   our frame number and mid-exposure time
//   /VMC/Ext/Root/Pos "root" 0 0 0 0 0 0 1
//   /VMC/Ext/Bone/Pos <Unity bone> px py pz qx qy qz qw   per humanoid bone (local to its parent bone)
//   /VMC/Ext/Tra/Pos <model name> px py pz qx qy qz qw    per tracked rigid model (world)
// Units metres. Axes: Unity's (left-handed, Y up). World (x, y, z) -> Unity (x, z, y); a bone's
// local axes are H-Anim's (X to the actor's left) mirrored to Unity's (X to the right).
// Bones: Hips = humanoidroot (its pose in the world, relative to the root), Spine = vl15,
// Chest = vt10, UpperChest = vc7, Head = skullbase, Left/RightUpperArm = shoulder,
// LowerArm = elbow, Hand = wrist, UpperLeg = hip, LowerLeg = knee, Foot = ankle, Toes = metatarsal.
//
// Several actors (issue 20): a VMC receiver drives one avatar, so each actor has its own target:
// actor k (0-based, StreamDescription::SkeletonNames() order) goes to the target's host at port
// target.port + k, every frame, each bundle also saying `/irmocap/actor <name>` after
// /irmocap/frame. Every bundle carries every tracked rigid model (the actors' and the props) as
// /VMC/Ext/Tra/Pos. One actor (or none): one bundle to the target, as always.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "irmocap/net/stream_server.h"
#include "irmocap/net/udp_socket.h"

namespace irmocap {

struct VmcServerOptions {
  UdpEndpoint target{"127.0.0.1", 39539};  // the avatar application (VMC's default marionette port)
  std::string local_host = "127.0.0.1";    // the interface we send from
  size_t queue_frames = 4;
  void Check() const;  // throws std::invalid_argument
  // Where each actor's avatar is: target, then the next ports (at least the target).
  std::vector<UdpEndpoint> Targets(size_t num_skeletons) const;
};

// The Unity humanoid bone a joint drives, or nullptr (sacroiliac).
const char* VmcBoneName(Joint joint);

// One bone's pose as sent (metres, Unity axes, quaternion x y z w).
struct VmcPose {
  std::array<float, 3> position{};
  std::array<float, 4> rotation{0.0f, 0.0f, 0.0f, 1.0f};
};
// The bones of a frame as sent (in JoinName order, skipping unmapped joints); exposed for tests.
std::vector<std::pair<std::string, VmcPose>> VmcBonePoses(const StreamSkeleton& skeleton);
// A rigid model's world pose as sent.
VmcPose VmcTrackerPose(const StreamRigidBody& body);

class VmcServer : public StreamServer {
 public:
  VmcServer(StreamDescription description, VmcServerOptions options = {});
  ~VmcServer() override;
  std::string Name() const override { return "vmc"; }
  const VmcServerOptions& options() const { return options_; }

 protected:
  void Open() override;
  void Close() override;
  void Send(const StreamFrame& frame) override;

 private:
  VmcServerOptions options_;
  UdpSocket socket_;
  std::vector<sockaddr_in> targets_;  // per actor (one without a skeleton)
  std::vector<std::string> skeleton_names_;
  std::vector<char> buffer_;
  bool first_ = true;
  int64_t first_timestamp_ns_ = 0;
};

}  // namespace irmocap
