#include "irmocap/skeleton/skeleton_queue.h"

namespace irmocap {

double MaxStepOf(Joint joint, const MaxStep& s) {
  switch (joint) {
    case Joint::kSkullbase: return s.head_mm;
    case Joint::kLElbow: case Joint::kRElbow: return s.elbow_mm;
    case Joint::kLWrist: case Joint::kRWrist: return s.wrist_mm;
    case Joint::kLKnee: case Joint::kRKnee: return s.knee_mm;
    case Joint::kLAnkle: case Joint::kRAnkle: return s.ankle_mm;
    case Joint::kLMetatarsal: case Joint::kRMetatarsal: return s.foot_mm;
    default: return s.body_mm;  // vertebrae, humanoidroot, sacroiliac, shoulders, hips
  }
}

SkeletonQueue::SkeletonQueue(int depth) : depth_(depth), ring_(depth > 0 ? static_cast<size_t>(depth) : 0) {}

const SkeletonQueue::Entry& SkeletonQueue::FromYoungest(size_t k) const {
  return ring_[(next_ + ring_.size() - 1 - k) % ring_.size()];
}

int SkeletonQueue::Filter(Skeleton& current, uint64_t frame_index, const MaxStep& max_step, double factor,
                          std::span<const bool> exempt) const {
  if (depth_ <= 0) return 0;
  int dropped = 0;
  for (size_t j = 0; j < kNumJoints; ++j) {
    if (j < exempt.size() && exempt[j]) continue;
    const auto joint = static_cast<Joint>(j);
    const auto position = current.Get(joint);
    if (!position) continue;
    for (size_t k = 0; k < size_; ++k) {
      const Entry& past = FromYoungest(k);
      const auto before = past.skeleton.Get(joint);
      if (!before) continue;  // look further back for this joint
      const double age = frame_index > past.frame ? static_cast<double>(frame_index - past.frame) : 1.0;
      if (glm::length(*position - *before) > MaxStepOf(joint, max_step) * age * factor) {
        current.Unset(joint);
        ++dropped;
      }
      break;  // only the youngest comparable skeleton counts
    }
  }
  return dropped;
}

bool SkeletonQueue::Youngest(Joint joint, Vec3d* position_mm, uint64_t* frame_index) const {
  for (size_t k = 0; k < size_; ++k) {
    const Entry& past = FromYoungest(k);
    if (const auto before = past.skeleton.Get(joint)) {
      *position_mm = *before;
      *frame_index = past.frame;
      return true;
    }
  }
  return false;
}

void SkeletonQueue::Push(const Skeleton& skeleton, uint64_t frame_index) {
  if (depth_ <= 0) return;
  ring_[next_] = Entry{skeleton, frame_index};
  next_ = (next_ + 1) % ring_.size();
  if (size_ < ring_.size()) ++size_;
}

}  // namespace irmocap
