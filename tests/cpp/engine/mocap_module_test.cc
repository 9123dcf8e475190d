// The MoCap module in a running session: the synthetic actor in the thesis' suit, rendered by the
// simulator for the thesis' two cameras, replayed through detection, reconstruction, model
// recognition and the skeleton fitter.
#include <gtest/gtest.h>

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

// The actor's markers over `num_frames` frames at `fps`, as a simulator scene.
SyntheticScene ActorScene(const SyntheticActor& actor, ActorMotion motion, int num_frames, double fps,
                          std::vector<Skeleton>* truth = nullptr) {
  SyntheticScene scene;
  scene.fps = fps;
  ActorFrame frame;
  for (int f = 0; f < num_frames; ++f) {
    actor.Pose(motion, f / fps, &frame);
    scene.markers_in_world.push_back(frame.markers_mm);
    if (truth) truth->push_back(frame.truth);
  }
  return scene;
}

struct Outcome {
  int frames = 0, complete = 0, limb_joints = 0, limb_joints_right = 0;
  double worst_error_mm = 0.0;
};

Outcome RunActor(ActorMotion motion, int num_frames, double fps) {
  const SyntheticActor actor;
  std::vector<Skeleton> truth;
  const SyntheticScene scene = ActorScene(actor, motion, num_frames, fps, &truth);
  const Rig rig = testing::ThesisRig(2);
  SessionOptions options;
  options.rigid_models = actor.Models();
  options.mocap_config = actor.Config();
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, options);
  EXPECT_NE(session.mocap_module(), nullptr);
  session.EnableIteration();
  session.Start();
  Outcome out;
  while (auto fc = session.Next()) {
    ++out.frames;
    EXPECT_TRUE(fc->has_skeleton);
    EXPECT_EQ(fc->models.size(), 2u);
    const SkeletonFit& fit = fc->skeleton;
    out.complete += fit.status == FitStatus::kFitted && fit.skeleton.IsComplete();
    const Skeleton& expected = truth[static_cast<size_t>(fc->index)];
    for (Joint joint : kLimbs) {
      ++out.limb_joints;
      const auto position = fit.skeleton.Get(joint);
      if (!position || fit.status != FitStatus::kFitted) continue;
      const double error = glm::length(*position - *expected.Get(joint));
      out.worst_error_mm = std::max(out.worst_error_mm, error);
      // Right: on the joint's own marker (the 3D markers carry sub-mm triangulation error).
      out.limb_joints_right += error < 5.0;
    }
  }
  return out;
}

class MocapModuleOnActor : public ::testing::TestWithParam<ActorMotion> {};

TEST_P(MocapModuleOnActor, CompleteSkeletonsFacingTwoCameras) {
  const Outcome out = RunActor(GetParam(), 60, 60.0);
  EXPECT_EQ(out.frames, 60);
  EXPECT_GE(out.complete, 57) << "complete skeletons in " << out.complete << " of 60 frames";
  EXPECT_GE(out.limb_joints_right, out.limb_joints * 97 / 100)
      << out.limb_joints_right << " of " << out.limb_joints << " limb joints on their markers";
}

INSTANTIATE_TEST_SUITE_P(Motions, MocapModuleOnActor,
                         ::testing::Values(ActorMotion::kStanding, ActorMotion::kWaving, ActorMotion::kWalking));

TEST(MocapModule, SessionLoadsModelsAndActorFilesAndTakesANewConfigWhileRunning) {
  const SyntheticActor actor;
  const auto folder = testing::TempFolder("mocap_module");
  SaveModels(folder / "models.toml", actor.Models());
  actor.Config().Save(folder / "actor.mocap");
  const SyntheticScene scene = ActorScene(actor, ActorMotion::kStanding, 20, 60.0);
  const Rig rig = testing::ThesisRig(2);
  SessionOptions options;
  options.models = (folder / "models.toml").string();
  options.mocap = (folder / "actor.mocap").string();
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, options);
  ASSERT_NE(session.mocap_module(), nullptr);
  MocapConfig narrow = actor.Config();
  narrow.arm_accuracy_mm = 1e-3;  // shells too thin for the arms: they disappear
  session.mocap_module()->SetConfig(narrow);
  EXPECT_EQ(session.mocap_module()->config().arm_accuracy_mm, 1e-3);
  session.EnableIteration();
  session.Start();
  int with_arms = 0, frames = 0;
  while (auto fc = session.Next()) {
    ++frames;
    with_arms += fc->skeleton.skeleton.IsSet(Joint::kLElbow);
    EXPECT_TRUE(fc->skeleton.skeleton.IsSet(Joint::kLKnee));
  }
  EXPECT_EQ(frames, 20);
  EXPECT_EQ(with_arms, 0) << "the new tolerance reached the running fitter";
  MocapConfig bad = actor.Config();
  bad.left.elbow_wrist_mm = -1.0;
  EXPECT_THROW(session.mocap_module()->SetConfig(bad), std::invalid_argument);
  std::filesystem::remove_all(folder);
}

TEST(MocapModule, ModelsWithoutAnActorAreTrackedAlone) {
  const SyntheticActor actor;
  const SyntheticScene scene = ActorScene(actor, ActorMotion::kStanding, 5, 60.0);
  const Rig rig = testing::ThesisRig(2);
  SessionOptions options;
  options.rigid_models = actor.Models();
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, options);
  EXPECT_EQ(session.mocap_module(), nullptr);
  ASSERT_NE(session.track_module(), nullptr);
  session.EnableIteration();
  session.Start();
  while (auto fc = session.Next()) {
    EXPECT_FALSE(fc->has_skeleton);
    ASSERT_EQ(fc->models.size(), 2u);
    EXPECT_TRUE(fc->models[0].found) << "head, frame " << fc->index;
    EXPECT_TRUE(fc->models[1].found) << "vest, frame " << fc->index << " " << fc->models[1].num_matched;
    EXPECT_EQ(fc->free_markers.size(), fc->reconstruction.markers.size() - fc->models[0].num_matched -
                                           fc->models[1].num_matched);
  }
  SessionOptions actor_only;
  actor_only.mocap_config = actor.Config();
  EXPECT_THROW(Session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, actor_only),
               std::invalid_argument);
}

// The skeleton is fitted to the models "track" found, so a module between the two can change
// them: here one that hides the vest in every other frame. The skeleton follows what it was given.
class HideTheVestEveryOtherFrame : public Module {
 public:
  std::string Name() const override { return "hide_vest"; }
  void Process(FrameContext& frame) override {
    ASSERT_EQ(frame.models.size(), 2u) << "runs after track";
    EXPECT_FALSE(frame.has_skeleton) << "runs before mocap";
    if (frame.index % 2 == 1) frame.models[1] = ModelMatch{};
  }
};

TEST(MocapModule, FitsTheModelsTrackFoundSoAModuleMayRunBetween) {
  const SyntheticActor actor;
  const SyntheticScene scene = ActorScene(actor, ActorMotion::kStanding, 20, 60.0);
  const Rig rig = testing::ThesisRig(2);
  SessionOptions options;
  options.rigid_models = actor.Models();
  options.mocap_config = actor.Config();
  options.mocap_config->history_depth = 0;
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, options);
  ASSERT_NE(session.track_module(), nullptr);
  session.AddModule(std::make_shared<HideTheVestEveryOtherFrame>(), "mocap");
  EXPECT_THROW(session.AddModule(std::make_shared<HideTheVestEveryOtherFrame>(), "no_such_stage"), std::invalid_argument);
  session.EnableIteration();
  session.Start();
  int fitted = 0, without_vest = 0;
  while (auto fc = session.Next()) {
    if (fc->index % 2 == 1) {
      without_vest += fc->skeleton.status == FitStatus::kNoBodyModel;
    } else {
      fitted += fc->skeleton.status == FitStatus::kFitted;
    }
  }
  EXPECT_EQ(fitted, 10);
  EXPECT_EQ(without_vest, 10);
}

}  // namespace
}  // namespace irmocap
