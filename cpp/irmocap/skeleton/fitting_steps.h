#pragma once
// The steps of skeleton fitting (SYSTEM.md §5, thesis §5.5.2 and §5.6), one named function each,
// in processing order. SkeletonFitter chains them; tests exercise each rule on its own.
//
// Frames: the world is right-handed with Z up; a torso model's local frame is H-Anim's
// (X to the actor's left, Y up, Z forward). In one-vest mode the chest and the pelvis are the
// same model.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "irmocap/geometry/rigid3.h"
#include "irmocap/skeleton/mocap_config.h"
#include "irmocap/skeleton/skeleton.h"
#include "irmocap/track/rigid_model.h"

namespace irmocap::fitting {

// --- Step 1: head (§5.6.1) -----------------------------------------------------------------
// Rotation matrix of Euler angles in degrees, applied X first, then Y, then Z (R = Rz Ry Rx).
Mat3d RotationFromEulerXyzDeg(const Vec3d& euler_deg);
// Its inverse: R = Rz * Ry * Rx -> (x, y, z) degrees, y in [-90, 90].
Vec3d EulerXyzDegFromRotation(const Mat3d& rotation);
struct HeadPose {
  Vec3d skullbase_mm{0.0};
  Mat3d world_from_head{1.0};  // model rotation x user rotation offset
};
// skullbase = head model position (centroid or its position marker) + offset in the head frame.
HeadPose HeadFromModel(const ModelMatch& head, const MocapConfig& config);

// --- Step 2: shoulders and hips (§5.6.2) ----------------------------------------------------
// Model marker indices [left, right]. The thesis' rule: the two markers with the largest
// local Y (shoulders) or the smallest (hips); of the two, the one with larger local X is left.
// A name given in the config overrides the rule for that marker. Throws std::invalid_argument
// when a named marker is not in the model or the model has fewer than 2 candidates.
std::array<int, 2> ShoulderMarkers(const RigidModel& chest, const MocapConfig& config);
std::array<int, 2> HipMarkers(const RigidModel& pelvis, const MocapConfig& config);

// --- Step 3: vertebrae (§5.6.3) ---------------------------------------------------------------
struct Spine {
  Vec3d vc7_mm{0.0}, vt10_mm{0.0}, vl15_mm{0.0}, root_mm{0.0};  // root = humanoidroot = sacroiliac
};
// humanoidroot = sacroiliac = pelvis origin + root offset (pelvis frame); vc7 = shoulder midpoint;
// vt10 and vl15 at the configured fractions of vc7 -> root, shifted by the spine curve along
// the chest's (vt10) and the pelvis' (vl15) local Z.
Spine Vertebrae(const Vec3d& left_shoulder_mm, const Vec3d& right_shoulder_mm, const Rigid3& world_from_chest,
                const Rigid3& world_from_pelvis, const MocapConfig& config);

// --- Step 4: free-marker filter (§5.5.6.4) ------------------------------------------------
// The points no found model uses and that lie farther than `radius_mm` from every marker of
// every found (or predicted) model (its theoretical position, hidden markers included).
void FreeMarkers(std::span<const Vec3d> points, std::span<const ModelMatch> models, double radius_mm,
                 std::vector<int32_t>* free_points);

// --- Step 5: limb chains by sphere shells (§5.6.4.1-3) -------------------------------------
// One generic routine for all four limbs: the joints after the fixed one (shoulder or hip).
inline constexpr size_t kMaxChainJoints = 3;  // leg: knee, ankle, foot; arm: elbow, wrist
inline constexpr int32_t kStandIn = -2;       // a chain joint at a hidden marker's predicted place
inline constexpr int32_t kFromModel = -3;     // a chain joint given by a rigid model on the limb
struct Chain {
  std::array<int32_t, kMaxChainJoints> points{-1, -1, -1};  // per joint after the fixed one
  std::array<Vec3d, kMaxChainJoints> stand_in_mm{};         // where points[j] is kStandIn or kFromModel
  bool IsStandIn(size_t j) const { return points[j] == kStandIn; }
  bool IsFromModel(size_t j) const { return points[j] == kFromModel; }
  // The joint is a limb model's, or hangs on one (the marker after a cluster's ankle): it is on the
  // model's side of the body, whichever side of the spine it lies (a runner's toe tip crosses the
  // pelvis' midline at foot strike, under the other hip).
  bool SidedByModel(size_t j) const { return IsFromModel(j) || (j > 0 && IsFromModel(j - 1)); }
  const Vec3d& Position(std::span<const Vec3d> all_points, size_t j) const {
    return points[j] < 0 ? stand_in_mm[j] : all_points[static_cast<size_t>(points[j])];
  }
};
struct ChainSearch {
  size_t max_chains = 4096;  // bounds the work on pathological clouds (counted as truncated)
};
// What the history says about one joint of a limb (beyond the thesis: marker identity over
// time): where its marker should be relative to its parent joint (the previous joint of the
// chain, or the fixed joint), and how far a candidate may lie from there and still be the same
// marker. With `stand_in`, a chain may place the joint there when its marker is hidden.
struct ExpectedJoint {
  bool valid = false;
  Vec3d offset_from_parent_mm{0.0};
  double gate_mm = 0.0;
  bool stand_in = false;
  // A rigid model on the limb gives this joint (beyond the thesis): the chain takes it as the
  // only candidate, without the shell search.
  std::optional<Vec3d> from_model_mm;
  // The gate without the segment's acceleration: whether a marker taken agrees with the memory
  // (its confirmations let it stand in for the marker); the wider gate only lets a real marker in.
  double agree_gate_mm = 0.0;
};
// Every free point inside the shell (segment length +- tolerance, one per segment) around the
// parent becomes a child candidate; each candidate forks a chain (parents copied); no point
// twice in a chain; chains that cannot be completed are dropped (but a chain ends after a joint a
// limb model gives, its later joints -1, where no chain goes on from there). `segment_mm.size()` joints per
// chain. `expected` (optional, one per joint) adds the stand-in candidates. Returns false when
// the search stopped at `max_chains`.
bool FindChains(const Vec3d& fixed_joint_mm, std::span<const double> segment_mm, std::span<const double> tolerance_mm,
                std::span<const Vec3d> points, std::span<const int32_t> free_points, std::vector<Chain>* chains,
                const ChainSearch& search = {}, std::span<const ExpectedJoint> expected = {});
// The same tolerance for every segment (the thesis' arm/leg accuracy).
bool FindChains(const Vec3d& fixed_joint_mm, std::span<const double> segment_mm, double tolerance_mm,
                std::span<const Vec3d> points, std::span<const int32_t> free_points, std::vector<Chain>* chains,
                const ChainSearch& search = {});
// Number of joints of `chain` taken from real points or limb models (not stand-ins).
int RealJoints(const Chain& chain, size_t joints);
// Every one of the first `joints` joints is a real point or a limb model's, or the chain ended
// after a limb model's joint (FindChains): what a chain chosen afresh must be.
bool RealOrEndedAfterModel(const Chain& chain, size_t joints);

// --- Step 6: leg reduction (§5.6.4.4), in pelvis-local coordinates --------------------------
// Drops leg chains whose knee lies above the hip, ankle above the knee, or toe not in front of
// the ankle (beyond the thesis: more than `toe_behind_fraction` of the foot behind it along the
// pelvis' forward axis; MocapConfig::toe_behind_fraction), and (beyond the thesis) whose foot
// folds back onto the shank: more than 135 deg between knee->ankle and ankle->toe (full
// dorsiflexion is ~120). Arm chains are not reduced.
void ReduceLegs(const Vec3d& hip_mm, const Rigid3& world_from_pelvis, std::span<const Vec3d> points,
                std::vector<Chain>* legs, double toe_behind_fraction = 0.25);

// --- Step 7: final choice (§5.6.4.5) ------------------------------------------------------
// Distance of a point from the spine line vc7 -> root (extended both ways).
double DistanceFromSpineLine(const Spine& spine, const Vec3d& p_mm);
// Arm: the candidate whose elbow and wrist are farthest from the body (sum of distances from
// the spine line). Leg: the one whose knee and ankle are closest to the downward extension of
// the spine. Index into `chains`, or -1 when empty.
int ChooseArm(const Spine& spine, std::span<const Vec3d> points, std::span<const Chain> arms);
// A leg chosen afresh: the chain whose segments best match the leg's shells (its lengths as
// taught and learned, in units of each segment's tolerance); of chains that match about equally
// well (within a quarter of a tolerance in all), the thesis' rule: the one nearest the spine line.
// A real leg's segments hold their lengths to a few mm; another limb's markers or a foot's
// neighbours (heel, thigh and shank markers) fit a shell only by chance, anywhere within it.
// How far a chain's segments are from its shells: sum over the segments of (length - taught) over
// the segment's tolerance, squared (the segments up to the first joint the chain lacks).
double ChainMisfit(const Vec3d& fixed_joint_mm, std::span<const double> segment_mm, std::span<const double> tolerance_mm,
                   std::span<const Vec3d> points, const Chain& chain);
// ChainMisfit of a leg (hip -> knee -> ankle -> metatarsal).
double LegMisfit(const Vec3d& hip, std::span<const double, 3> segment_mm, std::span<const double, 3> tolerance_mm,
                 std::span<const Vec3d> points, const Chain& leg);
int ChooseLeg(const Spine& spine, const Vec3d& hip, std::span<const double, 3> segment_mm,
              std::span<const double, 3> tolerance_mm, std::span<const Vec3d> points, std::span<const Chain> legs);
// Identity over time (beyond the thesis): of the candidates whose joints all lie within their
// gate of where `expected` puts them (joints without an expectation are skipped), the one with
// the most real points, then the smallest total distance. -1 when no candidate qualifies (the
// thesis' rule decides then). A candidate qualifies only with a real point where the history
// expects one, or a limb model's joint: a stand-in lies where its expectation puts it, so a chain
// of a wrong marker where nothing is expected and stand-ins below it (a finger marker in a thigh's
// shell taken for the knee, the ankle and foot standing in) would agree with the history by
// construction. A chain that ended early (below) is judged up to its end.
int ChooseByContinuity(const Vec3d& fixed_joint_mm, std::span<const Vec3d> points, std::span<const Chain> chains,
                       size_t joints, std::span<const ExpectedJoint> expected);
// A chain that ends early (beyond the thesis): its first joints found, the rest -1 where neither
// a marker nor a stand-in is (a toe hidden for longer than the history stands in for it, which
// took the knee and the ankle with it). Only the history may choose one: whether the first
// `joints` joints of `chain` are each a real point or a limb model's, each with an expectation and
// within its gate. No stand-in: an ankle measured from a knee standing in for longer and longer
// keeps a memory that drifts with it (a child's right leg then took the left leg's markers, by an
// ankle's memory no chain had measured from a real knee for 10 frames). A chain chosen afresh must
// be whole (RealOrEndedAfterModel).
bool EndsEarlyOnTheHistory(const Vec3d& fixed_joint_mm, std::span<const Vec3d> points, const Chain& chain,
                           size_t joints, std::span<const ExpectedJoint> expected);

// --- Step 8: validation (§5.6.5) ------------------------------------------------------------
// +1 when p lies on the actor's left of the plane through the spine line that contains the
// pelvis' forward (Z) axis, -1 on the right, 0 on it.
int SideOfSpine(const Spine& spine, const Rigid3& world_from_pelvis, const Vec3d& p_mm);
// Swapped leg joints: where the left leg's joint lies right of the spine and the right leg's
// same joint lies left of it (e.g. left hip, right knee, left ankle), the two are exchanged.
// Legs: chains (knee, ankle, foot) or -1 entries. Returns the number of swapped joints.
int RepairSwappedLegs(const Spine& spine, const Rigid3& world_from_pelvis, std::span<const Vec3d> points,
                      Chain* left_leg, Chain* right_leg);
// Drops (sets -1) the leg joints lying on the other side of the spine than the leg's hip.
int DropLegJointsAcrossSpine(const Spine& spine, const Rigid3& world_from_pelvis, std::span<const Vec3d> points,
                             int hip_side, Chain* leg);

// --- Wrist band (beyond the thesis) ------------------------------------------------------
// The second marker of a two-marker wrist band: a free point other than the wrist marker and the
// elbow's at the band distance (+- band tolerance) from the wrist marker and at the elbow-wrist
// distance (+- its tolerance) from the elbow; the best band distance wins, or, when the band's
// last state predicts the partner (`expected_partner_mm`), the nearest point within `gate_mm` of
// that prediction (none there: the best band distance again). -1 when none.
// How well two points fit a wrist band, in tolerances squared: their distance against the band's
// width, and each one's distance from the elbow against the elbow-wrist distance (a finger marker
// beside a band marker makes a pair of about the band's width, but lies farther from the elbow).
double WristBandMisfit(const Vec3d& elbow_mm, const Vec3d& a_mm, const Vec3d& b_mm, double band_mm, double band_tolerance_mm,
                       double elbow_wrist_mm, double elbow_wrist_tolerance_mm);
int32_t FindWristBandPartner(std::span<const Vec3d> points, std::span<const int32_t> free_points, int32_t wrist_point,
                             int32_t elbow_point, const Vec3d& elbow_mm, double band_mm, double band_tolerance_mm,
                             double elbow_wrist_mm, double elbow_wrist_tolerance_mm,
                             const std::optional<Vec3d>& expected_partner_mm = std::nullopt, double gate_mm = 0.0);

// --- Step 9: elbow by inverse kinematics (§5.6.5.1) ----------------------------------------
// The IK target: at the elbow's height (pelvis local Y), 300 mm behind (-Z) and 300 mm to the
// side (+X for the left arm) of the pelvis origin.
Vec3d ElbowIkTarget(const Rigid3& world_from_pelvis, const Vec3d& elbow_mm, bool left);
// The elbow on the IK circle nearest to the target, or the found elbow when the arm is straight
// or out of reach.
Vec3d ElbowByIk(const Vec3d& shoulder_mm, const Vec3d& elbow_mm, const Vec3d& wrist_mm, double upper_mm,
                double lower_mm, const Rigid3& world_from_pelvis, bool left);

// --- Step 11: body model problems (§5.5.6) ------------------------------------------------
// Angle between the body model's local Y axis and the world's up, degrees.
double BodyTiltDeg(const Rigid3& world_from_body, const Vec3d& world_up = Vec3d(0.0, 0.0, 1.0));

}  // namespace irmocap::fitting
