#include "irmocap/track/model_recognizer.h"

#include "irmocap/geometry/rigid_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>

namespace irmocap {
namespace {

// The thesis' suit: a 4-marker cap and a 7-marker vest (asymmetric on purpose, model frame mm).
RigidModel Cap() {
  return {"cap", {{0, 0, 0}, {70, 10, 0}, {-60, 25, 5}, {15, 90, 30}}, 3.0, -1};
}
RigidModel Vest() {
  return {"vest", {{0, 0, 0}, {-130, 40, 5}, {120, 55, 10}, {-160, 390, 20}, {150, 380, 15}, {10, 300, 60}, {-20, 170, 70}},
          3.0, 0};
}

struct Scene {
  std::vector<Vec3d> points;
  std::vector<int> cap_index, vest_index;  // point index of each model marker (-1 hidden)
  Rigid3 world_from_cap, world_from_vest;
};

Scene MakeScene(uint64_t seed, int distractors, double noise_mm, const std::vector<int>& hidden_vest = {}) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_mm);
  Scene s;
  s.world_from_vest = {Rigid3::RotationFromAxisAngle(Vec3d(u(rng), u(rng), u(rng))), Vec3d(300 * u(rng), 300 * u(rng), 1100)};
  s.world_from_cap = {Rigid3::RotationFromAxisAngle(Vec3d(u(rng), u(rng), u(rng))), Vec3d(300 * u(rng), 300 * u(rng), 1700)};
  std::vector<std::pair<Vec3d, int>> tagged;  // (point, owner: 0..6 vest, 100.. cap, -1 other)
  const RigidModel vest = Vest(), cap = Cap();
  for (size_t m = 0; m < vest.markers_mm.size(); ++m) {
    if (std::find(hidden_vest.begin(), hidden_vest.end(), static_cast<int>(m)) != hidden_vest.end()) continue;
    tagged.push_back({s.world_from_vest * vest.markers_mm[m] + Vec3d(noise(rng), noise(rng), noise(rng)), static_cast<int>(m)});
  }
  for (size_t m = 0; m < cap.markers_mm.size(); ++m)
    tagged.push_back({s.world_from_cap * cap.markers_mm[m] + Vec3d(noise(rng), noise(rng), noise(rng)), 100 + static_cast<int>(m)});
  for (int d = 0; d < distractors; ++d) tagged.push_back({Vec3d(800 * u(rng), 800 * u(rng), 1000 + 800 * u(rng)), -1});
  std::shuffle(tagged.begin(), tagged.end(), rng);
  s.vest_index.assign(vest.markers_mm.size(), -1);
  s.cap_index.assign(cap.markers_mm.size(), -1);
  for (size_t i = 0; i < tagged.size(); ++i) {
    s.points.push_back(tagged[i].first);
    const int owner = tagged[i].second;
    if (owner >= 100) s.cap_index[static_cast<size_t>(owner - 100)] = static_cast<int>(i);
    else if (owner >= 0) s.vest_index[static_cast<size_t>(owner)] = static_cast<int>(i);
  }
  return s;
}

TEST(ModelRecognizer, FindsCapAndVestAmongGhostsAndFreeMarkers) {
  ModelRecognizer recognizer({Cap(), Vest()});
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const Scene s = MakeScene(seed, 30, 0.3);
    std::vector<ModelMatch> matches;
    recognizer.Recognize(s.points, &matches);
    ASSERT_EQ(matches.size(), 2u);
    ASSERT_TRUE(matches[0].found && matches[1].found) << "seed " << seed;
    EXPECT_EQ(matches[0].point_of_marker, std::vector<int32_t>(s.cap_index.begin(), s.cap_index.end())) << seed;
    EXPECT_EQ(matches[1].point_of_marker, std::vector<int32_t>(s.vest_index.begin(), s.vest_index.end())) << seed;
    EXPECT_LT(glm::length(matches[1].position_mm - s.world_from_vest.translation), 1.0) << "position marker 0";
    EXPECT_LT(matches[1].rms_mm, 1.0);
    EXPECT_EQ(matches[1].num_matched, 7);
  }
}

TEST(ModelRecognizer, FindsAModelFromThreeOfItsMarkersAndPredictsTheHiddenOnes) {
  ModelRecognizer recognizer({Vest()});
  const Scene s = MakeScene(3, 20, 0.2, /*hidden_vest=*/{1, 3, 5, 6});
  std::vector<ModelMatch> matches;
  recognizer.Recognize(s.points, &matches);
  ASSERT_TRUE(matches[0].found);
  EXPECT_EQ(matches[0].num_matched, 3);
  const RigidModel vest = Vest();
  for (int hidden : {1, 3, 5, 6}) {
    EXPECT_EQ(matches[0].point_of_marker[static_cast<size_t>(hidden)], -1);
    const Vec3d truth = s.world_from_vest * vest.markers_mm[static_cast<size_t>(hidden)];
    EXPECT_LT(glm::length(matches[0].marker_in_world[static_cast<size_t>(hidden)] - truth), 3.0);
  }
}

TEST(ModelRecognizer, AbsentModelIsNotFoundAndAPointServesOneModel) {
  ModelRecognizer recognizer({Cap(), Vest()});
  Scene s = MakeScene(5, 25, 0.3);
  // Remove the cap markers: only the vest and distractors remain.
  std::vector<Vec3d> without_cap;
  for (size_t i = 0; i < s.points.size(); ++i)
    if (std::find(s.cap_index.begin(), s.cap_index.end(), static_cast<int>(i)) == s.cap_index.end())
      without_cap.push_back(s.points[i]);
  std::vector<ModelMatch> matches;
  recognizer.Recognize(without_cap, &matches);
  EXPECT_FALSE(matches[0].found);
  EXPECT_TRUE(matches[1].found);
  EXPECT_THROW(ModelRecognizer({RigidModel{"line", {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, 0.1, -1}}), std::invalid_argument);
  EXPECT_THROW(ModelRecognizer({RigidModel{"two", {{0, 0, 0}, {1, 0, 0}}, 1.0, -1}}), std::invalid_argument);
}

// A nearly symmetric pelvis: a trapezoid that a half turn maps onto itself but for marker 3,
// which sits 3 mm off the symmetry (tolerance 5 mm).
RigidModel Pelvis() { return {"pelvis", {{115, 0, 0}, {-115, 0, 0}, {50, 10, -160}, {-53, 10, -160}}, 5.0, -1}; }

// Angle between two rotations, degrees.
double AngleDeg(const Mat3d& a, const Mat3d& b) {
  const Mat3d d = glm::transpose(a) * b;
  return std::acos(std::clamp((d[0][0] + d[1][1] + d[2][2] - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / 3.14159265358979;
}

// The pelvis walking along X, marker 3 hidden after the first frame.
int CountFlips(bool track) {
  ModelRecognizerOptions options;
  options.track = track;
  ModelRecognizer recognizer({Pelvis()}, options);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::vector<ModelMatch> matches;
  int flips = 0;
  for (int f = 0; f < 60; ++f) {
    const Rigid3 truth{Rigid3::RotationFromAxisAngle(Vec3d(0, 0, 0.01 * f)), Vec3d(8.0 * f, 0, 1000)};
    std::vector<Vec3d> points;
    for (size_t m = 0; m < 4; ++m) {
      if (f > 0 && m == 3) continue;
      points.push_back(truth * Pelvis().markers_mm[m] + Vec3d(noise(rng), noise(rng), noise(rng)));
    }
    recognizer.Recognize(points, &matches);
    EXPECT_TRUE(matches[0].found) << f;
    flips += AngleDeg(matches[0].world_from_model.rotation, truth.rotation) > 90.0;
  }
  return flips;
}

TEST(ModelRecognizerTracking, ANearlySymmetricModelDoesNotFlip) {
  EXPECT_EQ(CountFlips(true), 0);
  EXPECT_GT(CountFlips(false), 5) << "without tracking the half-turned pose wins about half the time";
}

TEST(ModelRecognizerTracking, MaxTiltRejectsImplausibleOrientations) {
  RigidModel cap = Cap();
  std::vector<Vec3d> upside_down;
  const Rigid3 flipped{Rigid3::RotationFromAxisAngle(Vec3d(3.14159265358979, 0, 0)), Vec3d(0, 0, 1700)};
  for (const Vec3d& m : cap.markers_mm) upside_down.push_back(flipped * m);
  std::vector<ModelMatch> matches;
  ModelRecognizer any({cap});
  any.Recognize(upside_down, &matches);
  EXPECT_TRUE(matches[0].found);
  cap.max_tilt_deg = 60.0;
  ModelRecognizer upright({cap});
  upright.Recognize(upside_down, &matches);
  EXPECT_FALSE(matches[0].found);
}

TEST(ModelRecognizerTracking, AShortlyHiddenModelCoastsOnItsPredictedPose) {
  ModelRecognizer recognizer({Vest()});
  const int coast = recognizer.options().coast_frames;
  std::vector<ModelMatch> matches;
  for (int f = 0; f < 3 + coast + 1; ++f) {
    const Rigid3 truth{Mat3d(1.0), Vec3d(10.0 * f, 0, 1000)};
    std::vector<Vec3d> points;
    if (f < 3)
      for (const Vec3d& m : Vest().markers_mm) points.push_back(truth * m);
    recognizer.Recognize(points, &matches);
    if (f < 3) {
      EXPECT_TRUE(matches[0].found && !matches[0].predicted);
    } else if (f < 3 + coast) {
      EXPECT_FALSE(matches[0].found);
      EXPECT_TRUE(matches[0].predicted) << f;
      EXPECT_LT(glm::length(matches[0].world_from_model.translation - truth.translation), 1e-6)
          << "constant velocity, frame " << f;
      EXPECT_TRUE(std::all_of(matches[0].point_of_marker.begin(), matches[0].point_of_marker.end(),
                              [](int32_t p) { return p == -1; }));
    } else {
      EXPECT_FALSE(matches[0].found || matches[0].predicted) << "beyond coast_frames";
    }
  }
}


// Seen again for one frame between frames it coasted through, a model's next coast goes on at the
// pace it kept meanwhile (the step from its last seen pose, shared over the frames between), not
// from a standstill: a child's pelvis, seen for one frame between hidden ones, stood still for a
// frame and its hips were 13 mm off.
TEST(ModelRecognizerTracking, AModelSeenForOneFrameBetweenCoastsCoastsOnAtItsPace) {
  ModelRecognizer recognizer({Vest()});
  std::vector<ModelMatch> matches;
  const std::array<bool, 8> seen{true, true, true, false, true, false, false, true};
  for (size_t f = 0; f < seen.size(); ++f) {
    // 12 mm a frame along x while turning 2 degrees a frame about the vertical.
    const double angle = 2.0 * std::numbers::pi / 180.0 * static_cast<double>(f);
    const Rigid3 truth{Rigid3::RotationFromAxisAngle(Vec3d(0, 0, angle)), Vec3d(12.0 * static_cast<double>(f), 0, 1000)};
    std::vector<Vec3d> points;
    if (seen[f])
      for (const Vec3d& m : Vest().markers_mm) points.push_back(truth * m);
    recognizer.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].HasPose()) << f;
    EXPECT_EQ(matches[0].found, seen[f]) << f;
    // Each marker where the constant motion puts it: standing still would leave them 12 mm and more
    // off. (The prediction repeats the last step in the world's frame, which turns about the world's
    // origin rather than the model's: 0.4 mm a frame here.)
    for (size_t m = 0; m < Vest().markers_mm.size(); ++m)
      EXPECT_LT(glm::length(matches[0].world_from_model * Vest().markers_mm[m] - truth * Vest().markers_mm[m]), 2.0)
          << "frame " << f << " marker " << m;
  }
}
TEST(ModelRecognizerTracking, FarFromThePredictionThreeMarkersAreNotEnough) {
  std::vector<ModelMatch> matches;
  auto scene = [](const Vec3d& at, size_t visible) {
    std::vector<Vec3d> points;
    for (size_t m = 0; m < visible; ++m) points.push_back(Vest().markers_mm[m] + at);
    return points;
  };
  ModelRecognizer tracked({Vest()});
  tracked.Recognize(scene(Vec3d(0, 0, 1000), 7), &matches);
  ASSERT_TRUE(matches[0].found);
  // One metre away with all markers: a real move (or a new take) is taken.
  tracked.Recognize(scene(Vec3d(1000, 0, 1000), 7), &matches);
  EXPECT_TRUE(matches[0].found);
  // Then a metre sideways (not where it was heading) with 3 markers only: not enough evidence
  // against the track.
  tracked.Recognize(scene(Vec3d(1000, 1000, 1000), 3), &matches);
  EXPECT_FALSE(matches[0].found);
  ModelRecognizerOptions untracked_options;
  untracked_options.track = false;
  ModelRecognizer untracked({Vest()}, untracked_options);
  untracked.Recognize(scene(Vec3d(1000, 1000, 1000), 3), &matches);
  EXPECT_TRUE(matches[0].found);
}

// A child's pelvis of three markers (LASI, RASI, SACR; H-Anim frame: X left, Y up, Z forward),
// torso tolerance, torso tilt limit.
RigidModel ThreeMarkerPelvis() {
  RigidModel pelvis{"pelvis", {{90, 0, 0}, {-90, 0, 0}, {0, 20, -110}}, 12.0, -1};
  pelvis.max_tilt_deg = 90.0;
  return pelvis;
}

// The three-marker tests' world: +Y up.
ModelRecognizerOptions YUp() {
  ModelRecognizerOptions options;
  options.up = Vec3d(0, 1, 0);
  return options;
}

// The same triangle lying on its side (an elbow, a wrist and a hip make one): `rotation` about
// the world's forward axis, placed `at`, its shape off by `stretch_mm` along its base.
std::vector<Vec3d> Triangle(const RigidModel& model, double rotation_deg, const Vec3d& at, double stretch_mm) {
  const Rigid3 pose{Rigid3::RotationFromAxisAngle(Vec3d(0, rotation_deg * 3.14159265358979 / 180.0, 0)), at};
  std::vector<Vec3d> points;
  for (size_t m = 0; m < model.markers_mm.size(); ++m) {
    Vec3d local = model.markers_mm[m];
    if (m < 2) local.x += (m == 0 ? 0.5 : -0.5) * stretch_mm;
    points.push_back(pose * local);
  }
  return points;
}

TEST(ModelRecognizerThreeMarkers, TheUprightTriangleWinsOverAStrayOneThatFitsBetter) {
  // The pelvis' markers 8 mm off their taught distances (skin in motion); a stray triangle of
  // arm and hip markers lying at 85 degrees that fits within 1 mm. World up: +Y here.
  const RigidModel pelvis = ThreeMarkerPelvis();
  std::vector<Vec3d> points = Triangle(pelvis, 0.0, Vec3d(0, 1000, 0), 8.0);
  const Rigid3 lying{Rigid3::RotationFromAxisAngle(Vec3d(0, 0, 85.0 * 3.14159265358979 / 180.0)), Vec3d(400, 1100, 0)};
  for (const Vec3d& m : pelvis.markers_mm) points.push_back(lying * (m + Vec3d(0.3, 0, 0)));
  const ModelRecognizerOptions options = YUp();
  std::vector<ModelMatch> matches;
  for (int order = 0; order < 2; ++order) {  // whichever triangle the search meets first
    if (order == 1) std::rotate(points.begin(), points.begin() + 3, points.end());
    ModelRecognizer recognizer({pelvis}, options);
    recognizer.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found);
    EXPECT_LT(glm::length(matches[0].world_from_model.translation - Vec3d(0, 1000, 0)), 20.0) << "order " << order;
  }
  // A model that allows any orientation keeps the better fit.
  RigidModel any = pelvis;
  any.max_tilt_deg = 180.0;
  ModelRecognizer recognizer({any}, options);
  recognizer.Recognize(points, &matches);
  ASSERT_TRUE(matches[0].found);
  EXPECT_GT(glm::length(matches[0].world_from_model.translation - Vec3d(0, 1000, 0)), 200.0);
}

TEST(ModelRecognizerThreeMarkers, OneMarkerHiddenTheTwoOthersKeepTheModelWhereItIs) {
  // Walking along X; from frame 5 the back marker is hidden for 6 frames while a stray triangle
  // of the model's shape stands 500 mm away.
  const RigidModel pelvis = ThreeMarkerPelvis();
  const ModelRecognizerOptions options = YUp();
  ModelRecognizer recognizer({pelvis}, options);
  std::vector<ModelMatch> matches;
  for (int f = 0; f < 14; ++f) {
    const Rigid3 truth{Rigid3::RotationFromAxisAngle(Vec3d(0, 0.02 * f, 0)), Vec3d(10.0 * f, 1000, 0)};
    std::vector<Vec3d> points;
    const bool hidden = f >= 5 && f < 11;
    for (size_t m = 0; m < 3; ++m)
      if (!(hidden && m == 2)) points.push_back(truth * pelvis.markers_mm[m]);
    for (const Vec3d& p : Triangle(pelvis, 10.0, Vec3d(10.0 * f, 1000, 500), 0.0)) points.push_back(p);
    recognizer.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found) << f;
    EXPECT_EQ(matches[0].num_matched, hidden ? 2 : 3) << f;
    EXPECT_EQ(matches[0].point_of_marker[0], 0) << f;
    EXPECT_LT(glm::length(matches[0].world_from_model.translation - truth.translation), 2.0) << f;
    EXPECT_LT(AngleDeg(matches[0].world_from_model.rotation, truth.rotation), 1.0) << f;
  }
  // Not where it was with only two markers: no model (two points say too little afresh).
  ModelRecognizer fresh({pelvis}, options);
  std::vector<Vec3d> two{pelvis.markers_mm[0] + Vec3d(0, 1000, 0), pelvis.markers_mm[1] + Vec3d(0, 1000, 0)};
  fresh.Recognize(two, &matches);
  EXPECT_FALSE(matches[0].found);
}

TEST(ModelRecognizerThreeMarkers, AStrayPointInAHiddenMarkersPlaceDoesNotBendTheModel) {
  // Walking along X; at frame 6 the back marker hides and a stray point 22 mm from its place makes
  // a triangle that fits the model within its tolerance, but far worse than the frames before.
  // The stray point is not the marker: the two others and the prediction pose the model, and the
  // marker is taken again where it reappears.
  const RigidModel pelvis = ThreeMarkerPelvis();
  ModelRecognizer recognizer({pelvis}, YUp());
  std::vector<ModelMatch> matches;
  for (int f = 0; f < 12; ++f) {
    const Rigid3 truth{Rigid3::RotationFromAxisAngle(Vec3d(0, 0.01 * f, 0)), Vec3d(10.0 * f, 1000, 0)};
    std::vector<Vec3d> points;
    const bool hidden = f >= 6 && f < 9;
    for (size_t m = 0; m < 3; ++m)
      if (!(hidden && m == 2)) points.push_back(truth * pelvis.markers_mm[m]);
    if (f == 6) {
      const Vec3d stray = truth * (pelvis.markers_mm[2] + Vec3d(22, 0, 0));
      points.push_back(stray);
      // The scene is the case meant: the stray triangle fits within the tolerance, by more than half.
      const std::vector<Vec3d> stray_triangle{points[0], points[1], stray};
      const auto fit = FitRigid(pelvis.markers_mm, stray_triangle);
      ASSERT_TRUE(fit);
      ASSERT_GT(fit->rms_error_mm, 0.5 * pelvis.tolerance_mm);
      ASSERT_LT(fit->rms_error_mm, pelvis.tolerance_mm);
    }
    recognizer.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found) << f;
    EXPECT_EQ(matches[0].num_matched, hidden ? 2 : 3) << f;
    EXPECT_EQ(matches[0].point_of_marker[2], hidden ? -1 : 2) << f;
    EXPECT_LT(glm::length(matches[0].world_from_model * pelvis.markers_mm[2] - truth * pelvis.markers_mm[2]), 3.0) << f;
  }
}

TEST(ModelRecognizerThreeMarkers, PosedFromTwoMarkersTheModelDoesNotSpinOnAboutTheirAxis) {
  // The pelvis tilts forwards about the axis of its two front markers (4 degrees a frame) and
  // stops as the back marker hides for 8 frames: the turn about that axis, which two markers do
  // not show, is not carried on frame after frame (32 degrees, 60 mm at the back marker).
  const RigidModel pelvis = ThreeMarkerPelvis();
  ModelRecognizer recognizer({pelvis}, YUp());
  std::vector<ModelMatch> matches;
  const double step_rad = 4.0 * 3.14159265358979 / 180.0;
  for (int f = 0; f < 14; ++f) {
    const double tilt = step_rad * std::min(f, 4);
    const Rigid3 truth{Rigid3::RotationFromAxisAngle(Vec3d(tilt, 0, 0)), Vec3d(0, 1000, 0)};
    std::vector<Vec3d> points;
    const bool hidden = f >= 5;
    for (size_t m = 0; m < 3; ++m)
      if (!(hidden && m == 2)) points.push_back(truth * pelvis.markers_mm[m]);
    recognizer.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found) << f;
    // One frame's turn at most (the first hidden frame carries the last rate once): 7.8 mm.
    EXPECT_LT(glm::length(matches[0].world_from_model * pelvis.markers_mm[2] - truth * pelvis.markers_mm[2]), 9.0) << f;
  }
}

TEST(ModelRecognizerTracking, SkinDriftIsFollowedAndAHiddenMarkerDoesNotTurnTheModel) {
  // A four-marker pelvis on skin (tolerance 5 mm, drift 15 mm) walking along X; skin carries
  // marker 0 by up to 12 mm (beyond the tolerance) over 20 frames, then marker 3 hides.
  RigidModel pelvis = Pelvis();
  pelvis.skin_drift_mm = 15.0;
  ModelRecognizer recognizer({pelvis});
  std::vector<ModelMatch> matches;
  Mat3d last_rotation(1.0);
  for (int f = 0; f < 40; ++f) {
    const Rigid3 truth{Mat3d(1.0), Vec3d(5.0 * f, 0, 1000)};
    std::vector<Vec3d> points;
    for (size_t m = 0; m < 4; ++m) {
      if (f >= 30 && m == 3) continue;
      Vec3d local = pelvis.markers_mm[m];
      if (m == 0) local += Vec3d(0, 0, 12.0 * std::min(f, 20) / 20.0);
      points.push_back(truth * local);
    }
    recognizer.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found) << f;
    EXPECT_EQ(matches[0].num_matched, f >= 30 ? 3 : 4) << "the drifted marker stays the model's, frame " << f;
    if (f == 30) {
      EXPECT_LT(AngleDeg(matches[0].world_from_model.rotation, last_rotation), 0.05)
          << "posed from the layout last seen, not the taught one";
    }
    last_rotation = matches[0].world_from_model.rotation;
  }
  // Seen first already 13 mm off (a static of another day): found from the other three, the
  // fourth taken as drifted, then tracked with all four (no full search every frame for it).
  ModelRecognizer deformed({pelvis});
  for (int f = 0; f < 5; ++f) {
    std::vector<Vec3d> points;
    for (size_t m = 0; m < 4; ++m)
      points.push_back(pelvis.markers_mm[m] + Vec3d(5.0 * f, 0, 1000) + (m == 0 ? Vec3d(0, 0, 13.0) : Vec3d(0.0)));
    deformed.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found) << f;
    EXPECT_EQ(matches[0].num_matched, 4) << f;
  }
  // A rigid body (drift 0) does not take it: its markers are where they were taught.
  RigidModel rigid = Pelvis();
  ModelRecognizer hard({rigid});
  for (int f = 0; f < 3; ++f) {
    std::vector<Vec3d> points;
    for (size_t m = 0; m < 4; ++m) points.push_back(rigid.markers_mm[m] + Vec3d(0, 0, 1000) + (m == 0 ? Vec3d(0, 0, 13.0) : Vec3d(0.0)));
    hard.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found) << f;
    EXPECT_EQ(matches[0].num_matched, 3) << f;
  }
  // Clothing: a marker sliding 1 mm further each frame, far beyond the skin's drift (60 mm after
  // 60 frames), stays the model's while every frame's tracked pose matches it within the
  // tolerance. Then it jumps 20 mm in one frame (beyond the tolerance and the drift allowance):
  // not the model's.
  ModelRecognizer again({pelvis});
  for (int f = 0; f <= 60; ++f) {
    std::vector<Vec3d> points;
    for (size_t m = 0; m < 4; ++m)
      points.push_back(pelvis.markers_mm[m] + Vec3d(0, 0, 1000) + (m == 0 ? Vec3d(0, 0, 1.0 * f) : Vec3d(0.0)));
    again.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found) << f;
    EXPECT_EQ(matches[0].point_of_marker[0], 0) << "followed, frame " << f;
  }
  std::vector<Vec3d> jumped;
  for (size_t m = 0; m < 4; ++m)
    jumped.push_back(pelvis.markers_mm[m] + Vec3d(0, 0, 1000) + (m == 0 ? Vec3d(0, 0, 80.0) : Vec3d(0.0)));
  again.Recognize(jumped, &matches);
  ASSERT_TRUE(matches[0].found);
  EXPECT_EQ(matches[0].point_of_marker[0], -1) << "a jump beyond the tolerance is not followed";
  // A track that was not seen in the last frame does not follow: found afresh from the three
  // markers where they were taught, the far one is not the model's.
  ModelRecognizer cold({pelvis});
  cold.Recognize(jumped, &matches);
  ASSERT_TRUE(matches[0].found);
  EXPECT_EQ(matches[0].point_of_marker[0], -1);
}

// Clothing that slides while markers hide (hockey pants: an ASIS 3 mm a frame towards its PSIS,
// 130 mm over a turn): the layout follows the sliding marker through frames where it or another
// marker is hidden, and, once it has left the drift allowance behind, through frames where two
// are hidden (posed from the two seen and the prediction) and after a frame where the model is not
// seen at all (the followed layout found again where the prediction puts it).
TEST(ModelRecognizerTracking, ClothingThatSlidesIsFollowedWhileItsMarkersHide) {
  RigidModel pelvis = Pelvis();
  pelvis.skin_drift_mm = 15.0;
  ModelRecognizer recognizer({pelvis});
  std::vector<ModelMatch> matches;
  constexpr double kSlideMmPerFrame = 3.0;
  for (int f = 0; f <= 45; ++f) {  // 135 mm: the back markers are 160 mm behind
    const Rigid3 truth{Mat3d(1.0), Vec3d(4.0 * f, 0, 1000)};
    const bool gap = f == 40;                                              // only marker 2 seen
    const bool two_hidden = f > 20 && f % 7 == 0;                          // markers 2 and 3
    const bool one_hidden = f > 5 && f % 3 == 0 && !two_hidden;            // marker 1
    const bool slider_hidden = f > 20 && f % 5 == 0 && !gap && !two_hidden && !one_hidden;  // marker 0
    std::vector<Vec3d> points;
    std::array<int32_t, 4> point_of{-1, -1, -1, -1};
    for (size_t m = 0; m < 4; ++m) {
      if ((one_hidden && m == 1) || (two_hidden && (m == 2 || m == 3)) || (slider_hidden && m == 0) ||
          (gap && m != 2))
        continue;
      Vec3d local = pelvis.markers_mm[m];
      if (m == 0) local += Vec3d(0, 0, -kSlideMmPerFrame * f);  // towards the back markers
      point_of[m] = static_cast<int32_t>(points.size());
      points.push_back(truth * local);
    }
    recognizer.Recognize(points, &matches);
    if (gap) {
      EXPECT_TRUE(matches[0].predicted) << "one marker seen: the model coasts";
      continue;
    }
    ASSERT_TRUE(matches[0].found) << "frame " << f;
    for (size_t m = 0; m < 4; ++m)
      EXPECT_EQ(matches[0].point_of_marker[m], point_of[m]) << "marker " << m << ", frame " << f;
  }
}

// Clothing that slid beyond the tolerance and was followed, then lost for longer than the track
// lasts (hockey pants, the pelvis lost for 0.4 s) and sliding on a little
// meanwhile: found again as soon as every marker is back, in the layout last followed (no triple
// of its points is at the taught distances any more). From three of its markers it is not.
TEST(ModelRecognizerTracking, ClothingLostAfterItSlidIsFoundAgainInTheLayoutItSlidTo) {
  RigidModel pelvis = Pelvis();
  pelvis.skin_drift_mm = 15.0;
  ModelRecognizer recognizer({pelvis});
  const int gap_frames = recognizer.options().max_track_gap_frames + 10;
  std::vector<ModelMatch> matches;
  // Two markers slide 3 mm a frame for 30 frames (one backwards, one sideways), then 0.3 mm a
  // frame while hidden: 6 mm (beyond the 5 mm tolerance) further when seen again.
  auto slid_local = [&](size_t m, int f) {
    const double mm = 3.0 * std::min(f, 30) + 0.3 * std::max(f - 30, 0);
    if (m == 0) return pelvis.markers_mm[m] + Vec3d(0, 0, -mm);
    if (m == 1) return pelvis.markers_mm[m] + Vec3d(mm, 0, 0);
    return pelvis.markers_mm[m];
  };
  auto frame_points = [&](int f, int hidden_marker) {
    const Rigid3 truth{Rigid3::RotationFromAxisAngle(Vec3d(0, 0, 0.01 * f)), Vec3d(4.0 * f, 0, 1000)};
    std::vector<Vec3d> points;
    for (size_t m = 0; m < 4; ++m)
      if (static_cast<int>(m) != hidden_marker) points.push_back(truth * slid_local(m, f));
    points.push_back(truth * Vec3d(300, 40, 0));  // another marker nearby
    return points;
  };
  for (int f = 0; f <= 30; ++f) {
    recognizer.Recognize(frame_points(f, -1), &matches);
    ASSERT_TRUE(matches[0].found) << "followed, frame " << f;
  }
  for (int f = 31; f <= 30 + gap_frames; ++f) recognizer.Recognize({}, &matches);
  const int back = 31 + gap_frames;
  ModelRecognizer cold({pelvis});
  cold.Recognize(frame_points(back, -1), &matches);
  EXPECT_FALSE(matches[0].found) << "no triple at the taught distances (the test would show nothing)";
  recognizer.Recognize(frame_points(back, 3), &matches);
  EXPECT_FALSE(matches[0].found) << "three markers at the followed distances are not enough";
  recognizer.Recognize(frame_points(back + 1, -1), &matches);
  ASSERT_TRUE(matches[0].found) << "every marker back: found in the layout it slid to";
  for (size_t m = 0; m < 4; ++m) EXPECT_EQ(matches[0].point_of_marker[m], static_cast<int32_t>(m)) << m;
  recognizer.Recognize(frame_points(back + 2, 0), &matches);
  ASSERT_TRUE(matches[0].found) << "and tracked on with a marker hidden";
  EXPECT_EQ(matches[0].point_of_marker[1], 0);
  // Forgotten (ForgetTrack: the pose was found impossible), the track's layout goes with it.
  recognizer.ForgetTrack(0);
  for (int f = 0; f <= gap_frames; ++f) recognizer.Recognize({}, &matches);
  recognizer.Recognize(frame_points(back + 4 + gap_frames, -1), &matches);
  EXPECT_FALSE(matches[0].found);
}

// A skin model's hidden marker is not given, as drifted, the point where another model's track
// predicts one of its own markers: a crouched actor's sternum marker (chest) hidden beside the
// pelvis' ASIS. The chest is searched first (more markers); without the claim it takes the ASIS.
TEST(ModelRecognizerTracking, AHiddenMarkerDoesNotTakeAnotherTrackedModelsMarker) {
  RigidModel pelvis = Pelvis();
  pelvis.skin_drift_mm = 15.0;
  pelvis.tolerance_mm = 12.0;
  // A chest above the pelvis, its marker 4 (the sternum) 40 mm above the pelvis' marker 0:
  // within twice the chest's drift allowance of it, farther than either tolerance.
  RigidModel chest{"chest", {{0, 0, 300}, {-120, 10, 420}, {120, 20, 430}, {-10, 150, 380}, {115, 0, 40}}, 12.0, -1};
  chest.skin_drift_mm = 36.0;
  ModelRecognizer recognizer({pelvis, chest});
  std::vector<ModelMatch> matches;
  for (int f = 0; f < 8; ++f) {
    const Vec3d at(3.0 * f, 0, 1000);
    std::vector<Vec3d> points;
    for (const Vec3d& m : pelvis.markers_mm) points.push_back(m + at);
    const size_t chest_first = points.size();
    for (size_t m = 0; m < chest.markers_mm.size(); ++m)
      if (f < 4 || m != 4) points.push_back(chest.markers_mm[m] + at);
    recognizer.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found && matches[1].found) << f;
    EXPECT_EQ(matches[0].point_of_marker[0], 0) << "the pelvis keeps its marker, frame " << f;
    EXPECT_EQ(matches[1].point_of_marker[4], f < 4 ? static_cast<int32_t>(chest_first + 4) : -1)
        << "the sternum is hidden, not at the ASIS, frame " << f;
  }
}

// A hidden rigid marker of a skin model is not given the point of one of the model's loose
// markers that sits within the drift allowance of its place (Plug-in-Gait's T2 beside C7).
TEST(ModelRecognizerTracking, AHiddenMarkersDriftDoesNotTakeALooseMarkersPoint) {
  RigidModel pelvis = Pelvis();
  pelvis.skin_drift_mm = 15.0;
  pelvis.markers_mm.push_back(pelvis.markers_mm[0] + Vec3d(0, 12, 0));  // loose, 12 mm from marker 0
  pelvis.marker_slack_mm = {0, 0, 0, 0, 20};
  ModelRecognizer recognizer({pelvis});
  std::vector<ModelMatch> matches;
  for (int f = 0; f < 10; ++f) {
    std::vector<Vec3d> points;
    for (size_t m = 0; m < 5; ++m)
      if (!(f >= 5 && m == 0)) points.push_back(pelvis.markers_mm[m] + Vec3d(5.0 * f, 0, 1000));
    recognizer.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found) << f;
    const int32_t loose_point = static_cast<int32_t>(points.size()) - 1;
    EXPECT_EQ(matches[0].point_of_marker[4], loose_point) << f;
    EXPECT_EQ(matches[0].point_of_marker[0], f >= 5 ? -1 : 0) << f;
  }
}

// A skin model whose loose markers sit a fixed step beside its rigid ones (Plug-in-Gait's T2 below
// C7, T12 below T10): with most rigid markers hidden (frames 6 and 7), the loose markers' points fit
// the model exactly one step along. Tracked, it keeps its identities; its fifth rigid marker is worn
// `marker4_off` from its taught place (beyond every allowance when not zero: never matched).
void ExpectTheSpineNotToSlideOntoItsLooseMarkers(const Vec3d& marker4_off) {
  const Vec3d step(0, -30, 0);
  RigidModel spine{"spine", {{0, 0, 0}, {0, -60, 0}, {80, -30, 40}, {-80, -30, 40}, {0, -30, 90}}, 3.0, -1};
  spine.skin_drift_mm = 15.0;
  for (size_t m = 0; m < 3; ++m) spine.markers_mm.push_back(spine.markers_mm[m] + step);  // loose
  spine.marker_slack_mm = {0, 0, 0, 0, 0, 20, 20, 20};
  const bool worn_elsewhere = glm::length(marker4_off) > 0.0;
  ModelRecognizer recognizer({spine});
  std::vector<ModelMatch> matches;
  for (int f = 0; f < 9; ++f) {
    const Vec3d at(5.0 * f, 0, 1000);
    const bool most_hidden = f == 6 || f == 7;  // markers 0, 3 and 4
    std::vector<Vec3d> points;
    std::vector<int32_t> point_of(spine.markers_mm.size(), -1);
    for (size_t m = 0; m < spine.markers_mm.size(); ++m) {
      if (most_hidden && (m == 0 || m == 3 || m == 4)) continue;
      if (!(m == 4 && worn_elsewhere)) point_of[m] = static_cast<int32_t>(points.size());
      points.push_back(spine.markers_mm[m] + at + (m == 4 ? marker4_off : Vec3d(0.0)));
    }
    recognizer.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found) << f;
    EXPECT_LT(glm::length(matches[0].world_from_model.translation - at), 1.0) << f;
    for (size_t m = 0; m < spine.markers_mm.size(); ++m) EXPECT_EQ(matches[0].point_of_marker[m], point_of[m]) << f << " " << m;
  }
}

// (A child's chest slid one vertebra down, at a lower residual than the true pose.) A model seen in
// the last frame is not slid onto its own loose markers: the two rigid markers still where the track
// puts them pose it.
TEST(ModelRecognizerTracking, AModelDoesNotSlideOntoItsOwnLooseMarkers) {
  ExpectTheSpineNotToSlideOntoItsLooseMarkers(Vec3d(0.0));
}

// The same when the model's layout was never seen whole: a rigid marker the subject wears elsewhere
// than in the static (a child's RBAK 18 mm nearer T10 in the trial) is never matched, so no seen
// layout exists, and the track's identities are those of the points its markers had in the last
// frame. The chest with STRN hidden, then seen again, slid one vertebra down (C7 on T2's point, T10
// on T12's) where its RBAK fitted better, the shoulder then 44 mm off for 28 frames.
TEST(ModelRecognizerTracking, AModelNeverSeenWholeDoesNotSlideOntoItsOwnLooseMarkers) {
  ExpectTheSpineNotToSlideOntoItsLooseMarkers(Vec3d(0, 0, 50));
}

// A deformed skin model's frame moves with the markers it is fitted to: a child's chest fitted to
// three of its markers, then to all of them, shifted by 15 mm, and its loose shoulder marker, 40 mm
// off where it was on the model, went unmatched for three frames (the shoulder joint 50 mm off).
// A loose marker seen in the last frame is also looked for where its point moved with the model's.
TEST(ModelRecognizerTracking, ALooseMarkerStaysMatchedWhenTheModelsFrameShifts) {
  RigidModel chest{"chest", {{0, 0, 0}, {120, 0, 0}, {0, 140, 0}, {60, 70, 90}, {60, 420, 40}}, 12.0, -1};
  chest.skin_drift_mm = 36.0;
  chest.marker_slack_mm = {0, 0, 0, 0, 60};  // marker 4 rides loose (an acromion marker)
  const Vec3d bent(0, 0, 20);  // the skin has carried marker 3 20 mm from its taught place
  ModelRecognizer recognizer({chest});
  std::vector<ModelMatch> matches;
  Vec3d frame0_place(0.0);
  for (int f = 0; f < 4; ++f) {
    const Vec3d at(5.0 * f, 0, 1000);
    std::vector<Vec3d> points;
    for (size_t m = 0; m < 5; ++m) {
      if (f == 0 && m == 3) continue;  // hidden in the first frame: the frame is fitted to 0, 1, 2
      points.push_back(chest.markers_mm[m] + at + (m == 3 ? bent : Vec3d(0.0)));
    }
    recognizer.Recognize(points, &matches);
    ASSERT_TRUE(matches[0].found) << f;
    const int32_t loose_point = static_cast<int32_t>(points.size()) - 1;
    EXPECT_EQ(matches[0].point_of_marker[4], loose_point) << f;
    // The premise: fitted to all four, the frame puts the loose marker's last place on the model
    // beyond the tolerance of its point.
    if (f == 0) frame0_place = matches[0].world_from_model.Inverse() * points[static_cast<size_t>(loose_point)];
    if (f == 1)
      EXPECT_GT(glm::length(matches[0].world_from_model * frame0_place - points[static_cast<size_t>(loose_point)]),
                chest.tolerance_mm);
  }
}

// An actor's pelvis lies within its chest's reach: a copy of its shape 3 m away (another actor's
// pelvis markers), found before its own skin-shifted markers, is not taken for it.
TEST(ModelRecognizer, AModelIsNotTakenBeyondItsAnchorsReach) {
  RigidModel chest{"chest", {{0, 400, 0}, {-130, 440, 5}, {120, 455, 10}, {-60, 560, 20}, {50, 540, 60}}, 5.0, -1};
  const RigidModel pelvis = Pelvis();
  const Vec3d at(0, 0, 1000), far(3000, 0, 0);
  std::vector<Vec3d> points;
  for (const Vec3d& m : chest.markers_mm) points.push_back(m + at);
  for (const Vec3d& m : pelvis.markers_mm) points.push_back(m + at + far);  // the exact shape, far away
  const Vec3d skin[4] = {{2, 0, 1}, {-1, 2, 0}, {0, -2, 2}, {1, 1, -2}};  // its own markers, a few mm off
  for (size_t m = 0; m < 4; ++m) points.push_back(pelvis.markers_mm[m] + at + skin[m]);
  std::vector<ModelMatch> matches;
  {
    ModelRecognizer anywhere({chest, pelvis});
    anywhere.Recognize(points, &matches);
    ASSERT_TRUE(matches[1].found);
    EXPECT_GT(matches[1].world_from_model.translation.x, 2000.0) << "the premise: the far copy fits better";
  }
  ModelRecognizer within({chest, pelvis});
  within.SetReach(1, 0, 800.0);
  within.Recognize(points, &matches);
  ASSERT_TRUE(matches[0].found && matches[1].found);
  EXPECT_LT(glm::length(matches[1].world_from_model.translation - at), 10.0);
  for (size_t m = 0; m < 4; ++m) EXPECT_EQ(matches[1].point_of_marker[m], static_cast<int32_t>(9 + m));
  EXPECT_THROW(within.SetReach(1, 1, 800.0), std::invalid_argument);
  EXPECT_THROW(within.SetReach(1, 0, 0.0), std::invalid_argument);
}

// A limb cluster's joint lies a segment's length from its parent joint: a plate of three markers
// nearly isosceles, whose points fit it better turned over, is not taken turned where that puts
// its joint (an ankle 300 mm below the plate) out of the shell around the joint above (a knee of
// the thigh's cluster, found first). A runner's shank plate was found so for 200 frames.
TEST(ModelRecognizer, ALimbClusterIsNotTakenTurnedOverWhereItsJointLeavesItsParentsShell) {
  const RigidModel thigh{"thigh", {{0, 0, 0}, {100, 0, 0}, {0, 130, 20}}, 5.0, -1};
  const RigidModel shank{"shank", {{0, 0, 0}, {80, 0, 0}, {39, 62, 0}}, 5.0, -1};
  const Vec3d thigh_at(0, 0, 900), shank_at(0, -450, 900);
  const Vec3d knee_in_thigh(150, -300, 100);  // world (150, -300, 1000)
  const Vec3d ankle_in_shank(150, -300, 80);
  const double knee_ankle_mm = glm::length((shank_at + ankle_in_shank) - (thigh_at + knee_in_thigh));
  std::vector<Vec3d> points;
  for (const Vec3d& m : thigh.markers_mm) points.push_back(m + thigh_at);
  // The plate's third marker 2 mm off, mirrored: its points fit the plate turned over exactly.
  points.push_back(shank.markers_mm[0] + shank_at);
  points.push_back(shank.markers_mm[1] + shank_at);
  points.push_back(Vec3d(41, 62, 0) + shank_at);
  std::vector<ModelMatch> matches;
  {
    ModelRecognizer free({thigh, shank});
    free.Recognize(points, &matches);
    ASSERT_TRUE(matches[1].found);
    EXPECT_EQ(matches[1].point_of_marker[0], 4) << "the premise: turned over, the plate fits better";
  }
  ModelRecognizer reached({thigh, shank});
  reached.SetJointReach(1, ankle_in_shank, 0, knee_in_thigh, knee_ankle_mm, 20.0);
  reached.Recognize(points, &matches);
  ASSERT_TRUE(matches[0].found && matches[1].found);
  EXPECT_EQ(matches[1].point_of_marker, (std::vector<int32_t>{3, 4, 5}));
  // (Its third marker 2 mm off, levered 300 mm: a few mm; turned over, 200 mm and more.)
  EXPECT_LT(glm::length(matches[1].world_from_model * ankle_in_shank - (shank_at + ankle_in_shank)), 10.0);
  // And in the next frames, tracked.
  for (int f = 1; f < 4; ++f) {
    std::vector<Vec3d> moved;
    for (const Vec3d& p : points) moved.push_back(p + Vec3d(4.0 * f, 0, 0));
    reached.Recognize(moved, &matches);
    ASSERT_TRUE(matches[1].found) << f;
    EXPECT_EQ(matches[1].point_of_marker, (std::vector<int32_t>{3, 4, 5})) << f;
  }
  EXPECT_THROW(reached.SetJointReach(1, ankle_in_shank, 1, knee_in_thigh, 400.0, 20.0), std::invalid_argument);
  EXPECT_THROW(reached.SetJointReach(1, ankle_in_shank, 0, knee_in_thigh, 400.0, 0.0), std::invalid_argument);
}

// A limb cluster's track that coasted behind its limb (hidden while the shank swung faster and
// faster) is taken back where all three markers show again, far from the prediction, when its
// joint's parent, found in the frame, confirms the pose: a three-marker model otherwise coasts on
// while its track is fresh (the next test), a runner's ankle 12-175 mm off.
TEST(ModelRecognizer, ALimbClusterFarFromItsCoastedTrackIsTakenWhereItsJointsParentConfirmsIt) {
  const RigidModel thigh{"thigh", {{0, 0, 0}, {100, 0, 0}, {0, 130, 20}}, 5.0, -1};
  const RigidModel shank{"shank", {{0, 0, 0}, {80, 0, 0}, {30, 70, 10}}, 5.0, -1};
  const Vec3d knee_in_thigh(40, -120, 0);
  const Vec3d knee_in_shank(40, 110, 0);  // the plate below the knee
  // The leg swings faster and faster (a runner's shank: 11 -> 55 mm a frame): 10 mm a frame more
  // each frame. The thigh is seen in every frame; the shank's plate is hidden in frames 3 and 4 and
  // seen again in frame 5, 60 mm beyond where its track's constant pace puts it.
  auto frame = [&](int f) {
    const Vec3d at(5.0 * f * (f + 1), 0, 900);  // steps of 10, 20, 30, ... mm
    std::vector<Vec3d> points;
    for (const Vec3d& m : thigh.markers_mm) points.push_back(m + at);
    const Vec3d shank_at = at + knee_in_thigh - knee_in_shank;
    if (f < 3 || f > 4)
      for (const Vec3d& m : shank.markers_mm) points.push_back(m + shank_at);
    return points;
  };
  auto run = [&](ModelRecognizer* recognizer) {
    std::vector<ModelMatch> matches;
    for (int f = 0; f <= 5; ++f) recognizer->Recognize(frame(f), &matches);
    return matches[1];
  };
  ModelRecognizer free({thigh, shank});
  EXPECT_FALSE(run(&free).found) << "the premise: a fresh three-marker track coasts on";
  ModelRecognizer reached({thigh, shank});
  reached.SetJointReach(1, knee_in_shank, 0, knee_in_thigh, 0.0, 20.0);
  const ModelMatch taken = run(&reached);
  ASSERT_TRUE(taken.found);
  EXPECT_EQ(taken.point_of_marker, (std::vector<int32_t>{3, 4, 5}));
  EXPECT_LT(glm::length(taken.world_from_model * knee_in_shank - (Vec3d(150, 0, 900) + knee_in_thigh)), 1.0);
}

// A three-marker model has no fourth marker to confirm a pose far from its track: while the
// track is fresh it coasts instead of taking a stray triangle of its shape.
TEST(ModelRecognizerThreeMarkers, WhileTheTrackIsFreshAFarTriangleIsNotTaken) {
  const RigidModel pelvis = ThreeMarkerPelvis();
  const ModelRecognizerOptions options = YUp();
  ModelRecognizer recognizer({pelvis}, options);
  std::vector<ModelMatch> matches;
  const Vec3d stray_at(0, 1000, 600);
  for (int f = 0; f < 8; ++f) {
    std::vector<Vec3d> points;
    if (f < 3)
      for (const Vec3d& m : pelvis.markers_mm) points.push_back(m + Vec3d(0, 1000, 0));
    else
      points = Triangle(pelvis, 5.0, stray_at, 0.0);  // the pelvis hidden, a stray triangle
    recognizer.Recognize(points, &matches);
    if (f < 3) {
      ASSERT_TRUE(matches[0].found) << f;
    } else if (f <= 3 + options.coast_frames - 1) {
      EXPECT_FALSE(matches[0].found) << f;
      EXPECT_TRUE(matches[0].predicted) << f;
    } else if (f == 7) {  // the track has gone stale: the triangle is taken afresh
      EXPECT_TRUE(matches[0].found) << f;
      EXPECT_LT(glm::length(matches[0].world_from_model.translation - stray_at), 20.0);
    }
  }
}

TEST(ModelRecognizerLooseMarkers, TakeTheNearestPointWithinTheirSlackAndDoNotPoseTheModel) {
  RigidModel chest = Vest();
  chest.marker_slack_mm.assign(chest.markers_mm.size(), 0.0);
  chest.marker_slack_mm[3] = 40.0;  // marker 3 rides loose (an acromion marker)
  const Rigid3 pose{Mat3d(1.0), Vec3d(0, 0, 1000)};
  std::vector<Vec3d> points;
  for (const Vec3d& m : chest.markers_mm) points.push_back(pose * m);
  points[3] += Vec3d(0, 25, 10);  // 27 mm off its taught place
  ModelRecognizer recognizer({chest});
  std::vector<ModelMatch> matches;
  recognizer.Recognize(points, &matches);
  ASSERT_TRUE(matches[0].found);
  EXPECT_EQ(matches[0].point_of_marker[3], 3);
  EXPECT_EQ(matches[0].num_matched, 7);
  EXPECT_LT(matches[0].rms_mm, 1e-6) << "the loose marker does not pull the pose";
  EXPECT_EQ(matches[0].marker_in_world[3], points[3]) << "a loose marker is where its point is";
  // Hidden next frame: it stays where it was last seen on the model, not at the taught place.
  points[3] = Vec3d(5000, 0, 0);
  recognizer.Recognize(points, &matches);
  EXPECT_EQ(matches[0].point_of_marker[3], -1);
  EXPECT_LT(glm::length(matches[0].marker_in_world[3] - (pose * chest.markers_mm[3] + Vec3d(0, 25, 10))), 1e-6);
  // Beyond its slack it is not taken.
  points[3] = pose * chest.markers_mm[3] + Vec3d(0, 45, 0);
  recognizer.Recognize(points, &matches);
  EXPECT_EQ(matches[0].point_of_marker[3], -1);
  // Once seen, a loose marker moves by at most the model's tolerance per frame since: a ghost
  // within its slack but 30 mm from where it was last seen (its marker hidden) is not it, and
  // does not move its last place; two frames later, 2 x tolerance away, a point is.
  ModelRecognizer gated({chest});
  std::vector<Vec3d> seen;
  for (const Vec3d& m : chest.markers_mm) seen.push_back(pose * m);
  gated.Recognize(seen, &matches);
  ASSERT_EQ(matches[0].point_of_marker[3], 3);
  std::vector<Vec3d> ghost = seen;
  ghost[3] = pose * chest.markers_mm[3] + Vec3d(0, 30, 0);
  gated.Recognize(ghost, &matches);
  EXPECT_EQ(matches[0].point_of_marker[3], -1) << "a ghost 30 mm off, tolerance 3 mm";
  EXPECT_LT(glm::length(matches[0].marker_in_world[3] - pose * chest.markers_mm[3]), 1e-6);
  std::vector<Vec3d> moved = seen;
  moved[3] = pose * chest.markers_mm[3] + Vec3d(0, 5, 0);  // 5 mm after two frames: within 2 x 3 mm
  gated.Recognize(moved, &matches);
  EXPECT_EQ(matches[0].point_of_marker[3], 3);
  // Loose markers cannot make up for missing rigid ones.
  RigidModel mostly_loose = Vest();
  mostly_loose.marker_slack_mm = {0, 0, 10, 10, 10, 10, 10};
  EXPECT_THROW(mostly_loose.Check(), std::invalid_argument);
}

// Found afresh, a deformed chest's three seen rigid markers fit its taught triangle worse (a child
// standing otherwise than in the static: 10-15 mm) than three other points of the same shape (on
// real data the back row slid one vertebra down, T2 taken for C7). Its loose shoulder markers tell
// them apart: at the true pose they find their points, at the other they miss them.
TEST(ModelRecognizerLooseMarkers, OfTwoFreshPosesOfAsManyMarkersTheOneItsLooseMarkersConfirmWins) {
  RigidModel chest{"chest", {{0, 0, 0}, {0, -250, 0}, {0, -30, 160}, {0, -150, 180}, {-70, -170, -10}}, 12.0, -1};
  chest.skin_drift_mm = 36.0;
  chest.markers_mm.push_back({160, 0, 80});   // loose: the shoulders
  chest.markers_mm.push_back({-160, 0, 80});
  chest.marker_slack_mm = {0, 0, 0, 0, 0, 60, 60};
  const Rigid3 pose{Mat3d(1.0), Vec3d(0, 1400, 0)};
  // Seen: rigid markers 0, 2 and 4 (1 and 3 hidden), each moved off the taught layout.
  const std::array<size_t, 3> seen_rigid{0, 2, 4};
  const std::array<Vec3d, 3> deformation{Vec3d(0, 7, -4), Vec3d(0, -5, 5), Vec3d(5, 4, -5)};
  std::vector<Vec3d> points;
  for (size_t k = 0; k < 3; ++k) points.push_back(pose * (chest.markers_mm[seen_rigid[k]] + deformation[k]));
  points.push_back(pose * chest.markers_mm[5]);
  points.push_back(pose * chest.markers_mm[6]);
  // Three stray points in the exact shape of the seen triangle, 80 mm lower.
  const Vec3d lower(0, -80, 0);
  for (size_t m : seen_rigid) points.push_back(pose * (chest.markers_mm[m] + lower));
  // The precondition: the deformed true triangle fits worse than the stray one.
  std::vector<Vec3d> source, target;
  for (size_t k = 0; k < 3; ++k) {
    source.push_back(chest.markers_mm[seen_rigid[k]]);
    target.push_back(points[k]);
  }
  const auto true_fit = FitRigid(source, target);
  ASSERT_TRUE(true_fit);
  ASSERT_GT(true_fit->rms_error_mm, 4.0);
  ModelRecognizer recognizer({chest});
  std::vector<ModelMatch> matches;
  recognizer.Recognize(points, &matches);
  ASSERT_TRUE(matches[0].found);
  EXPECT_EQ(matches[0].point_of_marker[0], 0);
  EXPECT_EQ(matches[0].point_of_marker[2], 1);
  EXPECT_EQ(matches[0].point_of_marker[4], 2);
  EXPECT_EQ(matches[0].point_of_marker[5], 3);
  EXPECT_EQ(matches[0].point_of_marker[6], 4);
  EXPECT_LT(glm::length(matches[0].world_from_model.translation - pose.translation), 15.0);
}

// Found afresh (no track), three rigid markers of a model of four or more with no point near any
// of its loose markers are only three points at the right distances: a take's first frame posed a
// chest with C7, STRN and RBAK hidden on the cap's two markers and the clavicle. Not taken; one
// loose marker seen at its place makes it a pose.
TEST(ModelRecognizerLooseMarkers, ThreeRigidMarkersFoundAfreshWithNoLooseMarkerNearAreNotAPose) {
  RigidModel chest{"chest", {{0, 0, 0}, {0, -250, 0}, {0, -30, 160}, {0, -150, 180}, {-70, -170, -10}}, 12.0, -1};
  chest.markers_mm.push_back({160, 0, 80});  // loose: the shoulders
  chest.markers_mm.push_back({-160, 0, 80});
  chest.marker_slack_mm = {0, 0, 0, 0, 0, 60, 60};
  const Rigid3 pose{Mat3d(1.0), Vec3d(0, 1400, 0)};
  std::vector<Vec3d> points;
  for (size_t m : {0, 2, 4}) points.push_back(pose * chest.markers_mm[m]);
  points.push_back(Vec3d(900, 0, 0));  // elsewhere
  std::vector<ModelMatch> matches;
  ModelRecognizer bare({chest});
  bare.Recognize(points, &matches);
  EXPECT_FALSE(matches[0].found) << "three points and nothing else";
  points.push_back(pose * chest.markers_mm[5] + Vec3d(0, 10, 0));  // a shoulder, 10 mm off its place
  ModelRecognizer confirmed({chest});
  confirmed.Recognize(points, &matches);
  ASSERT_TRUE(matches[0].found);
  EXPECT_EQ(matches[0].point_of_marker[0], 0);
  EXPECT_EQ(matches[0].point_of_marker[5], 4);
  // A model without loose markers has no such evidence to ask for: its three points pose it.
  RigidModel rigid_only{"pelvis", {{0, 0, 0}, {0, -250, 0}, {0, -30, 160}, {0, -150, 180}}, 12.0, -1};
  std::vector<Vec3d> three;
  for (size_t m : {0, 1, 2}) three.push_back(pose * rigid_only.markers_mm[m]);
  ModelRecognizer plain({rigid_only});
  plain.Recognize(three, &matches);
  EXPECT_TRUE(matches[0].found);
}

// A subject stands otherwise than in the static: its chest's markers 5-10 mm off the taught layout
// in every frame. Seen whole once, that layout is learned; found afresh after its track was lost,
// the chest's three seen markers fit it exactly, and beat three other points of the taught shape
// (within 1 mm) that fit the taught layout better than the chest itself does.
TEST(ModelRecognizerTracking, AFreshSearchPosesTheModelInTheLayoutItLastShowedWhole) {
  RigidModel chest{"chest", {{0, 0, 0}, {0, -250, 0}, {0, -30, 160}, {0, -150, 180}, {-70, -170, -10}}, 12.0, -1};
  chest.skin_drift_mm = 36.0;
  const std::array<Vec3d, 5> deformation{Vec3d(0, 7, -4), Vec3d(3, -4, 2), Vec3d(0, -5, 5), Vec3d(-2, 3, 4),
                                         Vec3d(5, 4, -5)};
  const Rigid3 pose{Mat3d(1.0), Vec3d(0, 1400, 0)};
  ModelRecognizerOptions options;
  ModelRecognizer recognizer({chest}, options);
  std::vector<ModelMatch> matches;
  std::vector<Vec3d> whole;
  for (size_t m = 0; m < 5; ++m) whole.push_back(pose * (chest.markers_mm[m] + deformation[m]));
  recognizer.Recognize(whole, &matches);
  ASSERT_TRUE(matches[0].found);
  ASSERT_EQ(matches[0].num_matched, 5);
  // Gone long enough for the track to be forgotten.
  for (int f = 0; f <= options.max_track_gap_frames + 1; ++f) recognizer.Recognize(std::vector<Vec3d>{}, &matches);
  ASSERT_FALSE(matches[0].found);
  // Back with markers 0, 2 and 4 seen, beside three points of their taught shape 100 mm lower.
  const std::array<size_t, 3> seen{0, 2, 4};
  const std::array<Vec3d, 3> off{Vec3d(0.6, -0.5, 0.3), Vec3d(-0.4, 0.7, -0.5), Vec3d(0.2, 0.3, 0.8)};
  std::vector<Vec3d> points;
  for (size_t m : seen) points.push_back(whole[m]);
  for (size_t k = 0; k < 3; ++k) points.push_back(pose * (chest.markers_mm[seen[k]] + Vec3d(0, -100, 0) + off[k]));
  recognizer.Recognize(points, &matches);
  ASSERT_TRUE(matches[0].found);
  for (size_t k = 0; k < 3; ++k) EXPECT_EQ(matches[0].point_of_marker[seen[k]], static_cast<int32_t>(k)) << seen[k];
  EXPECT_LT(matches[0].rms_mm, 1e-6) << "posed in the layout it showed";
  // Forgotten with the take: a new recognizer (or ResetTracking) poses it in the taught layout.
  ModelRecognizer fresh({chest}, options);
  fresh.Recognize(points, &matches);
  ASSERT_TRUE(matches[0].found);
  EXPECT_EQ(matches[0].point_of_marker[0], 3) << "the precondition: the taught layout alone takes the other three";
}

}  // namespace
}  // namespace irmocap
