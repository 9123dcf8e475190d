// The fit's cost that stays flat as the cloud grows (issue 20, item 5): the spatial index must
// give the answer every scan of the whole cloud gave, and the per-actor prediction must not take
// any marker from an actor.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "irmocap/geometry/cloud_grid.h"
#include "irmocap/skeleton/multi_actor_fitter.h"
#include "irmocap/skeleton/skeleton_fitter.h"
#include "irmocap/skeleton/synthetic_actor.h"

namespace irmocap {
namespace {

// Everything a fit says about a frame, to compare two runs exactly.
struct FrameResult {
  std::vector<int32_t> point_of_joint;
  std::vector<double> joints_mm;  // x, y, z per joint, NaN where unset
  std::vector<int32_t> model_points;
  std::vector<double> model_poses;
  bool operator==(const FrameResult&) const = default;
};

FrameResult Record(const SkeletonFit& fit, const std::vector<ModelMatch>& matches) {
  FrameResult r;
  r.point_of_joint.assign(fit.point_of_joint.begin(), fit.point_of_joint.end());
  for (size_t j = 0; j < kNumJoints; ++j) {
    const auto p = fit.skeleton.Get(static_cast<Joint>(j));
    for (int k = 0; k < 3; ++k) r.joints_mm.push_back(p ? (*p)[k] : -1e300);
  }
  for (const ModelMatch& m : matches) {
    r.model_points.push_back(m.found ? 1 : 0);
    r.model_points.insert(r.model_points.end(), m.point_of_marker.begin(), m.point_of_marker.end());
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) r.model_poses.push_back(m.world_from_model.rotation[c][k]);
    for (int k = 0; k < 3; ++k) r.model_poses.push_back(m.world_from_model.translation[k]);
  }
  return r;
}

// One actor walking among `ghosts` uniform ghosts in its box grown by 1 m; every 40 frames its
// vest hides for 12 frames (beyond the recognizer's track gap: found afresh by the full search).
std::vector<std::vector<Vec3d>> WalkAmongGhosts(const SyntheticActor& actor, int frames, int ghosts, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.3);
  ActorFrame frame;
  std::vector<std::vector<Vec3d>> clouds;
  for (int i = 0; i < frames; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
    std::vector<Vec3d> cloud;
    Vec3d lo(1e9), hi(-1e9);
    const bool vest_hidden = i % 40 >= 25 && i % 40 < 37;
    for (size_t m = 0; m < frame.markers_mm.size(); ++m) {
      lo = glm::min(lo, frame.markers_mm[m]);
      hi = glm::max(hi, frame.markers_mm[m]);
      if (vest_hidden && frame.labels[m].starts_with("vest")) continue;
      cloud.push_back(frame.markers_mm[m] + Vec3d(noise(rng), noise(rng), noise(rng)));
    }
    for (int g = 0; g < ghosts; ++g) {
      const Vec3d u(std::uniform_real_distribution<double>(lo.x - 1000.0, hi.x + 1000.0)(rng),
                    std::uniform_real_distribution<double>(lo.y - 1000.0, hi.y + 1000.0)(rng),
                    std::uniform_real_distribution<double>(lo.z - 1000.0, hi.z + 1000.0)(rng));
      cloud.push_back(u);
    }
    std::shuffle(cloud.begin(), cloud.end(), rng);
    clouds.push_back(std::move(cloud));
  }
  return clouds;
}

TEST(FlatCost, AFitAmong150GhostsIsTheFitWithoutTheIndex) {
  const SyntheticActor actor;
  const auto clouds = WalkAmongGhosts(actor, 120, 150, 5);
  ASSERT_GT(clouds[0].size(), CloudGrid::kScanBelow) << "the index must be in use";
  std::vector<FrameResult> with_index, scanned;
  int fitted = 0;
  for (const bool scan_only : {false, true}) {
    CloudGrid::SetScanOnlyForTesting(scan_only);
    SkeletonFitter fitter(actor.Models(), actor.Config());
    for (size_t i = 0; i < clouds.size(); ++i) {
      const SkeletonFit& fit = fitter.Fit(clouds[i], i + 1);
      if (!scan_only) fitted += fit.status == FitStatus::kFitted;
      (scan_only ? scanned : with_index).push_back(Record(fit, fitter.matches()));
    }
  }
  CloudGrid::SetScanOnlyForTesting(false);
  EXPECT_GT(fitted, 80) << "a scene where the fit works";
  for (size_t i = 0; i < clouds.size(); ++i) EXPECT_TRUE(with_index[i] == scanned[i]) << "frame " << i;
}

TEST(FlatCost, EachActorIsOfferedItsBodyAndFitsAsWithTheWholeCloud) {
  const SyntheticActor a{SyntheticActorOptions{Vec3d(-500.0, -750.0, 0.0)}};
  const SyntheticActor b{SyntheticActorOptions{Vec3d(-500.0, 750.0, 0.0)}};
  auto ca = WalkAmongGhosts(a, 100, 75, 8), cb = WalkAmongGhosts(b, 100, 75, 9);
  std::vector<std::vector<Vec3d>> clouds;
  for (size_t i = 0; i < ca.size(); ++i) {
    clouds.push_back(ca[i]);
    clouds.back().insert(clouds.back().end(), cb[i].begin(), cb[i].end());
  }
  // b's suit is a's: the cap and vest of each look alike to the other's recognizer; tracking and
  // the reservation keep them apart, with or without the prediction.
  std::vector<FrameResult> predicted, whole;
  size_t most_offered = 0;
  for (const bool predict : {true, false}) {
    MultiActorFitter fitter({ActorSpec{"a", a.Models(), a.Config()}, ActorSpec{"b", b.Models(), b.Config()}});
    fitter.set_predict_bodies(predict);
    for (size_t i = 0; i < clouds.size(); ++i) {
      fitter.Fit(clouds[i], i + 1);
      for (size_t actor = 0; actor < 2; ++actor) {
        (predict ? predicted : whole).push_back(Record(fitter.fit(actor), fitter.matches(actor)));
        // Tracked (from the second frame, and a few frames after a vest came back, until a
        // vest hides again): only the points around its body. Else the whole cloud.
        if (predict && i > 0 && i % 40 >= 3 && i % 40 < 25)
          most_offered = std::max(most_offered, fitter.offered_counts()[actor]);
      }
    }
  }
  EXPECT_LT(most_offered, clouds[0].size() / 2) << "the prediction offers each actor its own part of the cloud";
  ASSERT_EQ(predicted.size(), whole.size());
  for (size_t i = 0; i < predicted.size(); ++i)
    EXPECT_TRUE(predicted[i].point_of_joint == whole[i].point_of_joint) << "frame " << i / 2 << ", actor " << i % 2;
}

}  // namespace
}  // namespace irmocap
