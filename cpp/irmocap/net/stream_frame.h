#pragma once
// What the streaming servers send, one per frame: a fixed-capacity snapshot of the frame's
// results, filled on the pipeline thread without allocating (after the first frames) and handed to
// the servers' own threads. Every message a server sends carries frame_number and the
// mid-exposure timestamp.
//
// Several actors (issue 20): a frame carries one skeleton per name of
// StreamDescription::SkeletonNames(); the first is the frame's own fields (has_skeleton,
// joint_mm, ...: what a session of one actor always sent), the others are more_skeletons, so a
// stream of one actor is the same as before, field by field and byte by byte on the wire.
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

// One actor's skeleton in a frame.
struct StreamSkeleton {
  bool has_skeleton = false;  // fitted in this frame
  std::array<Vec3d, kNumJoints> joint_mm{};
  std::array<Quatd, kNumJoints> joint_rotation{};  // world_from_joint
  std::array<bool, kNumJoints> joint_known{};
};

// The first skeleton is the frame's own StreamSkeleton part; skeleton(i) reaches any of them.
struct StreamFrame : StreamSkeleton {
  uint64_t frame_number = 0;
  int64_t timestamp_ns = 0;      // mid-exposure (the first camera's), session clock
  int64_t processed_host_ns = 0; // steady clock when the pipeline finished the frame (latency)
  std::vector<StreamRigidBody> rigid_bodies;  // one per described rigid body, tracked or not
  std::vector<StreamMarker> markers;          // every 3D marker of the frame
  // Skeletons 2..N (StreamDescription::more_skeletons, same order); empty for one actor.
  std::vector<StreamSkeleton> more_skeletons;

  size_t NumSkeletons() const { return 1 + more_skeletons.size(); }
  const StreamSkeleton& skeleton(size_t i) const { return i == 0 ? *this : more_skeletons[i - 1]; }
  StreamSkeleton& skeleton(size_t i) { return i == 0 ? *this : more_skeletons[i - 1]; }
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
  // Several actors: the names of skeletons 2..N (skeleton_name is the first's, so not empty).
  std::vector<std::string> more_skeletons;

  // Every skeleton's name, the first (skeleton_name) first; empty: no skeleton.
  std::vector<std::string> SkeletonNames() const {
    std::vector<std::string> names;
    if (skeleton_name.empty()) return names;
    names.push_back(skeleton_name);
    names.insert(names.end(), more_skeletons.begin(), more_skeletons.end());
    return names;
  }
  size_t NumSkeletons() const { return skeleton_name.empty() ? 0 : 1 + more_skeletons.size(); }
};

}  // namespace irmocap
