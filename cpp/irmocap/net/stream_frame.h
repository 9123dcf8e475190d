#pragma once
// What the streaming servers send, one per frame: a fixed-capacity snapshot of the frame's
// results, filled on the pipeline thread without allocating (after the first frames) and handed to
// the servers' own threads. Every message a server sends carries frame_number and the
// mid-exposure timestamp.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "irmocap/geometry/types.h"
#include "irmocap/skeleton/skeleton.h"

namespace irmocap {

using Quatd = glm::dquat;  // w, x, y, z; rotation world_from_local

struct StreamRigidBody {
  int32_t id = 0;          // 1-based, the order of StreamDescription::rigid_bodies
  bool tracked = false;
  Vec3d position_mm{0.0};  // world
  Quatd rotation{1.0, 0.0, 0.0, 0.0};
  double error_mm = 0.0;   // RMS of its markers' fit
};

struct StreamMarker {
  int32_t id = 0;  // 1-based index into StreamDescription::marker_labels, 0 = unlabelled
  Vec3d position_mm{0.0};
};

struct StreamFrame {
  uint64_t frame_number = 0;
  int64_t timestamp_ns = 0;      // mid-exposure (the first camera's), session clock
  int64_t processed_host_ns = 0; // steady clock when the pipeline finished the frame (latency)
  std::vector<StreamRigidBody> rigid_bodies;  // one per described rigid body, tracked or not
  std::vector<StreamMarker> markers;          // every 3D marker of the frame
  bool has_skeleton = false;
  std::array<Vec3d, kNumJoints> joint_mm{};
  std::array<Quatd, kNumJoints> joint_rotation{};  // world_from_joint
  std::array<bool, kNumJoints> joint_known{};
};

// A rigid body's marker as its model defines it, relative to the body's position (the centroid or
// the position marker) in the body's own axes.
struct StreamBodyMarker {
  std::string name;
  Vec3d offset_mm{0.0};
};

// What does not change from frame to frame: names (sent once, or on a client's request).
struct StreamDescription {
  std::vector<std::string> rigid_bodies;   // names; StreamRigidBody::id = index + 1
  std::vector<std::string> marker_labels;  // names of labelled markers (may be empty)
  std::string skeleton_name = "actor";     // empty: no skeleton in this session
  // Per rigid body (index as in rigid_bodies; shorter or empty = markers not described).
  std::vector<std::vector<StreamBodyMarker>> rigid_body_markers;
};

}  // namespace irmocap
