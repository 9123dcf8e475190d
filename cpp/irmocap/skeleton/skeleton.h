#pragma once
// The 20-joint skeleton (SYSTEM.md §4, thesis table 5.1) with H-Anim 1.1 names. Each joint has
// a global position (world, mm) and an "is set" status; the skeleton is complete when every
// joint is set.
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "irmocap/geometry/types.h"

namespace irmocap {

enum class Joint : uint8_t {
  kSkullbase, kVc7, kVt10, kVl15, kHumanoidRoot, kSacroiliac,
  kLShoulder, kRShoulder, kLElbow, kRElbow, kLWrist, kRWrist,
  kLHip, kRHip, kLKnee, kRKnee, kLAnkle, kRAnkle, kLMetatarsal, kRMetatarsal,
};
inline constexpr size_t kNumJoints = 20;

// H-Anim name ("skullbase", "l_wrist", ...); the thesis spells the first "Skulbase".
std::string_view JointName(Joint joint);
// Accepts the H-Anim names (case-insensitive) and the thesis' "Skulbase".
std::optional<Joint> JointFromName(std::string_view name);

class Skeleton {
 public:
  void Set(Joint joint, const Vec3d& position_mm) {
    positions_[Index(joint)] = position_mm;
    set_[Index(joint)] = true;
  }
  void Unset(Joint joint) { set_[Index(joint)] = false; }
  bool IsSet(Joint joint) const { return set_[Index(joint)]; }
  std::optional<Vec3d> Get(Joint joint) const {
    return set_[Index(joint)] ? std::optional<Vec3d>(positions_[Index(joint)]) : std::nullopt;
  }
  bool IsComplete() const;
  size_t NumSet() const;
  void Clear() { set_.fill(false); }

 private:
  static size_t Index(Joint joint) { return static_cast<size_t>(joint); }
  std::array<Vec3d, kNumJoints> positions_{};
  std::array<bool, kNumJoints> set_{};
};

}  // namespace irmocap
