#include "irmocap/skeleton/skeleton_fitter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <numbers>
#include <random>

#include "alloc_counter.h"
#include "irmocap/geometry/rigid3.h"
#include "irmocap/skeleton/synthetic_actor.h"
#include "irmocap/track/model_teaching.h"

namespace irmocap {
namespace {

constexpr Joint kLimbJoints[] = {Joint::kLElbow, Joint::kRElbow, Joint::kLWrist,      Joint::kRWrist,
                                 Joint::kLKnee,  Joint::kRKnee,  Joint::kLAnkle,      Joint::kRAnkle,
                                 Joint::kLMetatarsal, Joint::kRMetatarsal};

// Index of the marker labelled `label`.
int32_t PointOf(const ActorFrame& frame, std::string_view label) {
  for (size_t i = 0; i < frame.labels.size(); ++i)
    if (frame.labels[i] == label) return static_cast<int32_t>(i);
  return -1;
}

void AddNoise(std::vector<Vec3d>& points, double sigma_mm, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, sigma_mm);
  for (Vec3d& p : points) p += Vec3d(noise(rng), noise(rng), noise(rng));
}

// Every limb joint must come from the marker that carries its name.
void ExpectRightLabels(const SkeletonFit& fit, const ActorFrame& frame, const std::string& where) {
  for (Joint joint : kLimbJoints) {
    EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(joint)], PointOf(frame, JointName(joint)))
        << where << ": " << JointName(joint);
  }
}

class FitterOnActor : public ::testing::TestWithParam<ActorMotion> {};

TEST_P(FitterOnActor, CompleteSkeletonWithEveryLimbJointOnItsMarker) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  std::mt19937 rng(7);
  ActorFrame frame;
  for (int i = 0; i < 60; ++i) {
    actor.Pose(GetParam(), i / 60.0, &frame);
    AddNoise(frame.markers_mm, 0.3, rng);
    const SkeletonFit& fit = fitter.Fit(frame.markers_mm, static_cast<uint64_t>(i));
    ASSERT_EQ(fit.status, FitStatus::kFitted) << "frame " << i;
    EXPECT_TRUE(fit.skeleton.IsComplete()) << "frame " << i << ": " << fit.skeleton.NumSet() << " joints";
    ExpectRightLabels(fit, frame, "frame " + std::to_string(i));
    EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kLShoulder) - *frame.truth.Get(Joint::kLShoulder)), 3.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Motions, FitterOnActor,
                         ::testing::Values(ActorMotion::kStanding, ActorMotion::kWaving, ActorMotion::kWalking));

TEST(SkeletonFitter, NoAllocationPerFrameAfterWarmUp) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  ActorFrame frame;
  actor.Pose(ActorMotion::kWalking, 0.0, &frame);
  std::vector<Vec3d> points = frame.markers_mm;
  points.reserve(64);
  for (int i = 0; i < 5; ++i) fitter.Fit(points, static_cast<uint64_t>(i));
  const long before = testing::g_allocations.load();
  for (int i = 5; i < 40; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
    std::copy(frame.markers_mm.begin(), frame.markers_mm.end(), points.begin());
    fitter.Fit(points, static_cast<uint64_t>(i));
  }
  // ActorFrame::Pose builds label strings: count only the fitter by subtracting a dry run.
  const long with_pose = testing::g_allocations.load() - before;
  const long before_dry = testing::g_allocations.load();
  for (int i = 5; i < 40; ++i) actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
  const long pose_only = testing::g_allocations.load() - before_dry;
  EXPECT_EQ(with_pose - pose_only, 0);
}

TEST(SkeletonFitter, DistractorsAndGhostsDoNotChangeTheLabels) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> box(-900.0, 900.0);
  ActorFrame frame;
  int complete = 0;
  for (int i = 0; i < 40; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
    AddNoise(frame.markers_mm, 0.3, rng);
    // Ghosts far from the actor's limbs (beyond 2 m): shells must ignore them.
    for (int g = 0; g < 8; ++g) frame.markers_mm.push_back(Vec3d(box(rng), 2500.0 + box(rng), 1000.0 + box(rng)));
    const SkeletonFit& fit = fitter.Fit(frame.markers_mm, static_cast<uint64_t>(i));
    complete += fit.skeleton.IsComplete();
    ExpectRightLabels(fit, frame, "frame " + std::to_string(i));
  }
  EXPECT_EQ(complete, 40);
}

ModelRecognizerOptions NoCoasting() {
  ModelRecognizerOptions options;
  options.coast_frames = 0;
  return options;
}

TEST(SkeletonFitter, NoBodyModelSendsTheLastValidSkeleton) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config(), NoCoasting());
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  const Skeleton valid = fitter.Fit(frame.markers_mm, 0).skeleton;
  ASSERT_TRUE(valid.IsComplete());
  // Remove every vest marker but two: no body model.
  std::vector<Vec3d> points;
  for (size_t i = 0; i < frame.markers_mm.size(); ++i)
    if (!frame.labels[i].starts_with("vest/") || frame.labels[i] == "vest/sacrum" || frame.labels[i] == "vest/back")
      points.push_back(frame.markers_mm[i] + Vec3d(100, 0, 0));
  const SkeletonFit& fit = fitter.Fit(points, 1);
  EXPECT_EQ(fit.status, FitStatus::kNoBodyModel);
  EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kLWrist) - *valid.Get(Joint::kLWrist)), 1e-6)
      << "the last valid skeleton, not one from this frame's markers";
  EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLWrist)], -1) << "its points are not this frame's";
  // Before any valid skeleton: an empty one.
  SkeletonFitter fresh(actor.Models(), actor.Config(), NoCoasting());
  EXPECT_EQ(fresh.Fit(points, 0).skeleton.NumSet(), 0u);
}

// Rotates the whole actor about the horizontal axis through its feet (a lean).
std::vector<Vec3d> Leaned(const ActorFrame& frame, double degrees) {
  const Mat3d r = Rigid3::RotationFromAxisAngle(Vec3d(0, 1, 0) * (degrees * std::numbers::pi / 180.0));
  const Vec3d pivot = frame.world_from_vest.translation - Vec3d(0, 0, 1000);
  std::vector<Vec3d> points;
  for (const Vec3d& p : frame.markers_mm) points.push_back(pivot + r * (p - pivot));
  return points;
}

TEST(SkeletonFitter, ABodyModelFoundTiltedBeyondTheLimitIsRejected) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  EXPECT_EQ(fitter.Fit(Leaned(frame, 55.0), 0).status, FitStatus::kFitted);
  // Frames apart (not the torso of the last frames): judged by the tilt rule.
  EXPECT_EQ(fitter.Fit(Leaned(frame, 65.0), 10).status, FitStatus::kBodyTilted);
  MocapConfig tolerant = actor.Config();
  tolerant.tilt_max_deg = 70.0;
  fitter.SetConfig(tolerant);
  EXPECT_EQ(fitter.Fit(Leaned(frame, 65.0), 20).status, FitStatus::kFitted);
}

// Issue 14: a trunk that bends over frame by frame (a hockey shot) stays the actor's trunk past
// the thesis' tilt limit; only a torso found afresh is judged by it.
TEST(SkeletonFitter, ATorsoFollowedFrameByFrameBendsPastTheTiltLimit) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  uint64_t f = 0;
  for (double lean = 0.0; lean <= 100.0; lean += 5.0, ++f) {
    const SkeletonFit& fit = fitter.Fit(Leaned(frame, lean), f);
    ASSERT_EQ(fit.status, FitStatus::kFitted) << lean << " deg";
    EXPECT_EQ(fit.body_followed, f > 0) << lean << " deg";
  }
  // The same lean after a gap is a fresh recognition: refused.
  EXPECT_EQ(fitter.Fit(Leaned(frame, 100.0), f + 10).status, FitStatus::kBodyTilted);
  // And after Reset (a new take).
  fitter.Reset();
  EXPECT_EQ(fitter.Fit(Leaned(frame, 100.0), f + 11).status, FitStatus::kBodyTilted);
}

// A torso refused by the tilt rule is not tracked into the next frame: the stray markers that
// made it would be followed again while the actor's real vest stands elsewhere.
TEST(SkeletonFitter, ATorsoRefusedByTheTiltRuleIsSearchedAfreshNextFrame) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  const std::vector<Vec3d> leaned = Leaned(frame, 65.0);
  ASSERT_EQ(fitter.Fit(leaned, 10).status, FitStatus::kBodyTilted);
  // Next frame: the leaned vest with one marker hidden (enough to be tracked), and the actor
  // upright 2 m away with every marker.
  std::vector<Vec3d> points;
  const int32_t hidden = PointOf(frame, "vest/" + actor.Models()[1].marker_names[1]);
  ASSERT_GE(hidden, 0);
  for (size_t i = 0; i < leaned.size(); ++i)
    if (static_cast<int32_t>(i) != hidden && frame.labels[i].starts_with("vest/")) points.push_back(leaned[i]);
  const Vec3d shift(2000.0, 0.0, 0.0);
  for (const Vec3d& p : frame.markers_mm) points.push_back(p + shift);
  const SkeletonFit& fit = fitter.Fit(points, 11);
  ASSERT_EQ(fit.status, FitStatus::kFitted);
  EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kLShoulder) - (*frame.truth.Get(Joint::kLShoulder) + shift)), 3.0);
}

// A SetConfig whose allocation fails leaves the fitter as it was: once it kept the new history
// depth without its queue.
TEST(SkeletonFitter, AFailedSetConfigChangesNothing) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  ASSERT_EQ(fitter.Fit(frame.markers_mm, 0).status, FitStatus::kFitted);
  MocapConfig deeper = actor.Config();
  deeper.history_depth = 50000;  // megabytes of queue
  deeper.tilt_max_deg = 30.0;
  testing::g_fail_allocations_from_bytes = 1 << 20;
  EXPECT_THROW(fitter.SetConfig(deeper), std::bad_alloc);
  testing::g_fail_allocations_from_bytes = ~std::size_t{0};
  EXPECT_EQ(fitter.config().history_depth, actor.Config().history_depth);
  EXPECT_EQ(fitter.config().tilt_max_deg, actor.Config().tilt_max_deg);
  EXPECT_EQ(fitter.Fit(frame.markers_mm, 1).status, FitStatus::kFitted);
  // Beyond the limit, refused by name before anything is allocated.
  deeper.history_depth = 8'000'000;
  try {
    fitter.SetConfig(deeper);
    ADD_FAILURE() << "a depth of 8 million was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("history.depth = 8000000: must be from -1 to 100000 frames"), std::string::npos)
        << e.what();
  }
  deeper.history_depth = 50000;
  fitter.SetConfig(deeper);
  EXPECT_EQ(fitter.config().history_depth, 50000);
}

TEST(SkeletonFitter, AShortlyHiddenVestCoastsOnItsPredictedPose) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  ActorFrame frame;
  const int coast = ModelRecognizerOptions{}.coast_frames;
  for (int i = 0; i < 2 + coast + 1; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
    std::vector<Vec3d> points;
    const bool vest_hidden = i >= 2;
    for (size_t k = 0; k < frame.markers_mm.size(); ++k)
      if (!(vest_hidden && frame.labels[k].starts_with("vest/"))) points.push_back(frame.markers_mm[k]);
    const SkeletonFit& fit = fitter.Fit(points, static_cast<uint64_t>(i));
    if (i < 2) {
      EXPECT_FALSE(fit.body_predicted);
    } else if (i < 2 + coast) {
      EXPECT_EQ(fit.status, FitStatus::kFitted) << i;
      EXPECT_TRUE(fit.body_predicted) << i;
      // Walking at 700 mm/s: the predicted hips follow the actor (constant velocity).
      EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kLHip) - *frame.truth.Get(Joint::kLHip)), 5.0) << i;
      EXPECT_TRUE(fit.skeleton.IsSet(Joint::kLWrist)) << i;
    } else {
      EXPECT_EQ(fit.status, FitStatus::kNoBodyModel) << "beyond the coasting frames";
    }
  }
}

TEST(SkeletonFitter, ACapFoundOffTheShouldersIsNoHead) {
  // The cap hidden, and three points of its shape in front of the feet (in a take's first frame a
  // heel, an ankle and a toe made the cap of a child whose cap showed two markers): no head, and
  // those points stay free for the limbs; the cap on the shoulders is the head again.
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  std::vector<Vec3d> points;
  std::vector<Vec3d> cap;
  for (size_t k = 0; k < frame.markers_mm.size(); ++k) {
    if (frame.labels[k].starts_with("head/")) cap.push_back(frame.markers_mm[k]);
    else points.push_back(frame.markers_mm[k]);
  }
  ASSERT_EQ(cap.size(), 4u);
  const Vec3d down = -actor.Config().world_up * 1400.0 + frame.world_from_vest.rotation[2] * 400.0;
  for (size_t m = 0; m < 3; ++m) points.push_back(cap[m] + down);
  const SkeletonFit& fit = fitter.Fit(points, 0);
  EXPECT_EQ(fit.status, FitStatus::kFitted);
  EXPECT_FALSE(fit.skeleton.IsSet(Joint::kSkullbase));
  EXPECT_FALSE(fitter.matches()[0].HasPose());  // models: head, vest
  std::vector<Vec3d> with_cap = points;
  for (const Vec3d& m : cap) with_cap.push_back(m);
  const SkeletonFit& next = fitter.Fit(with_cap, 1);
  ASSERT_TRUE(next.skeleton.IsSet(Joint::kSkullbase));
  const Vec3d shoulders = 0.5 * (*next.skeleton.Get(Joint::kLShoulder) + *next.skeleton.Get(Joint::kRShoulder));
  EXPECT_GT(glm::dot(*next.skeleton.Get(Joint::kSkullbase) - shoulders, actor.Config().world_up), 0.0);
}

// A head turned against the chest by more than a neck turns it, from where the static had it, is
// one of the two matched front to back: with the head's relation taught, the cap turned round
// (180 degrees about up, where it was) is no head; turned 60 degrees (looking aside) it is.
TEST(SkeletonFitter, AHeadTurnedRoundAgainstTheChestIsNoHead) {
  const SyntheticActor actor;
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  MocapConfig config = actor.Config();
  {
    SkeletonFitter teacher(actor.Models(), config);
    teacher.Fit(frame.markers_mm, 0);
    const auto& m = teacher.matches();  // models: head, vest
    ASSERT_TRUE(m[0].found && m[1].found);
    config.head_relation = true;
    config.head_in_chest_deg =
        fitting::EulerXyzDegFromRotation(glm::transpose(m[1].world_from_model.rotation) * m[0].world_from_model.rotation);
  }
  auto with_cap_turned = [&](double deg) {
    std::vector<Vec3d> points = frame.markers_mm;
    Vec3d centre(0.0);
    int cap = 0;
    for (size_t k = 0; k < points.size(); ++k)
      if (frame.labels[k].starts_with("head/")) centre += points[k], ++cap;
    centre /= cap;
    const Mat3d turn = Rigid3::RotationFromAxisAngle(glm::normalize(config.world_up) * (deg * 3.141592653589793 / 180.0));
    for (size_t k = 0; k < points.size(); ++k)
      if (frame.labels[k].starts_with("head/")) points[k] = centre + turn * (points[k] - centre);
    return points;
  };
  for (const bool taught : {true, false}) {
    MocapConfig c = config;
    c.head_relation = taught;
    SkeletonFitter fitter(actor.Models(), c, NoCoasting());
    const SkeletonFit& round = fitter.Fit(with_cap_turned(180.0), 0);
    EXPECT_EQ(round.status, FitStatus::kFitted);
    EXPECT_EQ(fitter.matches()[0].HasPose(), !taught) << "taught " << taught;
    EXPECT_EQ(round.skeleton.IsSet(Joint::kSkullbase), !taught) << "taught " << taught;
    EXPECT_TRUE(round.skeleton.IsSet(Joint::kLWrist));
    const SkeletonFit& aside = fitter.Fit(with_cap_turned(60.0), 1);
    EXPECT_TRUE(fitter.matches()[0].HasPose()) << "taught " << taught;
    EXPECT_TRUE(aside.skeleton.IsSet(Joint::kSkullbase)) << "taught " << taught;
  }
}

// A leg whose thigh grew while it was hidden (hip centres that slid with the clothing) lies beyond
// the shell its learned range gives, and the range only learns from a leg that is found: lost, the
// thigh's shell widens until the leg is found again, within a few frames of its markers' return.
TEST(SkeletonFitter, ALegLostWhileItsThighGrewIsFoundAgain) {
  const SyntheticActor actor;
  const MocapConfig config = actor.Config();
  SkeletonFitter fitter(actor.Models(), config, NoCoasting());
  ActorFrame frame;
  const double longer_mm = 1.8 * config.LegTolerances()[0];
  int found_again_at = -1;
  for (int i = 0; i < 20; ++i) {
    actor.Pose(ActorMotion::kStanding, i / 100.0, &frame);
    std::vector<Vec3d> points = frame.markers_mm;
    const size_t knee = static_cast<size_t>(PointOf(frame, "r_knee"));
    const Vec3d down = glm::normalize(points[knee] - *frame.truth.Get(Joint::kRHip));
    for (const char* label : {"r_knee", "r_ankle", "r_metatarsal"}) {
      Vec3d& p = points[static_cast<size_t>(PointOf(frame, label))];
      if (i >= 6 && i < 9) p = Vec3d(9000.0);      // hidden for three frames
      else if (i >= 9) p += longer_mm * down;       // back, the thigh 1.8 tolerances longer
    }
    const SkeletonFit& fit = fitter.Fit(points, static_cast<uint64_t>(i));
    ASSERT_EQ(fit.status, FitStatus::kFitted) << i;
    const bool knee_found = fit.point_of_joint[static_cast<size_t>(Joint::kRKnee)] == static_cast<int32_t>(knee);
    if (i < 6) EXPECT_TRUE(knee_found) << i;
    if (i >= 9 && knee_found && found_again_at < 0) found_again_at = i;
    if (found_again_at >= 0) {
      EXPECT_TRUE(knee_found) << "held from frame " << found_again_at << ", frame " << i;
      EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kRAnkle)], PointOf(frame, "r_ankle")) << i;
    }
  }
  ASSERT_GE(found_again_at, 9) << "never found again";
  EXPECT_LE(found_again_at, 11);
}

TEST(SkeletonFitter, WithoutTheHeadModelThePastHeadIsUsed) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config(), NoCoasting());
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  const Vec3d head = *fitter.Fit(frame.markers_mm, 0).skeleton.Get(Joint::kSkullbase);
  std::vector<Vec3d> no_cap;
  for (size_t i = 0; i < frame.markers_mm.size(); ++i)
    if (!frame.labels[i].starts_with("head/")) no_cap.push_back(frame.markers_mm[i]);
  const SkeletonFit& fit = fitter.Fit(no_cap, 1);
  EXPECT_EQ(fit.status, FitStatus::kFitted);
  EXPECT_TRUE(fit.head_from_past);
  EXPECT_EQ(glm::length(*fit.skeleton.Get(Joint::kSkullbase) - head), 0.0);
  EXPECT_TRUE(fit.skeleton.IsSet(Joint::kLWrist));
}

TEST(SkeletonFitter, TheHistoryDropsJointsThatJumpAndDepthZeroDisablesIt) {
  const SyntheticActor actor;
  MocapConfig config = actor.Config();
  config.history_depth = 5;
  SkeletonFitter fitter(actor.Models(), config);
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  fitter.Fit(frame.markers_mm, 0);
  // The whole actor 400 mm further in one frame: more than any class allows in one frame.
  std::vector<Vec3d> moved = frame.markers_mm;
  for (Vec3d& p : moved) p += Vec3d(400, 0, 0);
  const SkeletonFit& fit = fitter.Fit(moved, 1);
  EXPECT_EQ(fit.history_dropped, static_cast<int>(kNumJoints));
  config.history_depth = 0;
  SkeletonFitter without(actor.Models(), config);
  without.Fit(frame.markers_mm, 0);
  EXPECT_EQ(without.Fit(moved, 1).history_dropped, 0);
  EXPECT_TRUE(without.last().skeleton.IsComplete());
}

// Issue 14: flexion changes the distance between leg markers beyond the static's tolerance (a
// child's knee-ankle distance shrinks by 30 mm in swing). The fitter learns the segment's range
// from the take while it follows the marker; a fitter that meets the same frame cold does not.
TEST(SkeletonFitter, ALegSegmentThatShrinksGraduallyKeepsItsMarkers) {
  const SyntheticActor actor;
  const MocapConfig config = actor.Config();
  const double tolerance = config.LegTolerances()[1];
  const double shrink_mm = 1.6 * tolerance;  // beyond the shell, within the learnable range
  SkeletonFitter fitter(actor.Models(), config);
  ActorFrame frame;
  std::vector<Vec3d> points;
  auto shrunk = [&](int f) {
    actor.Pose(ActorMotion::kStanding, 0.0, &frame);
    const double amount = shrink_mm * std::min(f, 40) / 40.0;
    const Vec3d knee = frame.markers_mm[static_cast<size_t>(PointOf(frame, "l_knee"))];
    const Vec3d ankle = frame.markers_mm[static_cast<size_t>(PointOf(frame, "l_ankle"))];
    const Vec3d shift = glm::normalize(knee - ankle) * amount;  // the foot comes along
    points = frame.markers_mm;
    for (const char* label : {"l_ankle", "l_metatarsal"}) points[static_cast<size_t>(PointOf(frame, label))] += shift;
  };
  for (int f = 0; f < 60; ++f) {
    shrunk(f);
    const SkeletonFit& fit = fitter.Fit(points, static_cast<uint64_t>(f));
    ASSERT_EQ(fit.status, FitStatus::kFitted) << f;
    EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLAnkle)], PointOf(frame, "l_ankle")) << "frame " << f;
    EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLMetatarsal)], PointOf(frame, "l_metatarsal")) << f;
  }
  SkeletonFitter cold(actor.Models(), config);
  EXPECT_NE(cold.Fit(points, 0).point_of_joint[static_cast<size_t>(Joint::kLAnkle)], PointOf(frame, "l_ankle"));
  // Reset forgets what the take taught: the next take starts from the static's lengths.
  fitter.Reset();
  EXPECT_NE(fitter.Fit(points, 100).point_of_joint[static_cast<size_t>(Joint::kLAnkle)], PointOf(frame, "l_ankle"));
}

// A second marker on the elbow band (the thesis' bands carry five): continuity keeps the elbow
// on the marker it had, the thesis' rule alone jumps to whichever lies farther from the body.
// Both markers fit the arm's segments alike: they lie on the circle about the shoulder-wrist axis
// through the elbow marker (a chain that fits the segments better is chosen before the rule).
TEST(SkeletonFitter, ContinuityKeepsTheElbowOnItsBandMarker) {
  const SyntheticActor actor;
  for (bool continuity : {true, false}) {
    MocapConfig config = actor.Config();
    config.prefer_continuity = continuity;
    config.vest_filter_radius_mm = 0.0;
    SkeletonFitter fitter(actor.Models(), config);
    ActorFrame frame;
    actor.Pose(ActorMotion::kStanding, 0.0, &frame);
    const int32_t elbow = PointOf(frame, "l_elbow");
    const Vec3d elbow_mm = frame.markers_mm[static_cast<size_t>(elbow)];
    const Vec3d shoulder = *fitter.Fit(frame.markers_mm, 0).skeleton.Get(Joint::kLShoulder);
    fitter.Reset();
    const Vec3d wrist = frame.markers_mm[static_cast<size_t>(PointOf(frame, "l_wrist"))];
    const Vec3d axis = glm::normalize(wrist - shoulder);
    const Vec3d radial = (elbow_mm - shoulder) - axis * glm::dot(elbow_mm - shoulder, axis);
    const Vec3d left = frame.world_from_vest.rotation[0];
    // Turned about the axis by an arc of `mm`, outwards (away from the body).
    auto outwards = [&](double mm) {
      const double angle = mm / glm::length(radial);
      const Vec3d a = shoulder + Rigid3::RotationFromAxisAngle(axis * angle) * (elbow_mm - shoulder);
      const Vec3d b = shoulder + Rigid3::RotationFromAxisAngle(axis * -angle) * (elbow_mm - shoulder);
      return glm::dot(a - elbow_mm, left) > glm::dot(b - elbow_mm, left) ? a : b;
    };
    std::vector<Vec3d> points = frame.markers_mm;
    // Frame 0: the band marker lies 25 mm outside the elbow marker: the rule picks it.
    points.push_back(outwards(25.0));
    const int32_t band = static_cast<int32_t>(points.size() - 1);
    EXPECT_EQ(fitter.Fit(points, 0).point_of_joint[static_cast<size_t>(Joint::kLElbow)], band);
    // Frame 1: the band marker barely moved; the elbow marker slid outwards past it.
    points[static_cast<size_t>(band)] = outwards(22.0);
    points[static_cast<size_t>(elbow)] = outwards(60.0);
    const int32_t chosen = fitter.Fit(points, 1).point_of_joint[static_cast<size_t>(Joint::kLElbow)];
    EXPECT_EQ(chosen, continuity ? band : elbow) << (continuity ? "with" : "without") << " continuity";
  }
}

// A finger marker a hand's length beyond the wrist, inside the elbow's shell and farther from the
// spine: the thesis' rule alone takes it; the chain whose segments fit the arm better is the arm.
TEST(SkeletonFitter, AFingerMarkerInTheElbowsShellIsNotTheWrist) {
  const SyntheticActor actor;
  const MocapConfig config = actor.Config();
  SkeletonFitter fitter(actor.Models(), config);
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  const int32_t wrist = PointOf(frame, "l_wrist");
  const Vec3d wrist_mm = frame.markers_mm[static_cast<size_t>(wrist)];
  const Vec3d elbow_mm = frame.markers_mm[static_cast<size_t>(PointOf(frame, "l_elbow"))];
  const Vec3d left = frame.world_from_vest.rotation[0];
  std::vector<Vec3d> points = frame.markers_mm;
  points.push_back(wrist_mm + 0.6 * config.ArmTolerances()[1] * glm::normalize(wrist_mm - elbow_mm) + 10.0 * left);
  EXPECT_EQ(fitter.Fit(points, 0).point_of_joint[static_cast<size_t>(Joint::kLWrist)], wrist);
}

// A 60 mm two-marker band on the left wrist of a posed actor, running front to back (vest Z),
// centred on the frame's wrist marker: its front and back markers.
std::array<Vec3d, 2> LeftWristBand60(const ActorFrame& frame) {
  const Vec3d centre = frame.markers_mm[static_cast<size_t>(PointOf(frame, "l_wrist"))];
  const Vec3d across = 30.0 * frame.world_from_vest.rotation[2];
  return {centre + across, centre - across};
}

// A two-marker wrist band: the wrist joint is one of its markers, the same one from frame to
// frame whichever the chain finds; with that one hidden, where the other and the band put it
// (predicted). The other marker is the band partner wherever it is seen. Moving between the
// centre and a marker, or between the markers, moved the wrist by half or all of the band.
TEST(SkeletonFitter, TheWristOfATwoMarkerBandIsTheSameOneOfItsMarkersEveryFrame) {
  const SyntheticActor actor;
  MocapConfig config = actor.Config();
  config.left.wrist_band_mm = 60.0;
  SkeletonFitter fitter(actor.Models(), config);
  ActorFrame frame;
  int followed = -1;  // 0: the front marker, 1: the back one
  for (int i = 0; i < 12; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 100.0, &frame);
    const int32_t wrist = PointOf(frame, "l_wrist");
    const std::array<Vec3d, 2> marker_mm = LeftWristBand60(frame);
    std::vector<Vec3d> points = frame.markers_mm;
    const bool hidden[2] = {i % 4 == 1, i % 4 == 3};  // front, back
    points[static_cast<size_t>(wrist)] = hidden[0] ? Vec3d(9000) : marker_mm[0];
    const int32_t point_of[2] = {wrist, static_cast<int32_t>(points.size())};
    if (!hidden[1]) points.push_back(marker_mm[1]);
    const SkeletonFit& fit = fitter.Fit(points, static_cast<uint64_t>(i));
    ASSERT_TRUE(fit.skeleton.IsSet(Joint::kLWrist)) << i;
    const Vec3d joint = *fit.skeleton.Get(Joint::kLWrist);
    if (followed < 0) followed = glm::length(joint - marker_mm[0]) < glm::length(joint - marker_mm[1]) ? 0 : 1;
    const int other = 1 - followed;
    EXPECT_LT(glm::length(joint - marker_mm[followed]), 1.5) << "the followed marker, frame " << i;
    EXPECT_EQ(fit.predicted[static_cast<size_t>(Joint::kLWrist)], hidden[followed]) << "frame " << i;
    EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLWrist)], hidden[followed] ? -1 : point_of[followed])
        << "frame " << i;
    EXPECT_EQ(fit.wrist_band_partner[0], hidden[other] ? -1 : point_of[other]) << "frame " << i;
  }
  // Without the band setting the wrist is the marker itself (30 mm off the centre).
  SkeletonFitter single(actor.Models(), actor.Config());
  actor.Pose(ActorMotion::kWalking, 0.0, &frame);
  std::vector<Vec3d> points = frame.markers_mm;
  const int32_t wrist = PointOf(frame, "l_wrist");
  points[static_cast<size_t>(wrist)] += 30.0 * frame.world_from_vest.rotation[2];
  EXPECT_NEAR(glm::length(*single.Fit(points, 0).skeleton.Get(Joint::kLWrist) - frame.markers_mm[static_cast<size_t>(wrist)]),
              30.0, 1e-6);
}

// A band strapped across the forearm turns with it as the arm swings. With its followed marker
// hidden for a frame, the wrist is where the seen marker and the forearm's turn put it, not where
// shifting the band along with the seen marker puts it (up to 3 mm and more off here, as on real walks).
TEST(SkeletonFitter, AHiddenBandMarkerTurnsWithTheForearm) {
  const SyntheticActor actor;
  MocapConfig config = actor.Config();
  config.left.wrist_band_mm = 60.0;
  SkeletonFitter fitter(actor.Models(), config);
  ActorFrame frame;
  int followed = -1;  // 0: the first marker, 1: the second
  std::array<Vec3d, 2> last_mm{};
  int checked = 0;
  double largest_shifted_off_mm = 0.0;
  for (int i = 0; i < 24; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 30.0, &frame);
    const int32_t wrist = PointOf(frame, "l_wrist");
    const Vec3d wrist_mm = frame.markers_mm[static_cast<size_t>(wrist)];
    const Vec3d forearm = glm::normalize(wrist_mm - frame.markers_mm[static_cast<size_t>(PointOf(frame, "l_elbow"))]);
    // Across the forearm, in the plane the arm swings in.
    const Vec3d across = 30.0 * glm::normalize(glm::cross(forearm, frame.world_from_vest.rotation[0]));
    const std::array<Vec3d, 2> marker_mm{wrist_mm + across, wrist_mm - across};
    const bool hide_followed = followed >= 0 && i % 4 == 2;
    std::vector<Vec3d> points = frame.markers_mm;
    points[static_cast<size_t>(wrist)] = hide_followed && followed == 0 ? Vec3d(9000) : marker_mm[0];
    points.push_back(hide_followed && followed == 1 ? Vec3d(9000) : marker_mm[1]);
    const SkeletonFit& fit = fitter.Fit(points, static_cast<uint64_t>(i));
    ASSERT_TRUE(fit.skeleton.IsSet(Joint::kLWrist)) << i;
    const Vec3d joint = *fit.skeleton.Get(Joint::kLWrist);
    if (followed < 0) followed = glm::length(joint - marker_mm[0]) < glm::length(joint - marker_mm[1]) ? 0 : 1;
    if (hide_followed) {
      const int other = 1 - followed;
      const Vec3d shifted = marker_mm[other] + (last_mm[followed] - last_mm[other]);
      largest_shifted_off_mm = std::max(largest_shifted_off_mm, glm::length(shifted - marker_mm[followed]));
      EXPECT_TRUE(fit.predicted[static_cast<size_t>(Joint::kLWrist)]) << "frame " << i;
      EXPECT_LT(glm::length(joint - marker_mm[followed]), 1.0) << "frame " << i;
      ++checked;
    }
    last_mm = marker_mm;
  }
  EXPECT_GE(checked, 5);
  EXPECT_GT(largest_shifted_off_mm, 3.0) << "the arm swings too little to tell";
}

TEST(SkeletonFitter, AStrayPointBesideAHiddenBandMarkerIsNotTheWrist) {
  // A 60 mm band followed for 6 frames; then its followed marker and the elbow hide and a ghost
  // lies 28 mm beyond the marker along the band. The arm's chain, from the elbow's stand-in,
  // takes the ghost for the wrist; the band's other marker, seen where the band puts it, says
  // the ghost is none of the band's: the wrist is where the band puts its followed marker
  // (predicted), not the ghost.
  const SyntheticActor actor;
  MocapConfig config = actor.Config();
  config.left.wrist_band_mm = 60.0;
  SkeletonFitter fitter(actor.Models(), config);
  ActorFrame frame;
  int followed = -1;  // 0: the front marker, 1: the back one
  for (int i = 0; i < 8; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 100.0, &frame);
    const int32_t wrist = PointOf(frame, "l_wrist");
    const std::array<Vec3d, 2> marker_mm = LeftWristBand60(frame);
    std::vector<Vec3d> points = frame.markers_mm;
    points[static_cast<size_t>(wrist)] = marker_mm[0];
    points.push_back(marker_mm[1]);
    const bool ghost_frame = i == 6;
    int32_t ghost = -1;
    if (ghost_frame) {
      // The followed marker hidden; the ghost 28 mm beyond it along the band (88 mm from the other).
      const size_t hidden = followed == 0 ? static_cast<size_t>(wrist) : points.size() - 1;
      const Vec3d ghost_mm = marker_mm[followed] + 28.0 * glm::normalize(marker_mm[followed] - marker_mm[1 - followed]);
      points[hidden] = ghost_mm;  // the hidden marker's slot holds the ghost
      ghost = static_cast<int32_t>(hidden);
      points[static_cast<size_t>(PointOf(frame, "l_elbow"))] = Vec3d(9000);  // the elbow hidden too
    }
    const SkeletonFit& fit = fitter.Fit(points, static_cast<uint64_t>(i));
    ASSERT_TRUE(fit.skeleton.IsSet(Joint::kLWrist)) << i;
    const Vec3d joint = *fit.skeleton.Get(Joint::kLWrist);
    if (followed < 0) followed = glm::length(joint - marker_mm[0]) < glm::length(joint - marker_mm[1]) ? 0 : 1;
    if (!ghost_frame) continue;
    EXPECT_NE(fit.point_of_joint[static_cast<size_t>(Joint::kLWrist)], ghost);
    EXPECT_TRUE(fit.predicted[static_cast<size_t>(Joint::kLWrist)]);
    EXPECT_LT(glm::length(joint - marker_mm[followed]), 10.0);
  }
}

// A hand held against the thigh, both band markers hidden: the thigh marker in the elbow's shell
// is taken for the wrist, and continuity and the history would keep it. Once the band's two
// markers are seen beside each other, the band wins, and the history does not drop the wrist's
// move back onto it (hockey_wrist_shot_009: the right wrist on RTHI for the whole take).
TEST(SkeletonFitter, ABandSeenWithItsPartnerWinsOverAFollowedMarkerThatNeverHadOne) {
  const SyntheticActor actor;
  MocapConfig config = actor.Config();
  config.left.wrist_band_mm = 60.0;
  SkeletonFitter fitter(actor.Models(), config);
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  const int32_t wrist = PointOf(frame, "l_wrist");
  const Vec3d elbow = frame.markers_mm[static_cast<size_t>(PointOf(frame, "l_elbow"))];
  const Vec3d centre = frame.markers_mm[static_cast<size_t>(wrist)];
  const Vec3d across = 30.0 * frame.world_from_vest.rotation[2];
  // The thigh marker: the wrist turned 60 degrees about the elbow, forwards (in the elbow's shell,
  // a forearm's length from the band).
  const Vec3d thigh = elbow + Rigid3::RotationFromAxisAngle(frame.world_from_vest.rotation[0] * (std::numbers::pi / 3.0)) *
                                  (centre - elbow);
  for (int f = 0; f < 8; ++f) {
    std::vector<Vec3d> points = frame.markers_mm;
    points[static_cast<size_t>(wrist)] = f < 2 ? Vec3d(9000) : centre + across;  // front marker
    points.push_back(thigh);
    const int32_t thigh_point = static_cast<int32_t>(points.size() - 1);
    if (f >= 2) points.push_back(centre - across);  // back marker
    const SkeletonFit& fit = fitter.Fit(points, static_cast<uint64_t>(f));
    ASSERT_EQ(fit.status, FitStatus::kFitted) << f;
    if (f < 2) {
      EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLWrist)], thigh_point) << "the only candidate, frame " << f;
      continue;
    }
    ASSERT_TRUE(fit.skeleton.IsSet(Joint::kLWrist)) << "not dropped as a jump, frame " << f;
    const Vec3d joint = *fit.skeleton.Get(Joint::kLWrist);
    EXPECT_LT(std::min(glm::length(joint - (centre + across)), glm::length(joint - (centre - across))), 1.5)
        << "a band marker, frame " << f;
    EXPECT_GE(fit.wrist_band_partner[0], 0) << f;
  }
}

// Two torso models (SYSTEM.md §10): the chest bends over the pelvis, the skeleton follows.
// The synthetic actor's vest cut in two torso models: the chest (above 150 mm in the vest's frame)
// and the pelvis (the sacrum and the two hips), both in the vest's frame; the config names them.
struct TwoTorsoActor {
  SyntheticActor actor;
  RigidModel vest = actor.Models()[1];
  RigidModel chest{"chest", {}, 6.0, -1, {}}, pelvis{"pelvis", {}, 6.0, 0, {}};
  MocapConfig config = actor.Config();
  TwoTorsoActor() {
    for (size_t i = 0; i < vest.markers_mm.size(); ++i) {
      RigidModel& part = vest.markers_mm[i].y > 150.0 ? chest : pelvis;
      part.markers_mm.push_back(vest.markers_mm[i]);
      part.marker_names.push_back(vest.marker_names[i]);
    }
    config.chest_model = "chest";
    config.pelvis_model = "pelvis";
    config.left_hip_marker = "l_hip";
    config.right_hip_marker = "r_hip";
  }
  std::vector<RigidModel> Models() const { return {actor.Models()[0], chest, pelvis}; }
};

TEST(SkeletonFitter, TwoTorsoModelsLetTheSpineBend) {
  const TwoTorsoActor torso;
  const SyntheticActor& actor = torso.actor;
  const RigidModel& vest = torso.vest;
  const RigidModel& pelvis = torso.pelvis;
  ASSERT_EQ(pelvis.markers_mm.size(), 3u);  // sacrum and the two hips
  SkeletonFitter fitter(torso.Models(), torso.config);
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  ASSERT_TRUE(fitter.Fit(frame.markers_mm, 0).skeleton.IsComplete());
  // Bend the upper body (cap, chest markers, arms) 20 degrees forward about the pelvis' X axis.
  const Vec3d pivot = frame.world_from_vest * Vec3d(0, 150, 0);
  const Mat3d bend = Rigid3::RotationFromAxisAngle(frame.world_from_vest.rotation[0] * (20.0 * std::numbers::pi / 180));
  std::vector<Vec3d> bent = frame.markers_mm;
  for (size_t i = 0; i < bent.size(); ++i) {
    const std::string& label = frame.labels[i];
    const bool upper = label.starts_with("head/") || label.ends_with("elbow") || label.ends_with("wrist") ||
                       (label.starts_with("vest/") && vest.markers_mm[static_cast<size_t>(vest.MarkerIndex(label.substr(5)))].y > 150.0);
    if (upper) bent[i] = pivot + bend * (bent[i] - pivot);
  }
  const SkeletonFit& fit = fitter.Fit(bent, 100);  // much later: the history allows the move
  ASSERT_EQ(fit.status, FitStatus::kFitted);
  EXPECT_TRUE(fit.skeleton.IsComplete()) << fit.skeleton.NumSet();
  const Vec3d expected_vc7 = pivot + bend * (0.5 * (*frame.truth.Get(Joint::kLShoulder) + *frame.truth.Get(Joint::kRShoulder)) - pivot);
  EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kVc7) - expected_vc7), 1e-6);
  EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLWrist)], PointOf(frame, "l_wrist"));
  EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kLHip) - *frame.truth.Get(Joint::kLHip)), 1e-6);
  // The rigid vest cannot follow: it is found from its chest markers, so its hips tilt away.
  SkeletonFitter rigid(actor.Models(), actor.Config());
  rigid.Fit(frame.markers_mm, 0);
  const SkeletonFit& rigid_fit = rigid.Fit(bent, 100);
  ASSERT_TRUE(rigid_fit.skeleton.IsSet(Joint::kLHip));
  EXPECT_GT(glm::length(*rigid_fit.skeleton.Get(Joint::kLHip) - *frame.truth.Get(Joint::kLHip)), 50.0);
}

TEST(SkeletonFitter, AChestWithoutItsPelvisCarriesItWhereTheyLastWere) {
  // The pelvis' markers all gone for longer than its track coasts: the upper body goes on (arms on
  // their markers), the pelvis where the chest last held it, flagged body_predicted; it was the
  // last valid skeleton, sent again, for every frame (hockey pants slid beyond the pelvis' layout:
  // a third of the wrist shot's frames at 10 % hidden).
  const TwoTorsoActor torso;
  const SyntheticActor& actor = torso.actor;
  const RigidModel& pelvis = torso.pelvis;
  MocapConfig config = torso.config;
  SkeletonFitter fitter(torso.Models(), config);
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  for (uint64_t f = 0; f < 5; ++f) ASSERT_EQ(fitter.Fit(frame.markers_mm, f).status, FitStatus::kFitted);
  const Vec3d left_hip = *fitter.Fit(frame.markers_mm, 5).skeleton.Get(Joint::kLHip);
  std::vector<Vec3d> without_pelvis;
  int32_t left_wrist = -1;
  for (size_t i = 0; i < frame.labels.size(); ++i) {
    const std::string& label = frame.labels[i];
    if (label.starts_with("vest/") && pelvis.MarkerIndex(label.substr(5)) >= 0) continue;
    if (label == "l_wrist") left_wrist = static_cast<int32_t>(without_pelvis.size());
    without_pelvis.push_back(frame.markers_mm[i]);
  }
  ASSERT_EQ(without_pelvis.size() + pelvis.markers_mm.size(), frame.markers_mm.size());
  for (uint64_t f = 6; f < 40; ++f) {
    const SkeletonFit& fit = fitter.Fit(without_pelvis, f);
    ASSERT_EQ(fit.status, FitStatus::kFitted) << "frame " << f;
    EXPECT_TRUE(fit.body_predicted) << "frame " << f;
    EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLWrist)], left_wrist) << "frame " << f;
    ASSERT_TRUE(fit.skeleton.IsSet(Joint::kLHip));
    EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kLHip) - left_hip), 1.0) << "frame " << f;
  }
  // Before the two were ever seen together: the static's relation (here both parts of one vest,
  // in its frame: the same pose), or nothing.
  SkeletonFitter unknown(torso.Models(), config);
  EXPECT_EQ(unknown.Fit(without_pelvis, 0).status, FitStatus::kNoBodyModel);
  config.torso_relation = true;
  SkeletonFitter from_static(torso.Models(), config);
  const SkeletonFit& first = from_static.Fit(without_pelvis, 0);
  ASSERT_EQ(first.status, FitStatus::kFitted);
  EXPECT_TRUE(first.body_predicted);
  EXPECT_EQ(first.point_of_joint[static_cast<size_t>(Joint::kLWrist)], left_wrist);
  EXPECT_LT(glm::length(*first.skeleton.Get(Joint::kLHip) - left_hip), 1.0);
}

TEST(SkeletonFitter, ACarriedPelvisIsMovedOntoTwoOfItsMarkersSeen) {
  // Carried from the static's relation (a take's first frame), the pelvis is where the static held
  // it: here 30 mm forward of this frame's and turned 8 degrees. Its two hip markers, seen as far
  // apart as the layout has them, put it where it is; one alone, a hip and the sacrum, or two at
  // another distance, do not.
  const TwoTorsoActor torso;
  const SyntheticActor& actor = torso.actor;
  const RigidModel& pelvis = torso.pelvis;
  MocapConfig config = torso.config;
  config.torso_relation = true;
  config.pelvis_in_chest_mm += Vec3d(0, 0, 30);
  config.pelvis_in_chest_deg += Vec3d(8, 0, 0);
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  auto without = [&](std::initializer_list<std::string> hidden_pelvis_markers, std::vector<Vec3d>* points) {
    points->clear();
    Vec3d hip[2];
    for (size_t i = 0; i < frame.labels.size(); ++i) {
      const std::string& label = frame.labels[i];
      if (label == "vest/l_hip") hip[0] = frame.markers_mm[i];
      if (label == "vest/r_hip") hip[1] = frame.markers_mm[i];
      bool hidden = label.starts_with("vest/") && pelvis.MarkerIndex(label.substr(5)) >= 0 &&
                    std::find(hidden_pelvis_markers.begin(), hidden_pelvis_markers.end(), label.substr(5)) !=
                        hidden_pelvis_markers.end();
      if (!hidden) points->push_back(frame.markers_mm[i]);
    }
    return std::array<Vec3d, 2>{hip[0], hip[1]};
  };
  std::string sacrum;
  for (const std::string& name : pelvis.marker_names)
    if (name != "l_hip" && name != "r_hip") sacrum = name;
  ASSERT_FALSE(sacrum.empty());
  std::vector<Vec3d> points;
  const auto hips = without({sacrum}, &points);
  SkeletonFitter fitter(torso.Models(), config);
  const SkeletonFit& fit = fitter.Fit(points, 0);
  ASSERT_EQ(fit.status, FitStatus::kFitted);
  EXPECT_TRUE(fit.body_predicted);
  EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kLHip) - hips[0]), 1e-6);
  EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kRHip) - hips[1]), 1e-6);
  // One hip marker seen: the static's relation is all there is.
  without({sacrum, "r_hip"}, &points);
  SkeletonFitter one(torso.Models(), config);
  const SkeletonFit& one_fit = one.Fit(points, 0);
  ASSERT_EQ(one_fit.status, FitStatus::kFitted);
  EXPECT_GT(glm::length(*one_fit.skeleton.Get(Joint::kLHip) - hips[0]), 20.0);
  // A hip and the sacrum seen: the turn about them would place the other hip, and is not taken.
  without({"r_hip"}, &points);
  SkeletonFitter other_pair(torso.Models(), config);
  const SkeletonFit& other_fit = other_pair.Fit(points, 0);
  ASSERT_EQ(other_fit.status, FitStatus::kFitted);
  EXPECT_GT(glm::length(*other_fit.skeleton.Get(Joint::kLHip) - hips[0]), 20.0);
  // Two points near the hips' carried places but 30 mm further apart than the layout's hips.
  without({sacrum, "l_hip", "r_hip"}, &points);
  const Vec3d across = glm::normalize(hips[1] - hips[0]);
  points.push_back(hips[0] - 15.0 * across);
  points.push_back(hips[1] + 15.0 * across);
  SkeletonFitter apart(torso.Models(), config);
  const SkeletonFit& apart_fit = apart.Fit(points, 0);
  ASSERT_EQ(apart_fit.status, FitStatus::kFitted);
  EXPECT_GT(glm::length(*apart_fit.skeleton.Get(Joint::kLHip) - hips[0]), 20.0);
}

TEST(SkeletonFitter, JointRotationsFollowTheLimbs) {
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  ActorFrame frame;
  for (int i = 0; i < 30; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
    const SkeletonFit& fit = fitter.Fit(frame.markers_mm, static_cast<uint64_t>(i));
    ASSERT_TRUE(fit.skeleton.IsComplete());
    for (size_t j = 0; j < kNumJoints; ++j) {
      ASSERT_TRUE(fit.rotations.known[j]) << JointName(static_cast<Joint>(j));
      EXPECT_TRUE(IsRotation(fit.rotations.world_from_joint[j], 1e-9));
    }
    // The root turns with the vest; the knee's local rotation is the knee's flexion angle.
    const Mat3d root = fit.rotations.world_from_joint[static_cast<size_t>(Joint::kHumanoidRoot)];
    EXPECT_LT(glm::length(root[1] - frame.world_from_vest.rotation[1]), 1e-3);
    const Vec3d hip = *frame.truth.Get(Joint::kLHip), knee = *frame.truth.Get(Joint::kLKnee);
    const Vec3d ankle = *frame.truth.Get(Joint::kLAnkle);
    const double flexion = std::acos(glm::dot(glm::normalize(knee - hip), glm::normalize(ankle - knee)));
    const Mat3d local = *fit.rotations.Local(Joint::kLKnee);
    const double angle = std::acos(std::clamp((local[0][0] + local[1][1] + local[2][2] - 1.0) / 2.0, -1.0, 1.0));
    EXPECT_NEAR(angle, flexion, 0.01) << "frame " << i;
  }
}

// A rigid plate of three markers on the left forearm near the wrist (beyond the thesis: rigid
// models on limb segments). It gives the wrist without the shell search.
TEST(SkeletonFitter, ARigidModelOnALimbGivesItsJointWithoutTheShellSearch) {
  const SyntheticActor actor;
  ActorFrame frame;
  auto plate = [](const ActorFrame& f) {
    const Vec3d elbow = *f.truth.Get(Joint::kLElbow), wrist = *f.truth.Get(Joint::kLWrist);
    const Rigid3 world_from_forearm = FrameFromMarkers(wrist, wrist + f.world_from_vest.rotation[0], elbow);
    return std::vector<Vec3d>{world_from_forearm * Vec3d(0, 30, 40), world_from_forearm * Vec3d(50, 60, 0),
                              world_from_forearm * Vec3d(-40, 45, -30)};
  };
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  const std::vector<Vec3d> plate0 = plate(frame);
  const Rigid3 world_from_plate = FrameFromMarkers(plate0[0], plate0[1], plate0[2]);
  std::vector<RigidModel> models = actor.Models();
  models.push_back(TeachModel("l_forearm", plate0, world_from_plate, {}, TeachOptions{3.0}));
  MocapConfig config = actor.Config();
  config.limb_models.push_back(
      LimbModel{"l_wrist", "l_forearm", world_from_plate.Inverse() * *frame.truth.Get(Joint::kLWrist)});
  SkeletonFitter fitter(models, config);
  for (int i = 0; i < 20; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
    std::vector<Vec3d> points;
    for (size_t k = 0; k < frame.markers_mm.size(); ++k)
      if (frame.labels[k] != "l_wrist") points.push_back(frame.markers_mm[k]);  // no wrist marker at all
    for (const Vec3d& p : plate(frame)) points.push_back(p);
    const SkeletonFit& fit = fitter.Fit(points, static_cast<uint64_t>(i));
    ASSERT_TRUE(fit.skeleton.IsSet(Joint::kLWrist)) << i;
    EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kLWrist) - *frame.truth.Get(Joint::kLWrist)), 1e-6) << i;
    EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLWrist)], -1);
    EXPECT_FALSE(fit.predicted[static_cast<size_t>(Joint::kLWrist)]);
    EXPECT_TRUE(fit.skeleton.IsComplete()) << i;
  }
  // Without the limb model the wrist is gone (no marker).
  SkeletonFitter plain(actor.Models(), actor.Config());
  actor.Pose(ActorMotion::kWalking, 0.0, &frame);
  std::vector<Vec3d> points;
  for (size_t k = 0; k < frame.markers_mm.size(); ++k)
    if (frame.labels[k] != "l_wrist") points.push_back(frame.markers_mm[k]);
  EXPECT_FALSE(plain.Fit(points, 0).skeleton.IsSet(Joint::kLWrist));
  // A limb model naming an unknown model fails clearly.
  config.limb_models[0].model = "nope";
  EXPECT_THROW(SkeletonFitter(models, config), std::invalid_argument);
}

// --- Each rule of SYSTEM.md §5 as the fitter applies it (the step functions have their own
// tests in fitting_steps_test.cc; these fail when the fitter stops calling them). ---

// The standing actor without its leg markers, one frame, no history or continuity: the scene is
// built by the test in the vest's frame (H-Anim: X left, Y up, Z forward).
struct LegScene {
  SyntheticActor actor;
  ActorFrame frame;
  std::vector<Vec3d> points;
  MocapConfig config;
  LegScene() {
    actor.Pose(ActorMotion::kStanding, 0.0, &frame);
    for (size_t k = 0; k < frame.markers_mm.size(); ++k) {
      const std::string& label = frame.labels[k];
      if (label.ends_with("knee") || label.ends_with("ankle") || label.ends_with("metatarsal")) continue;
      points.push_back(frame.markers_mm[k]);
    }
    config = actor.Config();
    config.prefer_continuity = false;
    config.history_depth = 0;
    config.leg_accuracy_mm = 15.0;
  }
  // Adds a point given in the vest frame; returns its index.
  int32_t Add(const Vec3d& in_vest) {
    points.push_back(frame.world_from_vest * in_vest);
    return static_cast<int32_t>(points.size() - 1);
  }
  // A knee with an ankle 410 mm straight below and a toe in front of it; returns the knee.
  int32_t AddLeg(const Vec3d& knee) {
    const int32_t k = Add(knee);
    Add(knee + Vec3d(0, -410, 0));
    Add(knee + Vec3d(0, -410 - 51, 141));
    return k;
  }
  const SkeletonFit& Fit(SkeletonFitter& fitter) { return fitter.Fit(points, 0); }
};

TEST(FitterRules, LegReductionDropsAKneeAboveTheHip) {
  LegScene scene;
  const int32_t knee = scene.AddLeg({147.5, -499, 120});  // under the left hip (125, -70, 120)
  scene.AddLeg({125, -70 + 426, 150});                      // above the hip, nearer the spine
  SkeletonFitter fitter(scene.actor.Models(), scene.config);
  EXPECT_EQ(scene.Fit(fitter).point_of_joint[static_cast<size_t>(Joint::kLKnee)], knee);
}

TEST(FitterRules, TheLegNearestTheSpinesExtensionIsChosen) {
  for (bool decoy_first : {true, false}) {
    LegScene scene;
    int32_t knee = -1;
    if (decoy_first) scene.AddLeg({300, -462.3, 120});  // at the left hip's length too, far out to the side
    knee = scene.AddLeg({147.5, -499, 120});
    if (!decoy_first) scene.AddLeg({300, -462.3, 120});
    SkeletonFitter fitter(scene.actor.Models(), scene.config);
    EXPECT_EQ(scene.Fit(fitter).point_of_joint[static_cast<size_t>(Joint::kLKnee)], knee) << decoy_first;
  }
}

TEST(FitterRules, TheSkullbaseIsTheHeadPositionPlusTheOffsetInTheHeadFrame) {
  const SyntheticActor actor;
  ActorFrame frame;
  actor.Pose(ActorMotion::kWaving, 0.4, &frame);  // the head nods
  MocapConfig config = actor.Config();
  config.head_offset_mm = Vec3d(10, -110, -40);
  SkeletonFitter fitter(actor.Models(), config);
  const SkeletonFit& fit = fitter.Fit(frame.markers_mm, 0);
  Vec3d centroid(0.0);
  for (size_t k = 0; k < frame.labels.size(); ++k)
    if (frame.labels[k].starts_with("head/")) centroid += frame.markers_mm[k] / 4.0;
  const Vec3d expected = centroid + frame.world_from_head.rotation * config.head_offset_mm;
  EXPECT_LT(glm::length(*fit.skeleton.Get(Joint::kSkullbase) - expected), 1e-6);
}

TEST(FitterRules, SwappedKneesAreRepaired) {
  // Hips at x = +-125, 429.6 mm to the knee. Each knee lies in the other hip's shell only: K2
  // (right of the spine) at the left hip's length, K1 (left of it) at the right hip's, 36 mm short
  // of its own: the left leg takes K2, the right leg K1 -- crossed, so the repair swaps them.
  // (Where a knee on the hip's own side is in its shell too, the fresh choice takes that one:
  // ALegChosenAfreshPassesTheSideRuleWhole.)
  for (bool each_in_both_shells : {false, true}) {
    LegScene scene;
    const int32_t k1 = each_in_both_shells ? scene.AddLeg({20, -474.4, 120}) : scene.AddLeg({60, -457.7, 120});
    const int32_t k2 = each_in_both_shells ? scene.AddLeg({-10, -477.8, 120}) : scene.AddLeg({-60, -457.7, 120});
    SkeletonFitter fitter(scene.actor.Models(), scene.config);
    const SkeletonFit& fit = scene.Fit(fitter);
    if (!each_in_both_shells) {
      EXPECT_GE(fit.legs_swapped, 1);
    }
    EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLKnee)], k1) << each_in_both_shells;
    EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kRKnee)], k2) << each_in_both_shells;
  }
}

TEST(FitterRules, AKneeInBothHipsShellsIsOneLegsOnly) {
  // K1, left of the spine, at the left hip's length exactly and within the right hip's shell
  // (11.5 mm long); K3, the right knee, only in the right hip's shell (13 mm long). Both legs'
  // best fit is K1: the left leg, which fits it better, keeps it; the right leg chooses again
  // without it and takes K3 (had it kept K1, the side rule would drop it: no right knee at all).
  LegScene scene;
  const int32_t k1 = scene.AddLeg({20, -486.6, 120});
  const int32_t k3 = scene.AddLeg({-150, -511.9, 120});
  SkeletonFitter fitter(scene.actor.Models(), scene.config);
  const SkeletonFit& fit = scene.Fit(fitter);
  EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLKnee)], k1);
  EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kRKnee)], k3);
}

TEST(FitterRules, ALegJointAcrossTheSpineIsDropped) {
  LegScene scene;
  const int32_t k2 = scene.AddLeg({-10, -465.5, 120});  // right of the spine, only in the left hip's shell
  SkeletonFitter fitter(scene.actor.Models(), scene.config);
  const SkeletonFit& fit = scene.Fit(fitter);
  EXPECT_NE(fit.point_of_joint[static_cast<size_t>(Joint::kLKnee)], k2);
  EXPECT_GE(fit.joints_across_spine, 1);
}

TEST(FitterRules, ALegChosenAfreshPassesTheSideRuleWhole) {
  // The true left leg's shank 8 mm short of its taught length (a knee flexed in the first frame of
  // a walk); a chain right of the spine fits the left hip's shells exactly (a child's other thigh
  // marker at the thigh's length). Chosen on fit alone, the side rule then dropped that chain's
  // joints and the left leg had none; the true leg is the one that passes it.
  LegScene scene;
  const int32_t knee = scene.Add({147.5, -499, 120});
  const int32_t ankle = scene.Add({147.5, -499 - 402, 120});
  const int32_t toe = scene.Add({147.5, -499 - 402 - 51, 261});
  scene.AddLeg({-10, -465.5, 120});
  SkeletonFitter fitter(scene.actor.Models(), scene.config);
  const SkeletonFit& fit = scene.Fit(fitter);
  EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLKnee)], knee);
  EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLAnkle)], ankle);
  EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLMetatarsal)], toe);
}

TEST(FitterRules, ElbowIkMovesTheElbowOntoTheCircleOfItsSegmentLengths) {
  const SyntheticActor actor;
  ActorFrame frame;
  actor.Pose(ActorMotion::kWalking, 0.2, &frame);
  // The elbow marker sits 20 mm in front of the joint (on a band), off the IK circle.
  const int32_t marker = PointOf(frame, "l_elbow");
  frame.markers_mm[static_cast<size_t>(marker)] += 20.0 * frame.world_from_vest.rotation[2];
  MocapConfig config = actor.Config();
  config.ik_enabled = true;
  SkeletonFitter with_ik(actor.Models(), config);
  const SkeletonFit& fit = with_ik.Fit(frame.markers_mm, 0);
  const Vec3d shoulder = *fit.skeleton.Get(Joint::kLShoulder), elbow = *fit.skeleton.Get(Joint::kLElbow);
  const Vec3d wrist = *fit.skeleton.Get(Joint::kLWrist);
  EXPECT_NEAR(glm::length(elbow - shoulder), config.left.shoulder_elbow_mm, 1e-6);
  EXPECT_NEAR(glm::length(elbow - wrist), config.left.elbow_wrist_mm, 1e-6);
  // It is the IK's elbow (towards the target behind the body), not the marker, and keeps the label.
  EXPECT_GT(glm::length(elbow - frame.markers_mm[static_cast<size_t>(marker)]), 5.0);
  EXPECT_EQ(fit.point_of_joint[static_cast<size_t>(Joint::kLElbow)], marker);
  const Vec3d target = fitting::ElbowIkTarget(frame.world_from_vest, frame.markers_mm[static_cast<size_t>(marker)], true);
  EXPECT_LE(glm::length(elbow - target), glm::length(frame.markers_mm[static_cast<size_t>(marker)] - target));
}

TEST(FitterRules, FreeMarkersNearAModelMarkersPlaceAreNoLimbCandidates) {
  const SyntheticActor actor;
  ActorFrame frame;
  actor.Pose(ActorMotion::kStanding, 0.0, &frame);
  std::vector<Vec3d> points = frame.markers_mm;
  const size_t sternum = static_cast<size_t>(PointOf(frame, "vest/sternum"));
  points[sternum] += Vec3d(0, 0, 5000);  // hidden...
  points.push_back(frame.markers_mm[sternum] + Vec3d(15, 0, 0));  // ... a stray point near its place
  const int32_t stray = static_cast<int32_t>(points.size() - 1);
  MocapConfig config = actor.Config();
  config.vest_filter_radius_mm = 25.0;
  SkeletonFitter filtered(actor.Models(), config);
  filtered.Fit(points, 0);
  const auto& free_points = filtered.free_points();
  EXPECT_EQ(std::count(free_points.begin(), free_points.end(), stray), 0);
  EXPECT_EQ(std::count(free_points.begin(), free_points.end(), PointOf(frame, "l_elbow")), 1);
  EXPECT_EQ(std::count(free_points.begin(), free_points.end(), PointOf(frame, "head/front_left")), 0);
  config.vest_filter_radius_mm = 0.0;
  SkeletonFitter unfiltered(actor.Models(), config);
  unfiltered.Fit(points, 0);
  EXPECT_EQ(std::count(unfiltered.free_points().begin(), unfiltered.free_points().end(), stray), 1)
      << "vest markers: " << ::testing::PrintToString(unfiltered.matches()[1].point_of_marker) << " stray " << stray
      << " found " << unfiltered.matches()[1].found << " status " << FitStatusName(unfiltered.last().status);
}

TEST(SkeletonFitter, ConfigNamingAMissingModelFailsClearly) {
  const SyntheticActor actor;
  MocapConfig config = actor.Config();
  config.body_model = "jacket";
  try {
    SkeletonFitter fitter(actor.Models(), config);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'jacket'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'vest'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace irmocap
