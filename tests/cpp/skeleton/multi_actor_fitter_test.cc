#include "irmocap/skeleton/multi_actor_fitter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "alloc_counter.h"
#include "second_actor_suit.h"
#include "irmocap/skeleton/synthetic_actor.h"

namespace irmocap {
namespace {

constexpr Joint kLimbJoints[] = {Joint::kLElbow, Joint::kRElbow, Joint::kLWrist,      Joint::kRWrist,
                                 Joint::kLKnee,  Joint::kRKnee,  Joint::kLAnkle,      Joint::kRAnkle,
                                 Joint::kLMetatarsal, Joint::kRMetatarsal};

// Actor "b" wears the second suit (second_actor_suit.h): where they cross, tracking must keep them
// apart.
using testing::ModelsOfSecondSuit;
using testing::WearSecondSuit;

int32_t IndexOf(const ActorFrame& frame, std::string_view label) {
  for (size_t i = 0; i < frame.labels.size(); ++i)
    if (frame.labels[i] == label) return static_cast<int32_t>(i);
  return -1;
}

// Two actors walking towards each other on lines 400 mm apart: they pass within 0.5 m.
struct Crossing {
  SyntheticActor a{SyntheticActorOptions{Vec3d(-1500.0, 0.0, 0.0), 700.0, 0.9, 0.0}};
  SyntheticActor b{SyntheticActorOptions{Vec3d(1500.0, 400.0, 0.0), 700.0, 0.9, 180.0}};
  ActorFrame frame_a, frame_b;
  std::vector<Vec3d> points;  // b's markers first, then a's
  size_t first_of_a = 0;

  std::vector<ActorSpec> Actors() const {
    return {ActorSpec{"a", a.Models(), a.Config()}, ActorSpec{"b", ModelsOfSecondSuit(b), b.Config()}};
  }
  void Pose(int frame_index, std::mt19937& rng) {
    const double t_s = frame_index / 60.0;
    a.Pose(ActorMotion::kWalking, t_s, &frame_a);
    b.Pose(ActorMotion::kWalking, t_s, &frame_b);
    WearSecondSuit(&frame_b);
    std::normal_distribution<double> noise(0.0, 0.3);
    points.clear();
    for (const Vec3d& p : frame_b.markers_mm) points.push_back(p + Vec3d(noise(rng), noise(rng), noise(rng)));
    first_of_a = points.size();
    for (const Vec3d& p : frame_a.markers_mm) points.push_back(p + Vec3d(noise(rng), noise(rng), noise(rng)));
  }
  double VestDistanceMm() const {
    return glm::length(frame_a.world_from_vest.translation - frame_b.world_from_vest.translation);
  }
};

TEST(MultiActorFitter, TwoActorsCrossingKeepTheirOwnMarkers) {
  Crossing scene;
  MultiActorFitter fitter(scene.Actors());
  ASSERT_EQ(fitter.size(), 2u);
  const size_t a = static_cast<size_t>(fitter.ActorIndex("a")), b = static_cast<size_t>(fitter.ActorIndex("b"));
  std::mt19937 rng(11);
  double closest_mm = 1e9;
  for (int i = 0; i < 260; ++i) {
    scene.Pose(i, rng);
    closest_mm = std::min(closest_mm, scene.VestDistanceMm());
    fitter.Fit(scene.points, static_cast<uint64_t>(i));
    const std::string where = "frame " + std::to_string(i);
    for (const size_t actor : {a, b}) {
      const SkeletonFit& fit = fitter.fit(actor);
      ASSERT_EQ(fit.status, FitStatus::kFitted) << where << ", actor " << fitter.name(actor);
      const ActorFrame& truth = actor == a ? scene.frame_a : scene.frame_b;
      const int32_t offset = actor == a ? static_cast<int32_t>(scene.first_of_a) : 0;
      for (Joint joint : kLimbJoints) {
        EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(joint)], offset + IndexOf(truth, JointName(joint)))
            << where << ", actor " << fitter.name(actor) << ": " << JointName(joint);
      }
      // Every point the actor's models and joints took is the actor's own marker.
      const auto own = [&](int32_t p) {
        return p < 0 || (actor == a ? p >= offset : p < static_cast<int32_t>(scene.first_of_a));
      };
      for (const int32_t p : fit.point_of_joint) EXPECT_TRUE(own(p)) << where << ", actor " << fitter.name(actor);
      for (const ModelMatch& match : fitter.matches(actor)) {
        EXPECT_TRUE(match.found) << where;
        for (const int32_t p : match.point_of_marker) EXPECT_TRUE(own(p)) << where << ", actor " << fitter.name(actor);
      }
    }
    // A point has one owner at most: the owners' list agrees with both fits.
    for (size_t p = 0; p < scene.points.size(); ++p)
      EXPECT_EQ(fitter.owner_of_point()[p], static_cast<int32_t>(p >= scene.first_of_a ? a : b)) << where << ", point " << p;
    if (::testing::Test::HasFailure()) break;
  }
  EXPECT_LT(closest_mm, 500.0);  // the scene does bring them within 0.5 m
}

TEST(MultiActorFitter, AnActorWithoutItsMarkersDoesNotTakeTheOthers) {
  // Only a's markers are in the volume: b (whose suit fits most of a's) takes none of them.
  Crossing scene;
  MultiActorFitter fitter(scene.Actors());
  std::mt19937 rng(5);
  for (int i = 0; i < 30; ++i) {
    scene.Pose(i, rng);
    std::vector<Vec3d> only_a(scene.points.begin() + static_cast<std::ptrdiff_t>(scene.first_of_a), scene.points.end());
    fitter.Fit(only_a, static_cast<uint64_t>(i));
    EXPECT_EQ(fitter.fit(0).status, FitStatus::kFitted) << "frame " << i;
    EXPECT_NE(fitter.fit(1).status, FitStatus::kFitted) << "frame " << i;
    for (const ModelMatch& match : fitter.matches(1)) EXPECT_FALSE(match.HasPose()) << "frame " << i;
    for (const int32_t owner : fitter.owner_of_point()) EXPECT_NE(owner, 1) << "frame " << i;
  }
}

TEST(MultiActorFitter, NoAllocationPerFrameAfterWarmUp) {
  Crossing scene;
  MultiActorFitter fitter(scene.Actors());
  std::mt19937 rng(3);
  for (int i = 0; i < 5; ++i) {
    scene.Pose(i, rng);
    fitter.Fit(scene.points, static_cast<uint64_t>(i));
  }
  long fitting = 0;
  for (int i = 5; i < 200; ++i) {
    scene.Pose(i, rng);  // builds label strings: not counted
    const long before = testing::g_allocations.load();
    fitter.Fit(scene.points, static_cast<uint64_t>(i));
    fitting += testing::g_allocations.load() - before;
  }
  EXPECT_EQ(fitting, 0);
}

TEST(MultiActorFitter, RefusesBadActorsAndWarnsOfConfusableModels) {
  Crossing scene;
  EXPECT_THROW(MultiActorFitter(std::vector<ActorSpec>{}), std::invalid_argument);
  std::vector<ActorSpec> same_name = scene.Actors();
  same_name[1].name = "a";
  EXPECT_THROW(MultiActorFitter{same_name}, std::invalid_argument);
  std::vector<ActorSpec> unnamed = scene.Actors();
  unnamed[0].name.clear();
  EXPECT_THROW(MultiActorFitter{unnamed}, std::invalid_argument);
  std::vector<ActorSpec> bad_config = scene.Actors();
  bad_config[1].config.body_model = "no_such_model";
  try {
    MultiActorFitter fitter(bad_config);
    ADD_FAILURE() << "a config naming a missing model must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("actor 'b'"), std::string::npos) << e.what();
  }
  // b's suit differs from a's by two markers: most of each model fits the other actor's.
  const MultiActorFitter two(scene.Actors());
  EXPECT_FALSE(two.problems().empty());
  for (const std::string& problem : two.problems()) EXPECT_EQ(problem.rfind("actor '", 0), 0u) << problem;
  const MultiActorFitter one(std::vector<ActorSpec>{scene.Actors()[0]});
  EXPECT_TRUE(one.problems().empty());
}

}  // namespace
}  // namespace irmocap
