// Several actors in one Session (issue 20): two synthetic actors in the thesis' suit, rendered by
// the simulator for the thesis' cameras and replayed through detection, reconstruction and the
// MultiActorModule: each actor's skeleton fitted, each joint on its own actor's marker, no
// marker in two actors' fits.
#include <gtest/gtest.h>

#include <set>

#include "alloc_counter.h"
#include "second_actor_suit.h"
#include "irmocap/engine/session.h"
#include "irmocap/skeleton/synthetic_actor.h"
#include "irmocap/source/synthetic.h"
#include "irmocap/track/model_file.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

constexpr Joint kLimbs[] = {Joint::kLElbow, Joint::kRElbow, Joint::kLWrist,      Joint::kRWrist,
                            Joint::kLKnee,  Joint::kRKnee,  Joint::kLAnkle,      Joint::kRAnkle,
                            Joint::kLMetatarsal, Joint::kRMetatarsal};

// Actor "b" wears the second suit (second_actor_suit.h).
using testing::ModelsOfSecondSuit;
using testing::WearSecondSuit;

// Two actors side by side, `apart_mm` between their lines, doing `motion`.
struct Pair {
  explicit Pair(double apart_mm)
      : a(SyntheticActorOptions{Vec3d(-500.0, -apart_mm / 2, 0.0), 700.0, 0.9, 0.0}),
        b(SyntheticActorOptions{Vec3d(-500.0, apart_mm / 2, 0.0), 700.0, 0.9, 0.0}) {}
  SyntheticActor a, b;

  SyntheticScene Scene(ActorMotion motion, int num_frames, double fps, std::vector<Skeleton>* truth_a,
                       std::vector<Skeleton>* truth_b) const {
    SyntheticScene scene;
    scene.fps = fps;
    ActorFrame fa, fb;
    for (int f = 0; f < num_frames; ++f) {
      a.Pose(motion, f / fps, &fa);
      b.Pose(motion, f / fps, &fb);
      WearSecondSuit(&fb);
      std::vector<Vec3d> markers = fa.markers_mm;
      markers.insert(markers.end(), fb.markers_mm.begin(), fb.markers_mm.end());
      scene.markers_in_world.push_back(std::move(markers));
      if (truth_a) truth_a->push_back(fa.truth);
      if (truth_b) truth_b->push_back(fb.truth);
    }
    return scene;
  }
  SessionOptions Options() const {
    SessionOptions options;
    options.actors = {SessionActor{"a", "", a.Models(), "", a.Config()}, SessionActor{"b", "", ModelsOfSecondSuit(b), "", b.Config()}};
    return options;
  }
};

// Every point an actor's fit holds: its models' markers, its joints' markers, a band's partner.
std::set<int32_t> PointsOf(const FrameContext& fc, size_t actor, size_t models_per_actor) {
  std::set<int32_t> points;
  for (size_t m = actor * models_per_actor; m < (actor + 1) * models_per_actor; ++m)
    if (fc.models[m].found)
      for (const int32_t p : fc.models[m].point_of_marker)
        if (p >= 0) points.insert(p);
  for (const int32_t p : fc.skeletons[actor].point_of_joint)
    if (p >= 0) points.insert(p);
  for (const int32_t p : fc.skeletons[actor].wrist_band_partner)
    if (p >= 0) points.insert(p);
  return points;
}

TEST(MultiActorSession, TwoActorsWalkingSideBySideAreEachFittedOnTheirOwnMarkers) {
  const Pair pair(1000.0);
  constexpr int kFrames = 60;
  std::vector<Skeleton> truth[2];
  const SyntheticScene scene = pair.Scene(ActorMotion::kWalking, kFrames, 60.0, &truth[0], &truth[1]);
  const Rig rig = testing::ThesisRig(3);
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, pair.Options());
  ASSERT_NE(session.multi_actor_module(), nullptr);
  EXPECT_EQ(session.mocap_module(), nullptr);
  session.EnableIteration();
  session.Start();
  int frames = 0, complete[2] = {0, 0}, limb_joints[2] = {0, 0}, limb_joints_right[2] = {0, 0}, shared = 0;
  while (auto fc = session.Next()) {
    ++frames;
    ASSERT_TRUE(fc->has_skeleton);
    ASSERT_NE(fc->actor_names, nullptr);
    ASSERT_EQ(*fc->actor_names, (std::vector<std::string>{"a", "b"}));
    ASSERT_EQ(fc->skeletons.size(), 2u);
    ASSERT_EQ(fc->models.size(), 4u);
    ASSERT_EQ(fc->model_definitions->size(), 4u);
    EXPECT_EQ((*fc->model_definitions)[0].name, "a:head");
    EXPECT_EQ((*fc->model_definitions)[3].name, "b:vest");
    // fc.skeleton: the first actor's.
    EXPECT_EQ(fc->skeleton.status, fc->skeletons[0].status);
    EXPECT_EQ(fc->skeleton.point_of_joint, fc->skeletons[0].point_of_joint);
    const std::set<int32_t> of_a = PointsOf(*fc, 0, 2), of_b = PointsOf(*fc, 1, 2);
    for (const int32_t p : of_a) shared += of_b.count(p) > 0;
    for (size_t actor = 0; actor < 2; ++actor) {
      const SkeletonFit& fit = fc->skeletons[actor];
      complete[actor] += fit.status == FitStatus::kFitted && fit.skeleton.IsComplete();
      const Skeleton& expected = truth[actor][static_cast<size_t>(fc->index)];
      for (const Joint joint : kLimbs) {
        ++limb_joints[actor];
        const auto position = fit.skeleton.Get(joint);
        // Right: on the joint's own marker (the 3D markers carry sub-mm triangulation error);
        // the other actor's marker is 1 m away.
        limb_joints_right[actor] += position && fit.status == FitStatus::kFitted && glm::length(*position - *expected.Get(joint)) < 5.0;
      }
    }
  }
  EXPECT_EQ(frames, kFrames);
  EXPECT_EQ(shared, 0) << "markers in both actors' fits";
  for (size_t actor = 0; actor < 2; ++actor) {
    EXPECT_GE(complete[actor], kFrames * 9 / 10) << "actor " << actor << ": complete in " << complete[actor] << " of " << kFrames;
    EXPECT_GE(limb_joints_right[actor], limb_joints[actor] * 95 / 100)
        << "actor " << actor << ": " << limb_joints_right[actor] << " of " << limb_joints[actor] << " limb joints on their markers";
  }
}

TEST(MultiActorSession, TwoActorsCrossingNeverShareAMarker) {
  // Towards each other on lines 400 mm apart: their limbs pass within a hand's width.
  const SyntheticActor a(SyntheticActorOptions{Vec3d(-1200.0, -200.0, 0.0), 700.0, 0.9, 0.0});
  const SyntheticActor b(SyntheticActorOptions{Vec3d(1200.0, 200.0, 0.0), 700.0, 0.9, 180.0});
  constexpr int kFrames = 150;
  SyntheticScene scene;
  scene.fps = 60.0;
  ActorFrame fa, fb;
  for (int f = 0; f < kFrames; ++f) {
    a.Pose(ActorMotion::kWalking, f / 60.0, &fa);
    b.Pose(ActorMotion::kWalking, f / 60.0, &fb);
    WearSecondSuit(&fb);
    std::vector<Vec3d> markers = fb.markers_mm;  // b's first: a fitted first must not take them
    markers.insert(markers.end(), fa.markers_mm.begin(), fa.markers_mm.end());
    scene.markers_in_world.push_back(std::move(markers));
  }
  const Rig rig = testing::ThesisRig(3);
  SessionOptions options;
  options.actors = {SessionActor{"a", "", a.Models(), "", a.Config()}, SessionActor{"b", "", ModelsOfSecondSuit(b), "", b.Config()}};
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, options);
  session.EnableIteration();
  session.Start();
  int frames = 0, shared = 0, fitted[2] = {0, 0};
  while (auto fc = session.Next()) {
    ++frames;
    const std::set<int32_t> of_a = PointsOf(*fc, 0, 2), of_b = PointsOf(*fc, 1, 2);
    for (const int32_t p : of_a) shared += of_b.count(p) > 0;
    for (size_t actor = 0; actor < 2; ++actor) fitted[actor] += fc->skeletons[actor].status == FitStatus::kFitted;
  }
  EXPECT_EQ(frames, kFrames);
  EXPECT_EQ(shared, 0) << "markers in both actors' fits";
  EXPECT_GE(fitted[0], kFrames * 9 / 10);
  EXPECT_GE(fitted[1], kFrames * 9 / 10);
}

TEST(MultiActorSession, ActorsFromFilesAndBadActorsNamed) {
  const Pair pair(1000.0);
  const auto folder = testing::TempFolder("multi_actor_session");
  SaveModels(folder / "a.toml", pair.a.Models());
  SaveModels(folder / "b.toml", ModelsOfSecondSuit(pair.b));
  pair.a.Config().Save(folder / "a.mocap");
  pair.b.Config().Save(folder / "b.mocap");
  const SyntheticScene scene = pair.Scene(ActorMotion::kStanding, 10, 60.0, nullptr, nullptr);
  const Rig rig = testing::ThesisRig(3);
  SessionOptions options;
  options.actors = {SessionActor{"a", (folder / "a.toml").string(), {}, (folder / "a.mocap").string(), std::nullopt},
                    SessionActor{"b", (folder / "b.toml").string(), {}, (folder / "b.mocap").string(), std::nullopt}};
  {
    Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, options);
    session.EnableIteration();
    session.Start();
    int fitted = 0;
    while (auto fc = session.Next())
      fitted += fc->skeletons[0].status == FitStatus::kFitted && fc->skeletons[1].status == FitStatus::kFitted;
    EXPECT_GE(fitted, 9);
  }
  auto refused = [&](SessionOptions bad, const std::string& words) {
    try {
      Session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, std::move(bad));
      ADD_FAILURE() << "accepted; expected: " << words;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  SessionOptions same_name = options;
  same_name.actors[1].name = "a";
  refused(same_name, "two actors are called 'a'");
  SessionOptions no_mocap = options;
  no_mocap.actors[1].mocap.clear();
  refused(no_mocap, "actor 'b' has no .mocap");
  SessionOptions both = options;  // models beside actors are props; a mocap beside them is refused
  both.models = (folder / "a.toml").string();
  both.mocap = (folder / "a.mocap").string();
  refused(both, "either actors or models + mocap");
  std::filesystem::remove_all(folder);
}

TEST(MultiActorSession, NoAllocationPerFrameAfterWarmUp) {
  // Two standing actors: every frame the same, so after warm-up every buffer has its size.
  const Pair pair(1000.0);
  const SyntheticScene scene = pair.Scene(ActorMotion::kStanding, 60, 60.0, nullptr, nullptr);
  const Rig rig = testing::ThesisRig(3);
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, pair.Options());
  session.EnableIteration();
  session.Start();
  long at_warm = 0, at_end = 0;
  int fitted = 0;
  while (auto fc = session.Next()) {
    fitted += fc->skeletons[0].status == FitStatus::kFitted && fc->skeletons[1].status == FitStatus::kFitted;
    if (fc->index == 30) at_warm = testing::g_allocations.load();
    if (fc->index == 55) at_end = testing::g_allocations.load();
  }
  EXPECT_GE(fitted, 55);
  EXPECT_GT(at_warm, 0);
  EXPECT_EQ(at_end - at_warm, 0) << "allocations during 25 frames";
}

TEST(MultiActorSession, APropBesideTheActorsIsTrackedOnFreeMarkersWithoutAllocation) {
  // A stick (a model of no actor, SessionOptions::rigid_models beside the actors) held still
  // between two standing actors: found every frame on markers no actor holds, in frame.models
  // after the actors' models under its own name; no allocation per frame after warm-up.
  const Pair pair(1000.0);
  SyntheticScene scene = pair.Scene(ActorMotion::kStanding, 60, 60.0, nullptr, nullptr);
  const std::vector<Vec3d> stick = {Vec3d(0, 0, 0), Vec3d(160, 0, 0), Vec3d(30, 90, 0), Vec3d(60, 20, 110)};
  const Vec3d at(-400.0, -60.0, 1300.0);
  for (auto& markers : scene.markers_in_world)
    for (const Vec3d& m : stick) markers.push_back(at + m);
  const Rig rig = testing::ThesisRig(3);
  SessionOptions options = pair.Options();
  options.rigid_models = {RigidModel{"stick", stick}};
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, options);
  session.EnableIteration();
  session.Start();
  const size_t models_per_actor = pair.a.Models().size();
  long at_warm = 0, at_end = 0;
  int found = 0, shared = 0;
  while (auto fc = session.Next()) {
    ASSERT_EQ(fc->models.size(), 2 * models_per_actor + 1);
    ASSERT_EQ(fc->model_definitions->back().name, "stick");
    const ModelMatch& m = fc->models.back();
    if (m.found) {
      ++found;
      EXPECT_LT(glm::length(m.position_mm - (at + Vec3d(62.5, 27.5, 27.5))), 3.0) << "frame " << fc->index;
      const bool measured = fc->index >= 30 && fc->index <= 55;  // PointsOf allocates (a std::set)
      for (size_t actor = 0; actor < 2 && !measured; ++actor) {
        const std::set<int32_t> points = PointsOf(*fc, actor, models_per_actor);
        for (const int32_t p : m.point_of_marker) shared += points.count(p) > 0;
      }
    }
    if (fc->index == 30) at_warm = testing::g_allocations.load();
    if (fc->index == 55) at_end = testing::g_allocations.load();
  }
  EXPECT_GE(found, 58);
  EXPECT_EQ(shared, 0) << "stick markers in an actor's fit";
  EXPECT_EQ(at_end - at_warm, 0) << "allocations during 25 frames";
}

}  // namespace
}  // namespace irmocap
