#include "irmocap/skeleton/fitting_steps.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "irmocap/geometry/sphere_shell.h"
#include "irmocap/geometry/two_bone_ik.h"
#include "irmocap/util/check.h"

namespace irmocap::fitting {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

Mat3d RotationAbout(int axis, double angle_rad) {
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  Mat3d r(1.0);  // glm: r[column][row]
  const int a = (axis + 1) % 3, b = (axis + 2) % 3;
  r[a][a] = c;
  r[b][b] = c;
  r[a][b] = s;   // column a, row b
  r[b][a] = -s;  // column b, row a
  return r;
}

// Marker index by name (when given) or the two extreme markers in local Y.
std::array<int, 2> LeftRightMarkers(const RigidModel& model, const std::string& left_name,
                                    const std::string& right_name, bool largest_y, const char* what) {
  const size_t n = model.markers_mm.size();
  std::array<int, 2> result{-1, -1};
  const std::string* names[2] = {&left_name, &right_name};
  for (int side = 0; side < 2; ++side) {
    if (names[side]->empty()) continue;
    result[static_cast<size_t>(side)] = model.MarkerIndex(*names[side]);
    IRMOCAP_THROW_CHECK(result[static_cast<size_t>(side)] >= 0)
        << "the .mocap names marker '" << *names[side] << "' as a " << what << " but model '" << model.name
        << "' has no marker of that name";
  }
  if (result[0] >= 0 && result[1] >= 0) return result;
  IRMOCAP_THROW_CHECK(n >= 2) << "model '" << model.name << "' has too few markers to give two " << what << "s";
  // The thesis' rule: the two markers with the largest (shoulders) or smallest (hips) local Y.
  std::vector<int> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const double ya = model.markers_mm[static_cast<size_t>(a)].y, yb = model.markers_mm[static_cast<size_t>(b)].y;
    return largest_y ? ya > yb : ya < yb;
  });
  std::vector<int> pick;
  for (int i : order) {
    if (i == result[0] || i == result[1]) continue;
    pick.push_back(i);
    if (pick.size() == 2) break;
  }
  if (result[0] < 0 && result[1] < 0) {
    const bool first_is_left = model.markers_mm[static_cast<size_t>(pick[0])].x >= model.markers_mm[static_cast<size_t>(pick[1])].x;
    result = first_is_left ? std::array<int, 2>{pick[0], pick[1]} : std::array<int, 2>{pick[1], pick[0]};
  } else if (result[0] < 0) {
    result[0] = pick[0];
  } else {
    result[1] = pick[0];
  }
  return result;
}

// The free points in the shell around a parent point, per depth, scanned once per parent (issue
// 20, item 5): a point reached as the child of several chains (an ankle candidate under every knee
// candidate) has its own children's shell scanned once, not once per chain. In free_points' order,
// as the scan gives them.
struct ShellCache {
  std::array<std::vector<int32_t>, kMaxChainJoints> first;  // per depth, per point: into `found`, or -1
  std::array<std::vector<int32_t>, kMaxChainJoints> count;
  std::vector<int32_t> found;
  // Per depth: the free points a joint at that depth can reach at all (within the segments'
  // outer radii, summed from the fixed joint or from a limb model's joint above it), in order.
  std::array<std::vector<int32_t>, kMaxChainJoints> within_reach;
  // Their positions, in the same order: a shell's scan reads them in sequence, not scattered
  // through the cloud.
  std::array<std::vector<Vec3d>, kMaxChainJoints> within_reach_mm;
  void Reset(size_t num_points) {
    for (auto& f : first) f.assign(num_points, -1);
    for (auto& c : count) c.resize(num_points);
    found.clear();
    // Each depth below the first lists at most every point for every parent: reserved (up to a
    // bound) so that a frame with fuller shells does not allocate.
    found.reserve(std::min<size_t>((kMaxChainJoints - 1) * num_points * num_points, size_t{1} << 20));
  }
};

void Extend(const Vec3d& parent, int32_t parent_point, std::span<const double> segment_mm,
            std::span<const double> tolerance_mm, std::span<const Vec3d> points, std::span<const int32_t> free_points,
            std::span<const ExpectedJoint> expected, Chain& chain, size_t depth, std::vector<Chain>* chains,
            size_t max_chains, bool* truncated, ShellCache* cache);

// Extend, and where no chain goes on from a joint a limb model gave (a limb cluster's knee with
// the toe marker hidden or out of its shell), the chain up to that joint: the model's joints do
// not hang on the markers after them.
void ExtendOrEnd(const Vec3d& parent, int32_t parent_point, std::span<const double> segment_mm,
                 std::span<const double> tolerance_mm, std::span<const Vec3d> points,
                 std::span<const int32_t> free_points, std::span<const ExpectedJoint> expected, Chain& chain,
                 size_t depth, std::vector<Chain>* chains, size_t max_chains, bool* truncated, ShellCache* cache) {
  const size_t before = chains->size();
  Extend(parent, parent_point, segment_mm, tolerance_mm, points, free_points, expected, chain, depth, chains, max_chains,
         truncated, cache);
  if (chains->size() > before || *truncated || depth == 0 || chain.points[depth - 1] != kFromModel) return;
  if (chains->size() >= max_chains) {
    *truncated = true;
    return;
  }
  chains->push_back(chain);
  for (size_t j = depth; j < kMaxChainJoints; ++j) chains->back().points[j] = -1;
}

void Extend(const Vec3d& parent, int32_t parent_point, std::span<const double> segment_mm,
            std::span<const double> tolerance_mm, std::span<const Vec3d> points, std::span<const int32_t> free_points,
            std::span<const ExpectedJoint> expected, Chain& chain, size_t depth, std::vector<Chain>* chains,
            size_t max_chains, bool* truncated, ShellCache* cache) {
  if (depth == segment_mm.size()) {
    if (chains->size() >= max_chains) {
      *truncated = true;
      return;
    }
    chains->push_back(chain);
    return;
  }
  // A limb model gives the joint: no search at this depth.
  if (depth < expected.size() && expected[depth].from_model_mm) {
    chain.points[depth] = kFromModel;
    chain.stand_in_mm[depth] = *expected[depth].from_model_mm;
    ExtendOrEnd(chain.stand_in_mm[depth], -1, segment_mm, tolerance_mm, points, free_points, expected, chain, depth + 1,
                chains, max_chains, truncated, cache);
    chain.points[depth] = -1;
    return;
  }
  const SphereShell shell(parent, std::max(0.0, segment_mm[depth] - tolerance_mm[depth]),
                          segment_mm[depth] + tolerance_mm[depth]);
  auto visit = [&](int32_t p) {
    // No rings: a point appears once in a chain.
    if (std::find(chain.points.begin(), chain.points.begin() + static_cast<std::ptrdiff_t>(depth), p) !=
        chain.points.begin() + static_cast<std::ptrdiff_t>(depth))
      return;
    chain.points[depth] = p;  // forks: the parents stay, the child varies
    Extend(points[static_cast<size_t>(p)], p, segment_mm, tolerance_mm, points, free_points, expected, chain, depth + 1,
           chains, max_chains, truncated, cache);
  };
  const std::span<const int32_t> candidates = cache->within_reach[depth];
  // The candidates in the shell, appended to cache->found: without a branch per candidate
  // (whether a point is in the shell is a coin toss to the predictor), each is written, and kept
  // by moving on past it. Returns the first index of the run.
  auto collect = [&]() {
    const std::vector<Vec3d>& positions = cache->within_reach_mm[depth];
    const size_t begin = cache->found.size();
    cache->found.resize(begin + candidates.size());
    size_t end = begin;
    for (size_t i = 0; i < candidates.size(); ++i) {
      cache->found[end] = candidates[i];
      end += shell.Contains(positions[i]) ? 1 : 0;
    }
    cache->found.resize(end);
    return begin;
  };
  size_t first = 0, last = 0;
  if (parent_point < 0) {  // a stand-in's or a model's joint (or the fixed one): not cached
    first = collect();
    last = cache->found.size();
  } else {
    const auto parent_index = static_cast<size_t>(parent_point);
    if (cache->first[depth][parent_index] < 0) {
      const size_t begin = collect();
      cache->first[depth][parent_index] = static_cast<int32_t>(begin);
      cache->count[depth][parent_index] = static_cast<int32_t>(cache->found.size() - begin);
    }
    first = static_cast<size_t>(cache->first[depth][parent_index]);
    last = first + static_cast<size_t>(cache->count[depth][parent_index]);
  }
  // By index: the recursion appends to cache->found.
  for (size_t k = first; k < last; ++k) {
    visit(cache->found[k]);
    if (*truncated) return;
  }
  // The hidden marker's stand-in: where the history puts it relative to this chain's parent.
  if (depth < expected.size() && expected[depth].valid && expected[depth].stand_in) {
    const Vec3d stand_in = parent + expected[depth].offset_from_parent_mm;
    if (shell.Contains(stand_in)) {
      chain.points[depth] = kStandIn;
      chain.stand_in_mm[depth] = stand_in;
      Extend(stand_in, -1, segment_mm, tolerance_mm, points, free_points, expected, chain, depth + 1, chains, max_chains,
             truncated, cache);
      if (*truncated) return;
    }
  }
  chain.points[depth] = -1;
}

}  // namespace

Mat3d RotationFromEulerXyzDeg(const Vec3d& euler_deg) {
  return RotationAbout(2, euler_deg.z * kDegToRad) * RotationAbout(1, euler_deg.y * kDegToRad) *
         RotationAbout(0, euler_deg.x * kDegToRad);
}

Vec3d EulerXyzDegFromRotation(const Mat3d& r) {
  // glm is column-major: r[c][row]. For R = Rz Ry Rx: R(2,0) = -sin y, R(2,1) = cos y sin x,
  // R(2,2) = cos y cos x, R(1,0) = sin z cos y, R(0,0) = cos z cos y.
  const double sin_y = std::clamp(-r[0][2], -1.0, 1.0);
  const double y = std::asin(sin_y);
  double x = 0.0, z = 0.0;
  if (std::abs(sin_y) < 1.0 - 1e-12) {
    x = std::atan2(r[1][2], r[2][2]);
    z = std::atan2(r[0][1], r[0][0]);
  } else {  // gimbal lock: x and z turn about the same axis; all in z
    z = std::atan2(-r[1][0], r[1][1]);
  }
  return Vec3d(x, y, z) / kDegToRad;
}

HeadPose HeadFromModel(const ModelMatch& head, const MocapConfig& config) {
  HeadPose pose;
  pose.skullbase_mm = head.position_mm + head.world_from_model.rotation * config.head_offset_mm;
  pose.world_from_head = head.world_from_model.rotation * RotationFromEulerXyzDeg(config.head_rotation_deg);
  return pose;
}

std::array<int, 2> ShoulderMarkers(const RigidModel& chest, const MocapConfig& config) {
  return LeftRightMarkers(chest, config.left_shoulder_marker, config.right_shoulder_marker, true, "shoulder");
}

std::array<int, 2> HipMarkers(const RigidModel& pelvis, const MocapConfig& config) {
  return LeftRightMarkers(pelvis, config.left_hip_marker, config.right_hip_marker, false, "hip");
}

Spine Vertebrae(const Vec3d& left_shoulder, const Vec3d& right_shoulder, const Rigid3& world_from_chest,
                const Rigid3& world_from_pelvis, const MocapConfig& config) {
  Spine spine;
  spine.root_mm = world_from_pelvis * config.root_offset_mm;
  spine.vc7_mm = 0.5 * (left_shoulder + right_shoulder);
  const Vec3d chest_z = world_from_chest.rotation[2];  // glm column 2 = local Z in world
  const Vec3d pelvis_z = world_from_pelvis.rotation[2];
  const Vec3d down = spine.root_mm - spine.vc7_mm;
  spine.vt10_mm = spine.vc7_mm + config.vt10_fraction * down + config.spine_curve_mm * chest_z;
  spine.vl15_mm = spine.vc7_mm + config.vl15_fraction * down + config.spine_curve_mm * pelvis_z;
  return spine;
}

void FreeMarkers(std::span<const Vec3d> points, std::span<const ModelMatch> models, double radius_mm,
                 std::vector<int32_t>* free_points) {
  free_points->clear();
  const double r2 = radius_mm * radius_mm;
  // The points the models use, flagged; every posed model's markers (a predicted model still
  // claims its markers) in one array per coordinate, so that a point's test against all of
  // them takes two markers per instruction and no branch.
  thread_local std::vector<uint8_t> used;
  thread_local std::vector<double> xs, ys, zs;
  used.assign(points.size(), 0);
  xs.clear();
  ys.clear();
  zs.clear();
  for (const ModelMatch& model : models) {
    if (!model.HasPose()) continue;
    for (size_t m = 0; m < model.marker_in_world.size(); ++m) {
      const int32_t p = model.point_of_marker[m];
      if (p >= 0 && static_cast<size_t>(p) < points.size()) used[static_cast<size_t>(p)] = 1;
      xs.push_back(model.marker_in_world[m].x);
      ys.push_back(model.marker_in_world[m].y);
      zs.push_back(model.marker_in_world[m].z);
    }
  }
  for (size_t p = 0; p < points.size(); ++p) {
    if (used[p]) continue;
    const Vec3d& q = points[p];
    int64_t claimed = 0;
    for (size_t k = 0; k < xs.size(); ++k) {
      const double dx = q.x - xs[k], dy = q.y - ys[k], dz = q.z - zs[k];
      claimed |= dx * dx + dy * dy + dz * dz <= r2 ? 1 : 0;  // glm::dot's sum, in its order
    }
    if (claimed == 0) free_points->push_back(static_cast<int32_t>(p));
  }
}

bool FindChains(const Vec3d& fixed_joint, std::span<const double> segment_mm, double tolerance_mm,
                std::span<const Vec3d> points, std::span<const int32_t> free_points, std::vector<Chain>* chains,
                const ChainSearch& search) {
  std::array<double, kMaxChainJoints> tolerances;
  tolerances.fill(tolerance_mm);
  return FindChains(fixed_joint, segment_mm,
                    std::span<const double>(tolerances.data(), std::min(segment_mm.size(), kMaxChainJoints)), points,
                    free_points, chains, search);
}

bool FindChains(const Vec3d& fixed_joint, std::span<const double> segment_mm, std::span<const double> tolerance_mm,
                std::span<const Vec3d> points, std::span<const int32_t> free_points, std::vector<Chain>* chains,
                const ChainSearch& search, std::span<const ExpectedJoint> expected) {
  IRMOCAP_THROW_CHECK(!segment_mm.empty() && segment_mm.size() <= kMaxChainJoints &&
                      tolerance_mm.size() == segment_mm.size())
      << "FindChains: a limb chain has 1 to " << kMaxChainJoints << " segments, one tolerance each";
  chains->clear();
  Chain chain;
  bool truncated = false;
  thread_local ShellCache cache;  // reused: no allocation once warm
  cache.Reset(points.size());
  // A joint lies within its segment's outer radius of its parent, so within the sum of the outer
  // radii from the fixed joint (triangle inequality; a limb model's joint restarts the sum from
  // its distance): no other free point can be in a shell at that depth.
  double reach_mm = 0.0;
  for (size_t depth = 0; depth < segment_mm.size(); ++depth) {
    if (depth < expected.size() && expected[depth].from_model_mm) {
      reach_mm = glm::length(*expected[depth].from_model_mm - fixed_joint);
    } else {
      reach_mm += segment_mm[depth] + tolerance_mm[depth];
    }
    const double r = reach_mm * (1.0 + 1e-9) + 1e-6;
    std::vector<int32_t>& within = cache.within_reach[depth];
    std::vector<Vec3d>& within_mm = cache.within_reach_mm[depth];
    // Without a branch per point: each written, and kept by moving on past it.
    within.resize(free_points.size());
    within_mm.resize(free_points.size());
    const double r2 = r * r;
    size_t kept = 0;
    for (int32_t p : free_points) {
      const Vec3d& q = points[static_cast<size_t>(p)];
      const Vec3d d = q - fixed_joint;
      within[kept] = p;
      within_mm[kept] = q;
      kept += glm::dot(d, d) <= r2 ? 1 : 0;
    }
    within.resize(kept);
    within_mm.resize(kept);
  }
  Extend(fixed_joint, -1, segment_mm, tolerance_mm, points, free_points, expected, chain, 0, chains, search.max_chains,
         &truncated, &cache);
  return !truncated;
}

namespace {
constexpr double kMaxFootShankCos = -0.7071067811865476;  // cos(135 deg)
}  // namespace

void ReduceLegs(const Vec3d& hip, const Rigid3& world_from_pelvis, std::span<const Vec3d> points,
                std::vector<Chain>* legs, double toe_behind_fraction) {
  const Rigid3 pelvis_from_world = world_from_pelvis.Inverse();
  const Vec3d hip_local = pelvis_from_world * hip;
  // A point is the joint of many chains: each point in the pelvis frame once, when first asked.
  thread_local std::vector<Vec3d> point_local;
  thread_local std::vector<uint8_t> point_local_known;
  point_local.resize(points.size());
  point_local_known.assign(points.size(), 0);
  auto local = [&](const Chain& leg, size_t j) {
    const int32_t p = leg.points[j];
    if (p < 0) return pelvis_from_world * leg.stand_in_mm[j];
    const auto i = static_cast<size_t>(p);
    if (!point_local_known[i]) {
      point_local[i] = pelvis_from_world * points[i];
      point_local_known[i] = 1;
    }
    return point_local[i];
  };
  // Which joint of the leg fails a rule, or -1: the knee (0), the ankle (1) or the toe (2).
  auto failing_joint = [&](const Chain& leg) -> int {
    // A joint a limb model gives is not judged (a thigh or shank cluster knows where its joint is:
    // a runner's ankle rises above the knee in the swing), nor what a chain that ended after one
    // lacks (FindChains).
    const Vec3d knee = local(leg, 0);
    if (!leg.IsFromModel(0) && knee.y > hip_local.y) return 0;  // the knee above the hip
    if (leg.points[1] == -1) return -1;
    const Vec3d ankle = local(leg, 1);
    if (!leg.IsFromModel(1) && ankle.y > knee.y) return 1;  // the ankle above the knee: no foot tests
    if (leg.points[2] == -1) return -1;
    const Vec3d toe = local(leg, 2);
    const bool toe_fails = [&] {
      // The toe may lie up to `toe_behind_fraction` of the foot (a quarter, or what a range of
      // motion showed) behind the ankle along the pelvis' forward axis: the foot points down at
      // push-off, and in a turn the pelvis leads the swing foot (a child's turn: 1-14 mm behind for
      // 10 frames per step, where the whole leg was dropped). A heel
      // marker is no candidate here: at ~60 mm from the ankle it lies outside the foot's shell.
      // (A toe above the ankle in z is in front whatever the length: the square root only when not.)
      const bool toe_not_in_front =
          toe.z <= ankle.z && toe.z <= ankle.z - toe_behind_fraction * glm::length(toe - ankle);
      // Beyond the thesis: the foot cannot fold back onto the shank. The angle between knee->ankle
      // and ankle->toe is ~90 deg standing, towards 0 on tiptoe (plantar flexion) and at most
      // ~120 deg at full dorsiflexion (30 deg past neutral). A shank marker (Plug-in-Gait's TIB,
      // 150-165 deg on every trial we have) lies beyond the limit even when its distance from the
      // ankle matches the foot's.
      if (toe_not_in_front) return true;
      const Vec3d shank = ankle - knee, foot = toe - ankle;
      // An angle of at most 90 deg (the dot product not negative) is no fold: no square roots.
      const double along = glm::dot(shank, foot);
      if (along >= 0.0) return false;
      const double lengths = glm::length(shank) * glm::length(foot);
      return lengths > 0.0 && along < kMaxFootShankCos * lengths;
    }();
    return toe_fails ? 2 : -1;
  };
  // A chain with a failing joint goes, unless a limb model gave the joint before it: then it ends
  // there (the model's joints stand on their own).
  size_t kept = 0;
  for (size_t i = 0; i < legs->size(); ++i) {
    Chain& leg = (*legs)[i];
    const int j = failing_joint(leg);
    if (j == 0 || (j > 0 && !leg.IsFromModel(static_cast<size_t>(j - 1)))) continue;
    if (j > 0) std::fill(leg.points.begin() + j, leg.points.end(), -1);
    if (kept != i) (*legs)[kept] = leg;
    ++kept;
  }
  legs->resize(kept);
}

double DistanceFromSpineLine(const Spine& spine, const Vec3d& p) {
  const Vec3d axis = spine.root_mm - spine.vc7_mm;
  const double length = glm::length(axis);
  if (length < 1e-9) return glm::length(p - spine.root_mm);
  return glm::length(glm::cross(p - spine.vc7_mm, axis)) / length;
}

int ChooseArm(const Spine& spine, std::span<const Vec3d> points, std::span<const Chain> arms) {
  int best = -1;
  double best_distance = -1.0;
  for (size_t i = 0; i < arms.size(); ++i) {
    const double d = DistanceFromSpineLine(spine, arms[i].Position(points, 0)) +
                     DistanceFromSpineLine(spine, arms[i].Position(points, 1));
    if (d > best_distance) {
      best_distance = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

double ChainMisfit(const Vec3d& fixed_joint_mm, std::span<const double> segment_mm, std::span<const double> tolerance_mm,
                   std::span<const Vec3d> points, const Chain& chain) {
  double sum = 0.0;
  for (size_t j = 0; j < segment_mm.size() && j < kMaxChainJoints; ++j) {
    if (chain.points[j] == -1) break;
    const Vec3d& parent = j == 0 ? fixed_joint_mm : chain.Position(points, j - 1);
    const double off = (glm::length(chain.Position(points, j) - parent) - segment_mm[j]) / std::max(tolerance_mm[j], 1e-9);
    sum += off * off;
  }
  return sum;
}

double LegMisfit(const Vec3d& hip, std::span<const double, 3> segment_mm, std::span<const double, 3> tolerance_mm,
                 std::span<const Vec3d> points, const Chain& leg) {
  return ChainMisfit(hip, segment_mm, tolerance_mm, points, leg);
}

int ChooseLeg(const Spine& spine, const Vec3d& hip, std::span<const double, 3> segment_mm,
              std::span<const double, 3> tolerance_mm, std::span<const Vec3d> points, std::span<const Chain> legs) {
  constexpr double kSameFit = 0.25 * 0.25;  // squared, in tolerances
  auto misfit = [&](const Chain& leg) { return LegMisfit(hip, segment_mm, tolerance_mm, points, leg); };
  double least = std::numeric_limits<double>::infinity();
  for (const Chain& leg : legs) least = std::min(least, misfit(leg));
  int best = -1;
  double best_distance = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < legs.size(); ++i) {
    if (misfit(legs[i]) > least + kSameFit) continue;
    const double d = DistanceFromSpineLine(spine, legs[i].Position(points, 0)) +
                     DistanceFromSpineLine(spine, legs[i].Position(points, 1));
    if (d < best_distance) {
      best_distance = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

int RealJoints(const Chain& chain, size_t joints) {
  int real = 0;
  for (size_t j = 0; j < joints; ++j) real += chain.points[j] >= 0 || chain.points[j] == kFromModel;
  return real;
}

bool RealOrEndedAfterModel(const Chain& chain, size_t joints) {
  for (size_t j = 0; j < joints; ++j) {
    if (chain.points[j] >= 0 || chain.points[j] == kFromModel) continue;
    return chain.points[j] == -1 && j > 0 && chain.points[j - 1] == kFromModel &&
           std::all_of(chain.points.begin() + static_cast<std::ptrdiff_t>(j),
                       chain.points.begin() + static_cast<std::ptrdiff_t>(joints), [](int32_t p) { return p == -1; });
  }
  return true;
}

int ChooseByContinuity(const Vec3d& fixed_joint, std::span<const Vec3d> points, std::span<const Chain> chains,
                       size_t joints, std::span<const ExpectedJoint> expected) {
  int best = -1, best_real = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < chains.size(); ++i) {
    double cost = 0.0;
    int compared = 0;  // joints judged against their expectation
    bool seen = false;  // a real point among them, or a limb model's joint in the chain
    bool within = true;
    for (size_t j = 0; j < joints && j < expected.size() && within; ++j) {
      if (chains[i].points[j] == -1) break;  // the chain ended (after a limb model's joint, or early)
      seen |= chains[i].IsFromModel(j);
      if (!expected[j].valid || chains[i].IsFromModel(j)) continue;
      const Vec3d& parent = j == 0 ? fixed_joint : chains[i].Position(points, j - 1);
      const double d = glm::length(chains[i].Position(points, j) - (parent + expected[j].offset_from_parent_mm));
      within = d <= expected[j].gate_mm;
      cost += d;
      ++compared;
      seen |= chains[i].points[j] >= 0;
    }
    if (!within || compared == 0 || !seen) continue;
    const int real = RealJoints(chains[i], joints);
    if (real > best_real || (real == best_real && cost < best_cost)) {
      best_real = real;
      best_cost = cost;
      best = static_cast<int>(i);
    }
  }
  return best;
}

bool EndsEarlyOnTheHistory(const Vec3d& fixed_joint, std::span<const Vec3d> points, const Chain& chain, size_t joints,
                           std::span<const ExpectedJoint> expected) {
  if (joints == 0 || joints > expected.size()) return false;
  for (size_t j = 0; j < joints; ++j) {
    if (!expected[j].valid || chain.points[j] == -1 || chain.IsStandIn(j)) return false;
    if (chain.IsFromModel(j)) continue;
    const Vec3d& parent = j == 0 ? fixed_joint : chain.Position(points, j - 1);
    if (glm::length(chain.Position(points, j) - (parent + expected[j].offset_from_parent_mm)) > expected[j].gate_mm)
      return false;
  }
  return RealJoints(chain, joints) == static_cast<int>(joints);
}

int SideOfSpine(const Spine& spine, const Rigid3& world_from_pelvis, const Vec3d& p) {
  const Vec3d left = world_from_pelvis.rotation[0];
  const Vec3d forward = world_from_pelvis.rotation[2];
  Vec3d normal = glm::cross(spine.root_mm - spine.vc7_mm, forward);
  if (glm::dot(normal, normal) < 1e-12) normal = left;
  if (glm::dot(normal, left) < 0.0) normal = -normal;  // points to the actor's left
  const double s = glm::dot(p - spine.root_mm, normal);
  return s > 0.0 ? 1 : (s < 0.0 ? -1 : 0);
}

int RepairSwappedLegs(const Spine& spine, const Rigid3& world_from_pelvis, std::span<const Vec3d> points,
                      Chain* left_leg, Chain* right_leg) {
  int swapped = 0;
  for (size_t j = 0; j < kMaxChainJoints; ++j) {
    const int32_t l = left_leg->points[j], r = right_leg->points[j];
    if (l == -1 || r == -1 || (l >= 0 && l == r)) continue;
    if (left_leg->SidedByModel(j) || right_leg->SidedByModel(j)) continue;  // a limb cluster knows its side
    if (SideOfSpine(spine, world_from_pelvis, left_leg->Position(points, j)) < 0 &&
        SideOfSpine(spine, world_from_pelvis, right_leg->Position(points, j)) > 0) {
      std::swap(left_leg->points[j], right_leg->points[j]);
      std::swap(left_leg->stand_in_mm[j], right_leg->stand_in_mm[j]);
      ++swapped;
    }
  }
  return swapped;
}

int DropLegJointsAcrossSpine(const Spine& spine, const Rigid3& world_from_pelvis, std::span<const Vec3d> points,
                             int hip_side, Chain* leg) {
  int dropped = 0;
  for (size_t j = 0; j < kMaxChainJoints; ++j) {
    if (leg->points[j] == -1 || leg->SidedByModel(j)) continue;  // a limb cluster knows its side
    if (SideOfSpine(spine, world_from_pelvis, leg->Position(points, j)) == -hip_side) {
      leg->points[j] = -1;
      ++dropped;
    }
  }
  return dropped;
}

double WristBandMisfit(const Vec3d& elbow_mm, const Vec3d& a_mm, const Vec3d& b_mm, double band_mm, double band_tolerance_mm,
                       double elbow_wrist_mm, double elbow_wrist_tolerance_mm) {
  const double width = (glm::length(a_mm - b_mm) - band_mm) / band_tolerance_mm;
  const double to_a = (glm::length(a_mm - elbow_mm) - elbow_wrist_mm) / elbow_wrist_tolerance_mm;
  const double to_b = (glm::length(b_mm - elbow_mm) - elbow_wrist_mm) / elbow_wrist_tolerance_mm;
  return width * width + to_a * to_a + to_b * to_b;
}

int32_t FindWristBandPartner(std::span<const Vec3d> points, std::span<const int32_t> free_points, int32_t wrist_point,
                             int32_t elbow_point, const Vec3d& elbow, double band_mm, double band_tolerance_mm,
                             double elbow_wrist_mm, double elbow_wrist_tolerance_mm,
                             const std::optional<Vec3d>& expected_partner, double gate_mm) {
  const Vec3d& wrist = points[static_cast<size_t>(wrist_point)];
  // The band's distance range squared, a millionth wider each way: a point outside it is
  // outside the exact test below too (whatever the rounding), and needs no square root.
  const double band_far = (band_mm + band_tolerance_mm) * (1.0 + 1e-6);
  const double band_near = std::max(0.0, (band_mm - band_tolerance_mm) * (1.0 - 1e-6));
  const double band_far2 = band_far * band_far, band_near2 = band_near * band_near;
  auto search = [&](bool use_expectation) {
    int32_t best = -1;
    double best_score = std::numeric_limits<double>::infinity();
    for (int32_t p : free_points) {
      if (p == wrist_point || p == elbow_point) continue;
      const Vec3d& q = points[static_cast<size_t>(p)];
      const Vec3d to_wrist = q - wrist;
      const double wrist2 = glm::dot(to_wrist, to_wrist);
      if (wrist2 > band_far2 || wrist2 < band_near2) continue;
      const double band_error = std::abs(glm::length(q - wrist) - band_mm);
      if (band_error > band_tolerance_mm) continue;
      if (std::abs(glm::length(q - elbow) - elbow_wrist_mm) > elbow_wrist_tolerance_mm) continue;
      double score = band_error;
      if (use_expectation) {
        score = glm::length(q - *expected_partner);
        if (score > gate_mm) continue;
      }
      if (score < best_score) {
        best_score = score;
        best = p;
      }
    }
    return best;
  };
  // Nothing where the band's last state puts the partner: the state may be wrong (one wrong pick
  // would otherwise be kept for good), so the band is looked for afresh.
  const int32_t expected = expected_partner ? search(true) : -1;
  return expected >= 0 ? expected : search(false);
}

Vec3d ElbowIkTarget(const Rigid3& world_from_pelvis, const Vec3d& elbow, bool left) {
  const Vec3d elbow_local = world_from_pelvis.Inverse() * elbow;
  return world_from_pelvis * Vec3d(left ? 300.0 : -300.0, elbow_local.y, -300.0);
}

Vec3d ElbowByIk(const Vec3d& shoulder, const Vec3d& elbow, const Vec3d& wrist, double upper_mm, double lower_mm,
                const Rigid3& world_from_pelvis, bool left) {
  const auto solved =
      SolveTwoBoneIk(shoulder, wrist, upper_mm, lower_mm, ElbowIkTarget(world_from_pelvis, elbow, left), 1e-3);
  return solved ? *solved : elbow;
}

double BodyTiltDeg(const Rigid3& world_from_body, const Vec3d& world_up) {
  const Vec3d up = glm::normalize(world_from_body.rotation[1]);
  return std::acos(std::clamp(glm::dot(up, glm::normalize(world_up)), -1.0, 1.0)) / kDegToRad;
}

}  // namespace irmocap::fitting
