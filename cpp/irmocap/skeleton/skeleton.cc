#include "irmocap/skeleton/skeleton.h"

#include <algorithm>
#include <cctype>
#include <string>

namespace irmocap {
namespace {

constexpr std::array<std::string_view, kNumJoints> kNames = {
    "skullbase", "vc7",      "vt10",     "vl15",    "humanoidroot", "sacroiliac", "l_shoulder",
    "r_shoulder", "l_elbow", "r_elbow",  "l_wrist", "r_wrist",      "l_hip",      "r_hip",
    "l_knee",    "r_knee",   "l_ankle",  "r_ankle", "l_metatarsal", "r_metatarsal"};

}  // namespace

std::string_view JointName(Joint joint) { return kNames[static_cast<size_t>(joint)]; }

std::optional<Joint> JointFromName(std::string_view name) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  if (lower == "skulbase") return Joint::kSkullbase;  // the thesis' spelling
  for (size_t i = 0; i < kNumJoints; ++i)
    if (kNames[i] == lower) return static_cast<Joint>(i);
  return std::nullopt;
}

bool Skeleton::IsComplete() const { return NumSet() == kNumJoints; }

size_t Skeleton::NumSet() const { return static_cast<size_t>(std::count(set_.begin(), set_.end(), true)); }

}  // namespace irmocap
