// One test (or more) per rule of SYSTEM.md §5, each built so that it fails when the rule goes.
#include "irmocap/skeleton/fitting_steps.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace irmocap::fitting {
namespace {

constexpr double kEps = 1e-9;

void ExpectNear(const Vec3d& a, const Vec3d& b, double tol = 1e-6) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

// The pelvis/body frame of an actor facing +X (left = +Y, up = +Z), origin at height 1 m.
Rigid3 FacingPlusX(const Vec3d& origin = Vec3d(0, 0, 1000)) {
  return Rigid3{Mat3d(Vec3d(0, 1, 0), Vec3d(0, 0, 1), Vec3d(1, 0, 0)), origin};
}

Spine UprightSpine() {
  Spine s;
  s.vc7_mm = Vec3d(0, 0, 1450);
  s.root_mm = Vec3d(0, 0, 1000);
  return s;
}

// --- Step 1 ---
TEST(Head, SkullbaseIsTheModelPositionPlusTheOffsetInTheHeadFrame) {
  ModelMatch head;
  head.found = true;
  head.position_mm = Vec3d(100, 200, 1700);
  head.world_from_model = FacingPlusX(Vec3d(0));  // head Y = world Z, head Z = world X
  MocapConfig config;
  config.head_offset_mm = Vec3d(0, -100, -30);
  const HeadPose pose = HeadFromModel(head, config);
  ExpectNear(pose.skullbase_mm, Vec3d(100 - 30, 200, 1700 - 100));
  // The user rotation offset is applied after the model rotation.
  config.head_rotation_deg = Vec3d(0, 0, 90);
  const HeadPose rotated = HeadFromModel(head, config);
  ExpectNear(rotated.world_from_head * Vec3d(1, 0, 0), head.world_from_model.rotation * Vec3d(0, 1, 0));
}

TEST(Head, EulerAnglesApplyXThenYThenZ) {
  const Mat3d r = RotationFromEulerXyzDeg(Vec3d(90, 0, 90));
  // X first: y -> z; then Z by 90: z stays z. And x -> (Z 90) -> y.
  ExpectNear(r * Vec3d(0, 1, 0), Vec3d(0, 0, 1));
  ExpectNear(r * Vec3d(1, 0, 0), Vec3d(0, 1, 0));
  EXPECT_TRUE(IsRotation(r));
}

TEST(Head, EulerAnglesFromARotationGiveItBack) {
  for (const Vec3d& deg : {Vec3d(10, -20, 30), Vec3d(-170, 80, 5), Vec3d(0, 0, 0), Vec3d(35, -89, -120)}) {
    const Mat3d r = RotationFromEulerXyzDeg(deg);
    ExpectNear(EulerXyzDegFromRotation(r), deg);
  }
  // At y = 90 degrees x and z turn about the same axis: the angles differ, the rotation does not.
  const Mat3d locked = RotationFromEulerXyzDeg(Vec3d(20, 90, 30));
  const Mat3d back = RotationFromEulerXyzDeg(EulerXyzDegFromRotation(locked));
  for (const Vec3d& v : {Vec3d(1, 0, 0), Vec3d(0, 1, 0), Vec3d(0, 0, 1)}) ExpectNear(back * v, locked * v);
}

// --- Step 2 ---
RigidModel Vest() {
  return RigidModel{"vest",
                    {{0, 0, 0}, {120, -70, 120}, {-120, -70, 120}, {170, 470, 0}, {-170, 470, 0}, {0, 360, 120}},
                    5.0,
                    0,
                    {"sacrum", "lasi", "rasi", "lsho", "rsho", "strn"}};
}

TEST(ShouldersAndHips, LargestLocalYAreShouldersSmallestAreHipsLeftIsPlusX) {
  MocapConfig config;
  EXPECT_EQ(ShoulderMarkers(Vest(), config), (std::array<int, 2>{3, 4}));
  EXPECT_EQ(HipMarkers(Vest(), config), (std::array<int, 2>{1, 2}));
  // Mirror the X coordinates: left and right exchange.
  RigidModel mirrored = Vest();
  for (Vec3d& m : mirrored.markers_mm) m.x = -m.x;
  EXPECT_EQ(ShoulderMarkers(mirrored, config), (std::array<int, 2>{4, 3}));
}

TEST(ShouldersAndHips, NamedMarkersOverrideTheRuleAndUnknownNamesFail) {
  MocapConfig config;
  config.left_shoulder_marker = "strn";  // odd but explicit
  EXPECT_EQ(ShoulderMarkers(Vest(), config)[0], 5);
  EXPECT_EQ(ShoulderMarkers(Vest(), config)[1], 3) << "the other shoulder: the highest marker left";
  config.left_hip_marker = "nope";
  EXPECT_THROW(HipMarkers(Vest(), config), std::invalid_argument);
}

// --- Step 3 ---
TEST(Vertebrae, RootFromPelvisOffsetVc7MidShouldersAndFractionsWithCurve) {
  MocapConfig config;
  config.root_offset_mm = Vec3d(0, -20, 80);
  config.vt10_fraction = 0.4;
  config.vl15_fraction = 0.7;
  config.spine_curve_mm = -20;
  const Rigid3 body = FacingPlusX();
  const Spine s = Vertebrae(Vec3d(0, 170, 1470), Vec3d(0, -170, 1470), body, body, config);
  ExpectNear(s.root_mm, Vec3d(80, 0, 980));
  ExpectNear(s.vc7_mm, Vec3d(0, 0, 1470));
  const Vec3d down = s.root_mm - s.vc7_mm;
  ExpectNear(s.vt10_mm, s.vc7_mm + 0.4 * down + Vec3d(-20, 0, 0));
  ExpectNear(s.vl15_mm, s.vc7_mm + 0.7 * down + Vec3d(-20, 0, 0));
}

// --- Step 4 ---
TEST(FreeMarkerFilter, DropsModelPointsAndPointsNearAnyTheoreticalModelMarker) {
  ModelMatch vest;
  vest.found = true;
  vest.point_of_marker = {0, -1};                                   // marker 1 hidden
  vest.marker_in_world = {Vec3d(0, 0, 1000), Vec3d(200, 0, 1000)};  // its theoretical position
  ModelMatch absent;                                                // not found: ignored
  absent.marker_in_world = {Vec3d(500, 0, 1000)};
  absent.point_of_marker = {-1};
  const std::vector<Vec3d> points = {Vec3d(0, 0, 1000), Vec3d(210, 0, 1000), Vec3d(240, 0, 1000),
                                     Vec3d(500, 0, 1000)};
  std::vector<int32_t> free_points;
  const ModelMatch models[] = {vest, absent};
  FreeMarkers(points, models, 25.0, &free_points);
  EXPECT_EQ(free_points, (std::vector<int32_t>{2, 3}));
  FreeMarkers(points, models, 0.0, &free_points);
  EXPECT_EQ(free_points, (std::vector<int32_t>{1, 2, 3})) << "radius 0: only the model's own points";
}

// --- Step 5 ---
TEST(LimbChains, EveryCandidateInTheShellForksAChain) {
  // Shoulder at the origin; two elbow candidates at 300 mm, one wrist 250 mm from each.
  const std::vector<Vec3d> points = {Vec3d(0, 300, 0), Vec3d(0, -300, 0), Vec3d(0, 300, -250),
                                     Vec3d(0, -300, -250), Vec3d(0, 0, 1000)};
  const std::vector<int32_t> free_points = {0, 1, 2, 3, 4};
  const double segments[] = {300.0, 250.0};
  std::vector<Chain> chains;
  EXPECT_TRUE(FindChains(Vec3d(0), segments, 10.0, points, free_points, &chains));
  ASSERT_EQ(chains.size(), 2u);
  EXPECT_EQ(chains[0].points[0], 0);
  EXPECT_EQ(chains[0].points[1], 2);
  EXPECT_EQ(chains[1].points[0], 1);
  EXPECT_EQ(chains[1].points[1], 3);
}

TEST(LimbChains, NoPointTwiceInAChain) {
  // Shoulder S, elbow E 300 away; the wrist shell (300 +- 10 around E) contains S's position only
  // through a point that is already the elbow's parent... build a ring E -> F -> E.
  const std::vector<Vec3d> points = {Vec3d(0, 300, 0), Vec3d(0, 600, 0)};
  const std::vector<int32_t> free_points = {0, 1};
  const double segments[] = {300.0, 300.0, 300.0};
  std::vector<Chain> chains;
  FindChains(Vec3d(0), segments, 10.0, points, free_points, &chains);
  // 0 -> 1 -> (0 again would close a ring): no complete chain of three joints.
  EXPECT_TRUE(chains.empty());
  const double two[] = {300.0, 300.0};
  FindChains(Vec3d(0), two, 10.0, points, free_points, &chains);
  ASSERT_EQ(chains.size(), 1u);
  EXPECT_EQ(chains[0].points[0], 0);
  EXPECT_EQ(chains[0].points[1], 1);
}

TEST(LimbChains, IncompleteChainsAreDroppedAndShellEdgesCount) {
  const std::vector<Vec3d> points = {Vec3d(310, 0, 0), Vec3d(290, 0, 0) + Vec3d(0, 0, -500)};
  const std::vector<int32_t> free_points = {0, 1};
  const double segments[] = {300.0, 250.0};
  std::vector<Chain> chains;
  FindChains(Vec3d(0), segments, 10.0, points, free_points, &chains);
  EXPECT_TRUE(chains.empty()) << "the elbow has no wrist: the chain is dropped";
  // The elbow exactly on the outer sphere and the wrist exactly on the inner one are inside.
  const std::vector<Vec3d> edge = {Vec3d(310, 0, 0), Vec3d(310, 0, -240)};
  FindChains(Vec3d(0), segments, 10.0, edge, free_points, &chains);
  EXPECT_EQ(chains.size(), 1u);
}

TEST(LimbChains, OnlyFreePointsAreCandidatesAndTheSearchIsBounded) {
  std::vector<Vec3d> points;
  for (int i = 0; i < 40; ++i) points.push_back(Vec3d(300.0 * std::cos(i * 0.15), 300.0 * std::sin(i * 0.15), 0));
  std::vector<int32_t> free_points;
  for (int32_t i = 0; i < 40; ++i) free_points.push_back(i);
  std::vector<Chain> chains;
  const double wide[] = {300.0, 300.0};  // a very loose shell: every pair of points is an arm
  EXPECT_FALSE(FindChains(Vec3d(0), wide, 290.0, points, free_points, &chains, ChainSearch{100}));
  EXPECT_EQ(chains.size(), 100u);
  const std::vector<int32_t> none;
  EXPECT_TRUE(FindChains(Vec3d(0), wide, 10.0, points, none, &chains));
  EXPECT_TRUE(chains.empty());
}

// --- Step 6 ---
TEST(LegReduction, KneeAboveHipAnkleAboveKneeAndToeBehindAnkleAreDropped) {
  const Rigid3 pelvis = FacingPlusX();
  const Vec3d hip(0, 120, 950);
  // points: 0 knee ok, 1 ankle ok, 2 toe ok (forward = +X), 3 knee above hip, 4 ankle above knee,
  // 5 toe behind the ankle, 6 a toe pointing down at push-off, 10 mm behind the ankle (a quarter
  // of the foot is allowed), 7 one 40 mm behind.
  const std::vector<Vec3d> points = {Vec3d(20, 120, 520), Vec3d(0, 120, 100),  Vec3d(140, 120, 50),
                                     Vec3d(0, 120, 1000), Vec3d(0, 120, 600),  Vec3d(-140, 120, 50),
                                     Vec3d(-10, 120, -30), Vec3d(-40, 120, -25)};
  std::vector<Chain> legs = {Chain{{0, 1, 2}}, Chain{{3, 1, 2}}, Chain{{0, 4, 2}},
                             Chain{{0, 1, 5}}, Chain{{0, 1, 6}}, Chain{{0, 1, 7}}};
  ReduceLegs(hip, pelvis, points, &legs);
  ASSERT_EQ(legs.size(), 2u);
  EXPECT_EQ(legs[0].points, (std::array<int32_t, 3>{0, 1, 2}));
  EXPECT_EQ(legs[1].points, (std::array<int32_t, 3>{0, 1, 6}));
  // The tests run in the pelvis frame: the same legs of an actor lying on the floor survive too.
  Rigid3 lying = FacingPlusX();
  lying.rotation = Rigid3::RotationFromAxisAngle(Vec3d(0, 1, 0) * (std::numbers::pi / 2)) * lying.rotation;
  std::vector<Vec3d> turned;
  for (const Vec3d& p : points) turned.push_back(lying * (FacingPlusX().Inverse() * p));
  std::vector<Chain> legs2 = {Chain{{0, 1, 2}}, Chain{{3, 1, 2}}};
  ReduceLegs(lying * (FacingPlusX().Inverse() * hip), lying, turned, &legs2);
  EXPECT_EQ(legs2.size(), 1u);
}

// A runner's toe tip at push-off lies 0.3-0.35 of the foot behind the ankle (a pelvis leaning
// forward, the foot pointing down and back): past the walk's quarter, within what a range of
// motion teaches (MocapConfig::toe_behind_fraction).
TEST(LegReduction, AToeBehindTheAnkleIsKeptWithinTheFractionTheRangeOfMotionTaught) {
  const Rigid3 pelvis = FacingPlusX();
  const Vec3d hip(0, 120, 950);
  const Vec3d knee(60, 120, 520), ankle(0, 120, 100);
  // 200 mm from the ankle, 0.3 of it behind (forward = +X).
  const Vec3d toe = ankle + Vec3d(-60.0, 0.0, -std::sqrt(200.0 * 200.0 - 60.0 * 60.0));
  const std::vector<Vec3d> points = {knee, ankle, toe};
  std::vector<Chain> walk = {Chain{{0, 1, 2}}};
  ReduceLegs(hip, pelvis, points, &walk);  // the default quarter
  EXPECT_TRUE(walk.empty());
  std::vector<Chain> run = {Chain{{0, 1, 2}}};
  ReduceLegs(hip, pelvis, points, &run, 0.35);
  ASSERT_EQ(run.size(), 1u);
  EXPECT_EQ(run[0].points[2], 2);
}

TEST(LegReduction, AFootFoldedBackOntoTheShankIsDropped) {
  // A shank marker (Plug-in-Gait's TIB) in front of the ankle at the foot's distance: its angle
  // knee->ankle vs ankle->marker is ~160 deg, beyond any dorsiflexion; the real toe is at ~80.
  const Rigid3 pelvis = FacingPlusX();
  const Vec3d hip(0, 120, 950);
  const Vec3d knee(20, 120, 520), ankle(0, 120, 100);
  const Vec3d shank_marker = ankle + 120.0 * glm::normalize(knee - ankle) + Vec3d(40, 0, 0);
  const Vec3d toe(125, 120, 60);
  // A foot on tiptoe (toe straight below the ankle, in front by a little) stays: plantar
  // flexion is not folding.
  const Vec3d tiptoe(30, 120, -20);
  const std::vector<Vec3d> points = {knee, ankle, toe, shank_marker, tiptoe};
  std::vector<Chain> legs = {Chain{{0, 1, 2}}, Chain{{0, 1, 3}}, Chain{{0, 1, 4}}};
  ReduceLegs(hip, pelvis, points, &legs);
  ASSERT_EQ(legs.size(), 2u);
  EXPECT_EQ(legs[0].points[2], 2);
  EXPECT_EQ(legs[1].points[2], 4);
}

// A limb cluster's joints (kFromModel) are not judged by the rules for markers: a runner's ankle
// rises above the knee in the swing. A marker after them that fails a rule ends the chain there.
TEST(LegReduction, ALimbModelsJointsStandAndTheChainEndsBeforeAFailingMarker) {
  const Rigid3 pelvis = FacingPlusX();
  const Vec3d hip(0, 120, 950);
  const Vec3d knee(120, 120, 560), ankle(-250, 120, 600);  // the heel kicked up behind
  // points: 0 a toe behind the ankle (pointing back and down in the swing: a rule for a toe chosen
  // from markers), 1 a marker ankle above the knee, 2 a knee marker.
  const std::vector<Vec3d> points = {Vec3d(-420, 120, 560), Vec3d(-250, 120, 600), Vec3d(120, 120, 560)};
  Chain models;
  models.points = {kFromModel, kFromModel, 0};
  models.stand_in_mm = {knee, ankle, Vec3d(0.0)};
  Chain model_knee;
  model_knee.points = {kFromModel, 1, 0};
  model_knee.stand_in_mm = {knee, Vec3d(0.0), Vec3d(0.0)};
  std::vector<Chain> legs = {models, model_knee, Chain{{2, 1, 0}}};
  ReduceLegs(hip, pelvis, points, &legs);
  ASSERT_EQ(legs.size(), 2u);  // the markers' chain goes, as before
  EXPECT_EQ(legs[0].points, (std::array<int32_t, 3>{kFromModel, kFromModel, -1}));
  EXPECT_EQ(legs[1].points, (std::array<int32_t, 3>{kFromModel, -1, -1}));
  EXPECT_TRUE(RealOrEndedAfterModel(legs[0], 3));
  EXPECT_TRUE(RealOrEndedAfterModel(legs[1], 3));
  EXPECT_FALSE(RealOrEndedAfterModel(Chain{{2, -1, -1}}, 3));
  EXPECT_TRUE(RealOrEndedAfterModel(Chain{{2, 1, 0}}, 3));

  // FindChains: the toe marker hidden, the cluster's knee and ankle make a chain that ends there.
  std::array<ExpectedJoint, 3> expected{};
  expected[0].from_model_mm = knee;
  expected[1].from_model_mm = ankle;
  const double segments[3] = {420.0, 410.0, 150.0};
  std::vector<Chain> chains;
  const std::vector<int32_t> none;
  EXPECT_TRUE(FindChains(hip, segments, std::array<double, 3>{25.0, 25.0, 25.0}, points, none, &chains, {}, expected));
  ASSERT_EQ(chains.size(), 1u);
  EXPECT_EQ(chains[0].points, (std::array<int32_t, 3>{kFromModel, kFromModel, -1}));
  EXPECT_EQ(chains[0].stand_in_mm[1], ankle);
}

// --- Step 7 ---
TEST(FinalChoice, ArmWithElbowAndWristFarthestFromTheBody) {
  const Spine spine = UprightSpine();
  const std::vector<Vec3d> points = {Vec3d(0, 200, 1200), Vec3d(50, 220, 950), Vec3d(0, 400, 1300),
                                     Vec3d(0, 600, 1400)};
  const Chain arms[] = {Chain{{0, 1, -1}}, Chain{{2, 3, -1}}};
  EXPECT_EQ(ChooseArm(spine, points, arms), 1);
  EXPECT_EQ(ChooseArm(spine, points, std::span<const Chain>{}), -1);
}

TEST(FinalChoice, LegWithKneeAndAnkleClosestToTheSpineExtension) {
  const Spine spine = UprightSpine();
  const std::vector<Vec3d> points = {Vec3d(0, 300, 500), Vec3d(0, 350, 80), Vec3d(0, 110, 520),
                                     Vec3d(0, 120, 90), Vec3d(140, 120, 40)};
  const Chain legs[] = {Chain{{0, 1, 4}}, Chain{{2, 3, 4}}};
  // Shells so wide that both chains fit them equally well: the thesis' rule decides.
  const Vec3d hip(0, 100, 950);
  const std::array<double, 3> segments = {450.0, 430.0, 100.0}, wide = {1e4, 1e4, 1e4};
  EXPECT_EQ(ChooseLeg(spine, hip, segments, wide, points, legs), 1);
}

TEST(FinalChoice, LegWhoseSegmentsMatchTheShellsBeatsOneNearerTheSpine) {
  // Chain 0 (the real leg, 150 mm out: a wide stance) has the taught lengths to 2 mm; chain 1,
  // nearer the spine (a hand held low and a foot), fits the shells only within 20 mm.
  const Spine spine = UprightSpine();
  const Vec3d hip(0, 100, 950);
  const std::vector<Vec3d> points = {Vec3d(0, 250, 525), Vec3d(0, 270, 80), Vec3d(0, 120, 515),
                                     Vec3d(0, 110, 90),  Vec3d(140, 270, 40), Vec3d(140, 110, 60)};
  const double l00 = glm::length(points[0] - hip), l01 = glm::length(points[1] - points[0]);
  const double l02 = glm::length(points[4] - points[1]);
  const std::array<double, 3> segments = {l00 + 2.0, l01 - 2.0, l02}, tolerance = {25.0, 25.0, 25.0};
  const Chain legs[] = {Chain{{0, 1, 4}}, Chain{{2, 3, 5}}};
  ASSERT_LT(std::abs(glm::length(points[2] - hip) - segments[0]), 25.0) << "chain 1 lies within the shells";
  ASSERT_LT(std::abs(glm::length(points[3] - points[2]) - segments[1]), 25.0);
  ASSERT_LT(std::abs(glm::length(points[5] - points[3]) - segments[2]), 25.0);
  EXPECT_EQ(ChooseLeg(spine, hip, segments, tolerance, points, legs), 0);
  EXPECT_NEAR(DistanceFromSpineLine(spine, Vec3d(0, 110, -2000)), 110.0, kEps) << "the line extends downwards";
}

ExpectedJoint Expect(const Vec3d& offset, double gate_mm, bool stand_in = false) {
  ExpectedJoint e;
  e.valid = true;
  e.offset_from_parent_mm = offset;
  e.gate_mm = e.agree_gate_mm = gate_mm;
  e.stand_in = stand_in;
  return e;
}

TEST(FinalChoice, ContinuityPrefersTheCandidateWhereTheHistoryExpectsItsMarkers) {
  const Vec3d shoulder(0, 170, 1300);
  const std::vector<Vec3d> points = {Vec3d(0, 300, 1000), Vec3d(0, 330, 760), Vec3d(0, 320, 1010),
                                     Vec3d(0, 600, 1000)};
  const Chain arms[] = {Chain{{0, 1, -1}}, Chain{{2, 3, -1}}};
  // The history: the elbow near point 2 (relative to the shoulder), the wrist near point 3
  // (relative to the elbow).
  const ExpectedJoint expected[] = {Expect(points[2] - shoulder + Vec3d(0, 2, 2), 50.0),
                                    Expect(points[3] - points[2] + Vec3d(0, -2, 1), 50.0)};
  EXPECT_EQ(ChooseByContinuity(shoulder, points, arms, 2, expected), 1);
  // Beyond the gates (or no history at all) the thesis' rule must decide: -1.
  const ExpectedJoint tight[] = {Expect(expected[0].offset_from_parent_mm, 1.0),
                                 Expect(expected[1].offset_from_parent_mm, 1.0)};
  EXPECT_EQ(ChooseByContinuity(shoulder, points, arms, 2, tight), -1);
  const ExpectedJoint nothing[2] = {};
  EXPECT_EQ(ChooseByContinuity(shoulder, points, arms, 2, nothing), -1);
  // One joint known is enough.
  const ExpectedJoint elbow_only[] = {Expect(points[0] - shoulder + Vec3d(1, 1, 1), 50.0), ExpectedJoint{}};
  EXPECT_EQ(ChooseByContinuity(shoulder, points, arms, 2, elbow_only), 0);
}

TEST(FinalChoice, AHiddenMarkersStandInCompletesTheChainButRealMarkersWin) {
  const Vec3d shoulder(0, 0, 0);
  const double segments[] = {300.0, 250.0};
  // The elbow marker is hidden; the history puts it 300 mm below the shoulder.
  const std::vector<Vec3d> points = {Vec3d(0, 0, -550)};  // only the wrist is visible
  const std::vector<int32_t> free_points = {0};
  const ExpectedJoint expected[] = {Expect(Vec3d(0, 0, -300), 30.0, true), Expect(Vec3d(0, 0, -250), 30.0, true)};
  std::vector<Chain> chains;
  FindChains(shoulder, segments, std::vector<double>{20.0, 20.0}, points, free_points, &chains, {}, expected);
  // Chains: [stand-in elbow, wrist 0] and [stand-in elbow, stand-in wrist].
  ASSERT_EQ(chains.size(), 2u);
  EXPECT_TRUE(chains[0].IsStandIn(0));
  EXPECT_EQ(chains[0].points[1], 0);
  const int chosen = ChooseByContinuity(shoulder, points, chains, 2, expected);
  ASSERT_GE(chosen, 0);
  EXPECT_EQ(chains[static_cast<size_t>(chosen)].points[1], 0) << "the real wrist beats its stand-in";
  EXPECT_EQ(RealJoints(chains[static_cast<size_t>(chosen)], 2), 1);
  // Without stand-ins the chain cannot complete.
  const ExpectedJoint no_stand_in[] = {Expect(Vec3d(0, 0, -300), 30.0), Expect(Vec3d(0, 0, -250), 30.0)};
  FindChains(shoulder, segments, std::vector<double>{20.0, 20.0}, points, free_points, &chains, {}, no_stand_in);
  EXPECT_TRUE(chains.empty());
}

TEST(FinalChoice, StandInsBelowAMarkerNobodyExpectedDoNotMakeItTheSameMarker) {
  // The knee's memory ran out; the ankle's and the foot's still stand in. A finger marker in the
  // thigh's shell, with the two stand-ins below it, lies where the history expects every joint it
  // has an expectation for: by construction, not by evidence.
  const Vec3d hip(0, 0, 1000);
  const std::vector<Vec3d> points = {Vec3d(60, 0, 560)};  // the finger marker
  Chain leg{{0, kStandIn, kStandIn}};
  leg.stand_in_mm[1] = points[0] + Vec3d(0, 0, -420);
  leg.stand_in_mm[2] = leg.stand_in_mm[1] + Vec3d(0, 150, -40);
  const ExpectedJoint expected[] = {ExpectedJoint{}, Expect(Vec3d(0, 0, -420), 30.0, true),
                                    Expect(Vec3d(0, 150, -40), 30.0, true)};
  EXPECT_EQ(ChooseByContinuity(hip, points, std::span<const Chain>(&leg, 1), 3, expected), -1);
  // The same chain with a real ankle where the history expects it is followed.
  const std::vector<Vec3d> with_ankle = {points[0], leg.stand_in_mm[1] + Vec3d(3, 0, 0)};
  Chain followed{{0, 1, kStandIn}};
  followed.stand_in_mm[2] = leg.stand_in_mm[2];
  EXPECT_EQ(ChooseByContinuity(hip, with_ankle, std::span<const Chain>(&followed, 1), 3, expected), 0);
}

TEST(FinalChoice, AChainThatEndedEarlyIsJudgedUpToItsEndAndOnlyOnTheHistory) {
  const Vec3d hip(0, 0, 1000);
  const std::vector<Vec3d> points = {Vec3d(0, 20, 550), Vec3d(0, 30, 110)};  // knee, ankle; the toe hidden
  const Chain ended{{0, 1, -1}};
  const ExpectedJoint expected[] = {Expect(points[0] - hip + Vec3d(2, 0, 0), 20.0),
                                    Expect(points[1] - points[0] + Vec3d(0, 2, 0), 20.0),
                                    Expect(Vec3d(0, 150, -60), 20.0)};
  EXPECT_EQ(ChooseByContinuity(hip, points, std::span<const Chain>(&ended, 1), 3, expected), 0)
      << "the missing toe is not compared with its expectation";
  EXPECT_TRUE(EndsEarlyOnTheHistory(hip, points, ended, 2, expected));
  EXPECT_FALSE(EndsEarlyOnTheHistory(hip, points, ended, 3, expected)) << "it ends before the third joint";
  // A joint without an expectation, or beyond its gate: not on the history.
  const ExpectedJoint no_knee[] = {ExpectedJoint{}, expected[1], expected[2]};
  EXPECT_FALSE(EndsEarlyOnTheHistory(hip, points, ended, 2, no_knee));
  const ExpectedJoint moved[] = {Expect(points[0] - hip + Vec3d(40, 0, 0), 20.0), expected[1], expected[2]};
  EXPECT_FALSE(EndsEarlyOnTheHistory(hip, points, ended, 2, moved));
  // Stand-ins only: nothing seen to follow.
  Chain stand_ins{{kStandIn, kStandIn, -1}};
  stand_ins.stand_in_mm[0] = hip + expected[0].offset_from_parent_mm;
  stand_ins.stand_in_mm[1] = stand_ins.stand_in_mm[0] + expected[1].offset_from_parent_mm;
  EXPECT_FALSE(EndsEarlyOnTheHistory(hip, points, stand_ins, 2, expected));
  // Nor a real ankle below a standing-in knee: its memory drifts with the stand-in.
  Chain below_a_stand_in{{kStandIn, 1, -1}};
  below_a_stand_in.stand_in_mm[0] = points[0];
  EXPECT_FALSE(EndsEarlyOnTheHistory(hip, points, below_a_stand_in, 2, expected));
  EXPECT_TRUE(EndsEarlyOnTheHistory(hip, points, Chain{{0, 1, -1}}, 2, expected)) << "the same, seen";
  // Chosen afresh a chain must be whole.
  EXPECT_FALSE(RealOrEndedAfterModel(ended, 3));
}

TEST(LimbChains, PerSegmentTolerancesKeepANearbyExtraMarkerOut) {
  // Knee at 450 mm below the hip, the ankle 446 mm below the knee, a heel marker beside the ankle, far from the
  // knee (491 mm): a leg accuracy of 45 mm takes both, a knee-ankle tolerance of 25 mm only the ankle.
  const Vec3d hip(0, 0, 1000);
  const std::vector<Vec3d> points = {Vec3d(0, 0, 550), Vec3d(0, 0, 104), Vec3d(-30, 0, 60), Vec3d(170, 0, 50)};
  const std::vector<int32_t> free_points = {0, 1, 2, 3};
  const double segments[] = {450.0, 446.0, 178.0};
  std::vector<Chain> chains;
  FindChains(hip, segments, 45.0, points, free_points, &chains);
  EXPECT_EQ(chains.size(), 2u);
  FindChains(hip, segments, std::vector<double>{45.0, 25.0, 25.0}, points, free_points, &chains);
  ASSERT_EQ(chains.size(), 1u);
  EXPECT_EQ(chains[0].points[1], 1);
}

// --- Step 8 ---
TEST(LegValidation, SwappedKneesAreExchanged) {
  const Spine spine = UprightSpine();
  const Rigid3 pelvis = FacingPlusX();
  // Left is +Y. 0: a knee on the left, 1: on the right; the left leg took the right knee.
  const std::vector<Vec3d> points = {Vec3d(0, 120, 520), Vec3d(0, -120, 520), Vec3d(0, 120, 90),
                                     Vec3d(0, -120, 90), Vec3d(140, 120, 40), Vec3d(140, -120, 40)};
  Chain left{{1, 2, 4}}, right{{0, 3, 5}};
  EXPECT_EQ(RepairSwappedLegs(spine, pelvis, points, &left, &right), 1);
  EXPECT_EQ(left.points, (std::array<int32_t, 3>{0, 2, 4}));
  EXPECT_EQ(right.points, (std::array<int32_t, 3>{1, 3, 5}));
  EXPECT_EQ(RepairSwappedLegs(spine, pelvis, points, &left, &right), 0) << "nothing left to repair";
}

TEST(LegValidation, JointsOnTheOtherSideOfTheSpineThanTheirHipAreDropped) {
  const Spine spine = UprightSpine();
  const Rigid3 pelvis = FacingPlusX();
  const std::vector<Vec3d> points = {Vec3d(0, -120, 520), Vec3d(0, 120, 90), Vec3d(140, 120, 40)};
  Chain left{{0, 1, 2}};  // only one leg found; its knee is the right one
  EXPECT_EQ(SideOfSpine(spine, pelvis, points[0]), -1);
  EXPECT_EQ(SideOfSpine(spine, pelvis, points[1]), +1);
  EXPECT_EQ(DropLegJointsAcrossSpine(spine, pelvis, points, +1, &left), 1);
  EXPECT_EQ(left.points, (std::array<int32_t, 3>{-1, 1, 2}));
  // A knee the left thigh's cluster gives is the left knee wherever it is (legs crossing in a run).
  Chain clustered{{kFromModel, 1, 2}};
  clustered.stand_in_mm[0] = points[0];
  EXPECT_EQ(DropLegJointsAcrossSpine(spine, pelvis, points, +1, &clustered), 0);
  Chain right{{kFromModel, -1, -1}};
  right.stand_in_mm[0] = Vec3d(0, 120, 520);
  EXPECT_EQ(RepairSwappedLegs(spine, pelvis, points, &clustered, &right), 0);
  // A marker hanging on a cluster's joint is on the cluster's side too: a runner's left toe tip
  // lands under the right hip (crossover gait) and stays the left foot's. After a marker ankle it
  // is judged as before.
  const std::vector<Vec3d> run = {Vec3d(0, 120, 520), Vec3d(0, 40, 90), Vec3d(150, -15, 40)};
  Chain left_run{{kFromModel, kFromModel, 2}};
  left_run.stand_in_mm[0] = run[0];
  left_run.stand_in_mm[1] = run[1];
  EXPECT_EQ(DropLegJointsAcrossSpine(spine, pelvis, run, +1, &left_run), 0);
  EXPECT_EQ(left_run.points[2], 2);
  Chain left_markers{{0, 1, 2}};
  EXPECT_EQ(DropLegJointsAcrossSpine(spine, pelvis, run, +1, &left_markers), 1);
  EXPECT_EQ(left_markers.points[2], -1);
}

// --- Wrist band ---
TEST(WristBand, ThePartnerIsAtTheBandDistanceAndTheForearmLength) {
  const Vec3d elbow(0, 0, 1000);
  // 0: the chain's wrist marker, 1: its band partner (80 mm away, 250 from the elbow),
  // 2: a finger marker 85 mm away but 330 from the elbow, 3: a point at the band distance and
  // forearm length that fits worse than 1.
  const std::vector<Vec3d> points = {Vec3d(40, 0, 752), Vec3d(-40, 0, 752), Vec3d(40, 0, 667),
                                     Vec3d(20, 88, 760)};
  const std::vector<int32_t> free_points = {0, 1, 2, 3};
  EXPECT_EQ(FindWristBandPartner(points, free_points, 0, -1, elbow, 80.0, 15.0, 250.0, 20.0), 1);
  const std::vector<int32_t> no_partner = {0, 2};
  EXPECT_EQ(FindWristBandPartner(points, no_partner, 0, -1, elbow, 80.0, 15.0, 250.0, 20.0), -1)
      << "the finger is too far from the elbow";
  // With the band's predicted partner position, the point there wins even if its band distance
  // fits worse; nothing within the gate: the prediction may be wrong, the band distance decides
  // again (once, a wrong prediction was kept for the rest of the trial).
  EXPECT_EQ(FindWristBandPartner(points, free_points, 0, -1, elbow, 80.0, 15.0, 250.0, 20.0, Vec3d(20, 85, 760), 30.0), 3);
  EXPECT_EQ(FindWristBandPartner(points, free_points, 0, -1, elbow, 80.0, 15.0, 250.0, 20.0, Vec3d(0, -300, 700), 30.0), 1);
  EXPECT_EQ(FindWristBandPartner(points, no_partner, 0, -1, elbow, 80.0, 15.0, 250.0, 20.0, Vec3d(0, -300, 700), 30.0), -1);
}

// --- Step 9 ---
TEST(ElbowIk, TargetIsBehindAndBesideTheBodyAtElbowHeight) {
  const Rigid3 pelvis = FacingPlusX();
  ExpectNear(ElbowIkTarget(pelvis, Vec3d(50, 200, 1250), true), Vec3d(-300, 300, 1250));
  ExpectNear(ElbowIkTarget(pelvis, Vec3d(50, -200, 1250), false), Vec3d(-300, -300, 1250));
}

TEST(ElbowIk, ElbowMovesOntoTheCircleTowardsTheTargetAndAStraightArmKeepsIt) {
  const Rigid3 pelvis = FacingPlusX();
  const Vec3d shoulder(0, 170, 1470), wrist(0, 170, 1470 - 400);
  const Vec3d found(60, 170, 1470 - 200);  // in front of the body: the target pulls it back
  const Vec3d elbow = ElbowByIk(shoulder, found, wrist, 250, 250, pelvis, true);
  EXPECT_NEAR(glm::length(elbow - shoulder), 250, 1e-6);
  EXPECT_NEAR(glm::length(elbow - wrist), 250, 1e-6);
  EXPECT_LT(elbow.x, 0.0) << "towards the target behind the body";
  const Vec3d straight_wrist(0, 170, 1470 - 500);
  ExpectNear(ElbowByIk(shoulder, found, straight_wrist, 250, 250, pelvis, true), found);
}

// --- Step 11 ---
TEST(BodyModelProblems, TiltIsTheAngleOfTheLocalYAxisFromWorldZ) {
  Rigid3 body = FacingPlusX();
  EXPECT_NEAR(BodyTiltDeg(body), 0.0, 1e-9);
  body.rotation = Rigid3::RotationFromAxisAngle(Vec3d(0, 1, 0) * (61.0 * std::numbers::pi / 180)) * body.rotation;
  EXPECT_NEAR(BodyTiltDeg(body), 61.0, 1e-9);
}

}  // namespace
}  // namespace irmocap::fitting
