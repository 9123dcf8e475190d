#pragma once
// SkeletonQueue (SYSTEM.md §5.10, thesis §5.6.5.2): past skeletons with their frame index.
// A joint of the current skeleton is dropped when it moved farther than
//   max_step(joint class) x age x factor
// from the same joint in the youngest queued skeleton where that joint was set (age = frames
// between the two). No comparable past joint: the joint is accepted. Depth <= 0 disables it.
#include <cstdint>
#include <span>
#include <vector>

#include "irmocap/skeleton/mocap_config.h"
#include "irmocap/skeleton/skeleton.h"

namespace irmocap {

// The max-step class of a joint: head (skullbase), body (spine, shoulders, hips), elbow,
// wrist, knee, ankle, foot (metatarsal).
double MaxStepOf(Joint joint, const MaxStep& max_step);

class SkeletonQueue {
 public:
  explicit SkeletonQueue(int depth);

  // Unsets the joints of `current` (frame `frame_index`) that jumped; returns how many. Joints
  // flagged in `exempt` (indexed by Joint; empty: none) are not checked.
  int Filter(Skeleton& current, uint64_t frame_index, const MaxStep& max_step, double factor,
             std::span<const bool> exempt = {}) const;
  // Remembers `skeleton` as frame `frame_index`; the oldest entry goes beyond `depth`.
  void Push(const Skeleton& skeleton, uint64_t frame_index);
  // The youngest queued position of `joint` and its frame; false when no queued skeleton has it.
  bool Youngest(Joint joint, Vec3d* position_mm, uint64_t* frame_index) const;
  void Clear() { size_ = 0; }
  size_t size() const { return size_; }
  int depth() const { return depth_; }

 private:
  struct Entry {
    Skeleton skeleton;
    uint64_t frame = 0;
  };
  const Entry& FromYoungest(size_t k) const;  // k = 0: the youngest

  int depth_;
  std::vector<Entry> ring_;  // allocated once
  size_t next_ = 0, size_ = 0;
};

}  // namespace irmocap
