#include "irmocap/skeleton/initial_pose.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "irmocap/track/model_teaching.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

const Vec3d kUp(0.0, 0.0, 1.0);

Vec3d Horizontal(const Vec3d& v) { return Vec3d(v.x, v.y, 0.0); }

}  // namespace

InitialPose TeachFromInitialPose(std::span<const Vec3d> points, const InitialPoseOptions& options) {
  const size_t n = points.size();
  const size_t limb_markers = 10;
  IRMOCAP_THROW_CHECK(options.cap_markers >= 3) << "TeachFromInitialPose: a cap needs at least 3 markers";
  IRMOCAP_THROW_CHECK(n >= static_cast<size_t>(options.cap_markers) + 4 + limb_markers)
      << "TeachFromInitialPose: " << n << " markers; the suit needs " << options.cap_markers
      << " on the cap, at least 4 on the vest and 10 on the limbs. Is every marker seen?";
  InitialPose pose;
  pose.point_of_joint.fill(-1);
  std::vector<bool> taken(n, false);

  // 1. The cap: the highest markers close to the highest one.
  std::vector<int32_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int32_t a, int32_t b) { return points[a].z > points[b].z; });
  const Vec3d top = points[order[0]];
  for (int32_t p : order) {
    if (static_cast<int>(pose.cap_points.size()) == options.cap_markers) break;
    if (glm::length(points[p] - top) <= options.cap_radius_mm) {
      pose.cap_points.push_back(p);
      taken[static_cast<size_t>(p)] = true;
    }
  }
  IRMOCAP_THROW_CHECK(static_cast<int>(pose.cap_points.size()) == options.cap_markers)
      << "TeachFromInitialPose: found " << pose.cap_points.size() << " of the cap's " << options.cap_markers
      << " markers within " << options.cap_radius_mm << " mm of the highest marker; is the cap seen completely?";

  // 2. The feet: the four lowest markers, two per foot; the toe is the lower one and points forward.
  std::vector<int32_t> rest;
  for (int32_t p : order)
    if (!taken[static_cast<size_t>(p)]) rest.push_back(p);
  std::vector<int32_t> lowest(rest.end() - 4, rest.end());  // `rest` is sorted high to low
  // Pair them: the two closest to each other form a foot.
  int32_t pair_a = 0, pair_b = 1;
  double best = 1e18;
  for (int32_t i = 0; i < 4; ++i)
    for (int32_t j = i + 1; j < 4; ++j) {
      const double d = glm::length(points[lowest[i]] - points[lowest[j]]);
      if (d < best) {
        best = d;
        pair_a = i;
        pair_b = j;
      }
    }
  std::array<std::array<int32_t, 2>, 2> feet;  // {ankle, toe} per foot
  std::vector<int32_t> other;
  for (int32_t i = 0; i < 4; ++i)
    if (i != pair_a && i != pair_b) other.push_back(lowest[i]);
  auto ankle_toe = [&](int32_t a, int32_t b) {
    return points[a].z >= points[b].z ? std::array<int32_t, 2>{a, b} : std::array<int32_t, 2>{b, a};
  };
  feet[0] = ankle_toe(lowest[pair_a], lowest[pair_b]);
  feet[1] = ankle_toe(other[0], other[1]);
  Vec3d forward = Horizontal(points[feet[0][1]] - points[feet[0][0]]) + Horizontal(points[feet[1][1]] - points[feet[1][0]]);
  IRMOCAP_THROW_CHECK(glm::length(forward) > 50.0)
      << "TeachFromInitialPose: the feet markers give no forward direction; stand with the feet pointing forward";
  forward = glm::normalize(forward);
  const Vec3d left = glm::cross(kUp, forward);

  // Lateral coordinate relative to the body's centre line (the cap's centroid stands above it).
  Vec3d centre(0.0);
  for (int32_t p : pose.cap_points) centre += points[p];
  centre /= static_cast<double>(pose.cap_points.size());
  auto lateral = [&](int32_t p) { return glm::dot(points[p] - centre, left); };

  // 3. The wrists: the farthest markers to the left and right; the elbows: the next ones out at
  // about the same height.
  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? 1.0 : -1.0;
    std::vector<int32_t> candidates;
    for (int32_t p : rest)
      if (!taken[static_cast<size_t>(p)] && s * lateral(p) > 0.0) candidates.push_back(p);
    std::sort(candidates.begin(), candidates.end(), [&](int32_t a, int32_t b) { return s * lateral(a) > s * lateral(b); });
    IRMOCAP_THROW_CHECK(candidates.size() >= 2) << "TeachFromInitialPose: no arm markers on the " << (side ? "right" : "left");
    const int32_t wrist = candidates[0];
    IRMOCAP_THROW_CHECK(s * lateral(wrist) > 450.0)
        << "TeachFromInitialPose: the " << (side ? "right" : "left") << " wrist is only " << s * lateral(wrist)
        << " mm from the body's centre; stretch the arms out sideways (a T-pose)";
    int32_t elbow = -1;
    for (size_t k = 1; k < candidates.size() && elbow < 0; ++k)
      if (std::abs(points[candidates[k]].z - points[wrist].z) < 200.0) elbow = candidates[k];
    IRMOCAP_THROW_CHECK(elbow >= 0) << "TeachFromInitialPose: no elbow marker between the body and the "
                                    << (side ? "right" : "left") << " wrist; hold the arms level";
    pose.point_of_joint[static_cast<size_t>(side ? Joint::kRWrist : Joint::kLWrist)] = wrist;
    pose.point_of_joint[static_cast<size_t>(side ? Joint::kRElbow : Joint::kLElbow)] = elbow;
    taken[static_cast<size_t>(wrist)] = taken[static_cast<size_t>(elbow)] = true;
  }

  // 4. The legs: per side the foot found above, the knee the lowest marker well above the ankle.
  for (const auto& foot : feet) {
    const bool is_left = lateral(foot[0]) > 0.0;
    int32_t knee = -1;
    for (auto it = rest.rbegin(); it != rest.rend() && knee < 0; ++it) {  // low to high
      const int32_t p = *it;
      if (taken[static_cast<size_t>(p)] || p == foot[0] || p == foot[1]) continue;
      if ((lateral(p) > 0.0) == is_left && points[p].z > points[foot[0]].z + 200.0) knee = p;
    }
    IRMOCAP_THROW_CHECK(knee >= 0) << "TeachFromInitialPose: no knee marker above the " << (is_left ? "left" : "right")
                                   << " ankle";
    pose.point_of_joint[static_cast<size_t>(is_left ? Joint::kLAnkle : Joint::kRAnkle)] = foot[0];
    pose.point_of_joint[static_cast<size_t>(is_left ? Joint::kLMetatarsal : Joint::kRMetatarsal)] = foot[1];
    pose.point_of_joint[static_cast<size_t>(is_left ? Joint::kLKnee : Joint::kRKnee)] = knee;
    taken[static_cast<size_t>(foot[0])] = taken[static_cast<size_t>(foot[1])] = taken[static_cast<size_t>(knee)] = true;
  }
  IRMOCAP_THROW_CHECK(lateral(pose.point_of_joint[static_cast<size_t>(Joint::kLAnkle)]) > 0.0 &&
                      lateral(pose.point_of_joint[static_cast<size_t>(Joint::kRAnkle)]) < 0.0)
      << "TeachFromInitialPose: both feet lie on one side of the body; stand with the feet apart";

  // 5. The vest: every marker left. Hips: the lowest on each side; shoulders: the highest on
  // each side; origin: the central marker above the hips.
  for (int32_t p : rest)
    if (!taken[static_cast<size_t>(p)]) pose.vest_points.push_back(p);
  IRMOCAP_THROW_CHECK(pose.vest_points.size() >= 5)
      << "TeachFromInitialPose: " << pose.vest_points.size()
      << " markers are left for the vest; it needs two hips, two shoulders and a central marker";
  auto extreme = [&](bool want_left, bool highest) {
    int32_t pick = -1;
    for (int32_t p : pose.vest_points) {
      if ((lateral(p) > 0.0) != want_left) continue;
      if (pick < 0 || (highest ? points[p].z > points[pick].z : points[p].z < points[pick].z)) pick = p;
    }
    return pick;
  };
  const int32_t l_hip = extreme(true, false), r_hip = extreme(false, false);
  const int32_t l_shoulder = extreme(true, true), r_shoulder = extreme(false, true);
  IRMOCAP_THROW_CHECK(l_hip >= 0 && r_hip >= 0 && l_shoulder != l_hip && r_shoulder != r_hip)
      << "TeachFromInitialPose: the vest needs markers on both sides at the hips and the shoulders";
  const double hip_z = std::max(points[l_hip].z, points[r_hip].z);
  int32_t origin = -1;
  for (int32_t p : pose.vest_points) {
    if (p == l_hip || p == r_hip || p == l_shoulder || p == r_shoulder || points[p].z <= hip_z) continue;
    // The most central, then the lowest.
    if (origin < 0 || std::abs(lateral(p)) < std::abs(lateral(origin)) - 20.0 ||
        (std::abs(lateral(p)) < std::abs(lateral(origin)) + 20.0 && points[p].z < points[origin].z))
      origin = p;
  }
  IRMOCAP_THROW_CHECK(origin >= 0) << "TeachFromInitialPose: no central vest marker above the hips (the body origin)";

  // 6. Models in H-Anim frames (X left, Y up, Z forward).
  std::vector<Vec3d> vest_world;
  std::vector<std::string> vest_names;
  int position = -1;
  for (int32_t p : pose.vest_points) {
    if (p == origin) position = static_cast<int>(vest_world.size());
    vest_world.push_back(points[p]);
    vest_names.push_back(p == origin ? "origin" : p == l_hip ? "l_hip" : p == r_hip ? "r_hip"
                         : p == l_shoulder ? "l_shoulder" : p == r_shoulder ? "r_shoulder"
                         : "vest" + std::to_string(vest_world.size() - 1));
  }
  const Vec3d o = points[origin];
  const Rigid3 world_from_vest = FrameFromMarkers(o, o + left, o + kUp);
  pose.models.push_back(TeachModel("vest", vest_world, world_from_vest, vest_names,
                                   TeachOptions{options.vest_tolerance_mm, position, 90.0, {}}));
  std::vector<Vec3d> cap_world;
  std::vector<std::string> cap_names;
  Vec3d cap_centre(0.0);
  for (int32_t p : pose.cap_points) {
    cap_world.push_back(points[p]);
    cap_names.push_back("cap" + std::to_string(cap_names.size()));
    cap_centre += points[p];
  }
  cap_centre /= static_cast<double>(cap_world.size());
  const Rigid3 world_from_head = FrameFromMarkers(cap_centre, cap_centre + left, cap_centre + kUp);
  pose.models.insert(pose.models.begin(), TeachModel("head", cap_world, world_from_head, cap_names,
                                                     TeachOptions{options.head_tolerance_mm, -1, 90.0, {}}));
  for (const std::string& problem : CheckDistinct(pose.models[1], std::span(pose.models).first(1)))
    pose.notes.push_back(problem);
  for (const std::string& problem : CheckDistinct(pose.models[0])) pose.notes.push_back(problem);

  // 7. The actor's distances.
  MocapConfig& c = pose.config;
  c.actor = options.actor;
  c.head_model = "head";
  c.body_model = "vest";
  c.left_shoulder_marker = "l_shoulder";
  c.right_shoulder_marker = "r_shoulder";
  c.left_hip_marker = "l_hip";
  c.right_hip_marker = "r_hip";
  auto at = [&](Joint j) { return points[static_cast<size_t>(pose.point_of_joint[static_cast<size_t>(j)])]; };
  auto measure = [&](LimbDistances* d, int32_t shoulder, int32_t hip, bool is_left) {
    const Joint elbow = is_left ? Joint::kLElbow : Joint::kRElbow, wrist = is_left ? Joint::kLWrist : Joint::kRWrist;
    const Joint knee = is_left ? Joint::kLKnee : Joint::kRKnee, ankle = is_left ? Joint::kLAnkle : Joint::kRAnkle;
    const Joint toe = is_left ? Joint::kLMetatarsal : Joint::kRMetatarsal;
    d->shoulder_elbow_mm = glm::length(at(elbow) - points[shoulder]);
    d->elbow_wrist_mm = glm::length(at(wrist) - at(elbow));
    d->hip_knee_mm = glm::length(at(knee) - points[hip]);
    d->knee_ankle_mm = glm::length(at(ankle) - at(knee));
    d->ankle_foot_mm = glm::length(at(toe) - at(ankle));
  };
  measure(&c.left, l_shoulder, l_hip, true);
  measure(&c.right, r_shoulder, r_hip, false);
  if (std::abs(c.left.shoulder_elbow_mm - c.right.shoulder_elbow_mm) > 40.0 ||
      std::abs(c.left.hip_knee_mm - c.right.hip_knee_mm) > 40.0) {
    pose.notes.push_back("left and right limbs differ by more than 40 mm: check the elbow and knee markers");
  }
  if (auto problem = c.Validate()) {
    IRMOCAP_THROW_CHECK(false) << "TeachFromInitialPose: the measured distances make no valid configuration: "
                               << *problem;
  }
  return pose;
}

}  // namespace irmocap
