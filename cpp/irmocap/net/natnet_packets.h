#pragma once
// NatNet 4.1 packets (OptiTrack's streaming protocol), written from the documented layout and
// the packet parsers of OptiTrack's own Python sample client (natnetsdk) and the `natnet` PyPI
// client. Little-endian, packed; every packet is a 4-byte header {uint16 message id, uint16
// payload bytes} and its payload. Version 4.1 means: a byte count after every count of a frame
// section and of every data description, no quaternion in rigid body descriptions (4.2), and a
// precision timestamp in the frame suffix.
//
// Conventions of what is sent (irmocap works in mm with Z up):
//  - positions in metres; the world axes follow `UpAxis`: kY (NatNet's default, what OptiTrack
//    clients assume) sends (x, z, -y) of irmocap's Z-up world, i.e. the world turned by -90 deg
//    about X; kZ sends irmocap's axes unchanged. Rotations are quaternions (qx, qy, qz, qw).
//    A rigid body's local axes turn with the world (C q C^-1, C = that -90 deg turn): a body at
//    rest stays the identity and a turn about "up" stays a turn about up. Skeleton joint frames
//    are H-Anim (Y up in the actor) and only the world turns (C q): an upright actor facing +Z
//    has identity rotations, as in Motive. Rigid body and marker errors are in metres.
//  - rigid body ids are StreamRigidBody::id (1-based); the skeleton's id is the number of rigid
//    bodies + 1 (several actors: skeleton k of StreamDescription::SkeletonNames(), 0-based, has
//    id rigid bodies + 1 + k, each with its own description, marker set and bone offsets); its bones are the 20 H-Anim joints, bone id = joint index + 1, parent id = the
//    H-Anim parent's bone id (0 for humanoidroot). In frames a bone's id is
//    (skeleton id << 16) | bone id, as Motive sends it. With `skeleton_local` (Motive's default
//    "Skeleton Coordinates: Local") a bone's pose is relative to its parent bone: position
//    parent_from_world (p - p_parent) and rotation q_parent^-1 q_bone, in the parent bone's
//    local frame (H-Anim axes, untouched by UpAxis); the root bone is in world axes. Otherwise
//    every bone is a world pose. A bone is tracked when it and its parent are known.
//  - rigid body descriptions list the model's markers (StreamDescription::rigid_body_markers):
//    offsets from the body's position in its axes (turned like positions, C o), passive (active
//    label 0), with their names, so a client can draw the model and check its markers.
//  - marker sets: one per rigid body, one per skeleton, and "all"; a marker label
//    "<set>:<name>" belongs to that set (set = a rigid body or skeleton name), every label to
//    "all". Each set lists its markers in label order; a marker missing from the frame is sent at
//    (0, 0, 0), as Motive sends an occluded marker.
//  - labelled markers: every 3D marker of the frame. A labelled one has id
//    (owning rigid body id, 0 if none) << 16 | label index (1-based); an unlabelled one has
//    model id 0, marker id (number of labels + 1 + its rank among the unlabelled) and the
//    "unlabelled" flag (0x10). Every marker has the "point cloud solved" flag (0x02).
//  - timestamps: `timestamp` (double) = mid-exposure in seconds of the session clock;
//    CameraMidExposureTimestamp = timestamp_ns (ticks, the server info's clock frequency is
//    1e9); CameraDataReceived = processed_host_ns and Transmit = the send time, both on the host
//    steady clock; the precision timestamp is 0 (not available).
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "irmocap/net/stream_frame.h"

namespace irmocap::natnet {

enum MessageId : uint16_t {
  kConnect = 0,
  kServerInfo = 1,
  kRequest = 2,
  kResponse = 3,
  kRequestModelDef = 4,
  kModelDef = 5,
  kRequestFrameOfData = 6,
  kFrameOfData = 7,
  kMessageString = 8,
  kDisconnect = 9,
  kKeepAlive = 10,
  kUnrecognizedRequest = 100,
};

inline constexpr uint8_t kVersionMajor = 4;
inline constexpr uint8_t kVersionMinor = 1;
inline constexpr size_t kHeaderBytes = 4;
inline constexpr size_t kMaxPacketBytes = 65507;  // the largest UDP payload over IPv4

enum class UpAxis { kY, kZ };

struct EncodeOptions {
  UpAxis up_axis = UpAxis::kY;
  bool skeleton_local = true;
  double marker_size_mm = 14.0;  // sent as every marker's size (irmocap does not measure it)
};

struct ServerInfo {
  std::string application_name = "irmocap";
  std::array<uint8_t, 4> server_version{0, 0, 0, 0};
  uint16_t data_port = 1511;
  bool multicast = true;
  std::array<uint8_t, 4> multicast_group{239, 255, 42, 99};
};

// A request from a client: the header's id and the payload (as many bytes as the header says).
struct Request {
  uint16_t id = 0;
  std::span<const uint8_t> payload;
};
// nullopt when the datagram is shorter than its header, or than the payload its header declares.
std::optional<Request> ParseRequest(std::span<const uint8_t> datagram);
// The payload up to its first NUL (a command string, "Ping", ...).
std::string_view PayloadString(const Request& request);

// What the description implies and the frames need: marker set membership, bone hierarchy.
struct Layout {
  struct MarkerSet {
    std::string name;
    std::vector<int32_t> labels;  // 1-based label indices, in order
  };
  std::vector<MarkerSet> marker_sets;
  std::vector<int32_t> owner_of_label;  // [label index - 1] -> rigid body id (0: none)
  std::vector<int32_t> skeleton_ids;    // per skeleton of the description (empty: none)
  std::array<int32_t, kNumJoints> bone_parent{};  // parent bone id, 0 for the root
  static Layout FromDescription(const StreamDescription& description);
};

// Bone offsets of a skeleton description, metres, in the parent bone's frame.
using BoneOffsets = std::array<Vec3d, kNumJoints>;
// Offsets from a frame where the skeleton is known (zero where a joint or its parent is not).
BoneOffsets BoneOffsetsFromFrame(const StreamSkeleton& skeleton);

// Each writes one whole packet (header included) into *out, replacing its content.
void EncodeServerInfo(const ServerInfo& info, std::vector<uint8_t>* out);
// Rigid bodies list their markers (StreamDescription::rigid_body_markers), offsets in `up_axis`.
// `offsets`: per skeleton (in layout order; missing ones are zero).
void EncodeModelDefinitions(const StreamDescription& description, const Layout& layout,
                            const std::vector<BoneOffsets>& offsets, UpAxis up_axis, std::vector<uint8_t>* out);
// Returns the number of markers left out to fit the packet in one datagram (0 normally).
size_t EncodeFrame(const StreamFrame& frame, const Layout& layout, const EncodeOptions& options,
                   int64_t transmit_host_ns, std::vector<uint8_t>* out);
// A packet whose payload is `text` and a NUL (NAT_MESSAGESTRING, NAT_RESPONSE, refusals).
void EncodeString(uint16_t id, std::string_view text, std::vector<uint8_t>* out);
// NAT_RESPONSE with a 4-byte integer result (0 = success).
void EncodeResponseCode(int32_t code, std::vector<uint8_t>* out);

// The axis conversion of positions (mm -> m) and world rotations.
Vec3d ToNatNetPosition(const Vec3d& position_mm, UpAxis axis);
Quatd ToNatNetRotation(const Quatd& world_from_body, UpAxis axis);       // rigid bodies
Quatd ToNatNetJointRotation(const Quatd& world_from_joint, UpAxis axis);  // skeleton bones in world

}  // namespace irmocap::natnet
