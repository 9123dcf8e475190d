#pragma once
// SkeletonFitter: one frame's unlabeled 3D markers -> recognized models -> the 20-joint skeleton
// (SYSTEM.md §5, every step in order; the steps are in fitting_steps.h).
//
//   1 head from the head model (missing: the last head)   2 shoulders/hips from the torso model(s)
//   3 vertebrae   4 free-marker filter   5 limb chains by sphere shells   6 leg reduction
//   7 final choice (continuity first, then the thesis' rule)   8 leg-swap repair, spine-side rule
//   (for legs chosen afresh; with two torso models against the pelvis' axis)   9 elbow IK
//   (optional)   10 history check (SkeletonQueue)   11 body model problems: none, or found afresh
//   and tilted beyond tilt_max_deg -> the last valid skeleton is sent again.
//
// Not thread-safe; one fitter per actor and stream. No allocation per frame after warm-up.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "irmocap/skeleton/fitting_steps.h"
#include "irmocap/skeleton/joint_rotations.h"
#include "irmocap/skeleton/mocap_config.h"
#include "irmocap/skeleton/skeleton.h"
#include "irmocap/skeleton/skeleton_queue.h"
#include "irmocap/track/model_recognizer.h"

namespace irmocap {

enum class FitStatus : uint8_t {
  kFitted = 0,       // this frame's skeleton
  kNoBodyModel = 1,  // the torso model(s) not found: the last valid skeleton, sent again
  kBodyTilted = 2,   // a torso model found afresh leans beyond tilt_max_deg: taken as a wrong model
  kTorsoApart = 3,   // chest and pelvis further apart than a spine bends from the static's relation
};
const char* FitStatusName(FitStatus status);

struct SkeletonFit {
  FitStatus status = FitStatus::kNoBodyModel;
  Skeleton skeleton;
  // Per joint: the index of the point it was taken from, or -1 (not set, computed from a model
  // or the spine, or from the past; all -1 unless kFitted). Offline labelling reads this.
  std::array<int32_t, kNumJoints> point_of_joint{};
  // Per joint: the joint is a hidden marker's predicted position (SkeletonFitter keeps limb
  // markers moving with the chest/pelvis while hidden, up to config.predict_frames).
  std::array<bool, kNumJoints> predicted{};
  Mat3d world_from_head{1.0};  // model rotation x user offset
  // A frame per joint (H-Anim hierarchy, joint_rotations.h), for driving avatars.
  JointRotations rotations;
  bool head_from_past = false;
  bool body_predicted = false; // a torso model was not seen: its pose is the tracker's prediction
  // The torso continues the last frames' (near their poses): the tilt rule did not judge it.
  bool body_followed = false;
  // Two-marker wrist bands (distances wrist_band_mm > 0): the band's other marker's point, or -1.
  // The wrist joint is the band's followed marker, the same one every frame (hidden: where its
  // partner and the band's last state put it, predicted); the band's centre is the midpoint.
  std::array<int32_t, 2> wrist_band_partner{-1, -1};
  // Joints the history check removed, and the joints of an arm whose every chain contradicted
  // its fresh memory (not placed).
  int history_dropped = 0;
  int legs_swapped = 0;        // joints the leg-swap repair exchanged
  int joints_across_spine = 0; // leg joints dropped by the spine-side rule
  std::array<size_t, 4> candidates{};  // chains found: left arm, right arm, left leg, right leg
  bool chains_truncated = false;
};

class SkeletonFitter {
 public:
  // Throws std::invalid_argument when the config is invalid or names models/markers that are
  // not among `models`.
  SkeletonFitter(std::vector<RigidModel> models, MocapConfig config, ModelRecognizerOptions recognizer = {});

  // Recognizes the models among `points` (world mm) and fits. `frame_index` orders frames for
  // the history (ages); use consecutive numbers for consecutive frames.
  const SkeletonFit& Fit(std::span<const Vec3d> points, uint64_t frame_index);
  // Same, with the models already recognized (matches in the order of models()).
  const SkeletonFit& FitRecognized(std::span<const Vec3d> points, std::span<const ModelMatch> matches,
                                   uint64_t frame_index);

  // Applies a new configuration between frames (the UI's sliders); same model names required.
  void SetConfig(MocapConfig config);
  const MocapConfig& config() const { return config_; }
  const std::vector<RigidModel>& models() const { return recognizer_.models(); }
  const std::vector<ModelMatch>& matches() const { return matches_; }  // of the last Fit()
  // The limb search's candidates of the last frame (step 4's output), indices into its points.
  const std::vector<int32_t>& free_points() const { return free_points_; }
  const SkeletonFit& last() const { return fit_; }
  uint64_t last_frame_index() const { return last_frame_; }  // of the last Fit (0 before any)
  // Forgets the history (a new take).
  void Reset();

 private:
  void ResolveRoles();
  // Both torso poses lie near the last fitted ones (at most kTorsoFollowFrames ago, turned at
  // most the recognizer's track_max_rotation_deg and moved at most kTorsoFollowMmPerFrame per
  // frame): the same torso, not a fresh recognition.
  bool TorsoFollowed(const Rigid3& world_from_chest, const Rigid3& world_from_pelvis, uint64_t frame_index) const;
  static constexpr uint64_t kTorsoFollowFrames = 3;
  static constexpr double kTorsoFollowMmPerFrame = 150.0;   // 4.5 m/s at 30 frames/s
  struct TorsoMemory {
    Rigid3 world_from_chest, world_from_pelvis;
    uint64_t frame = 0;
    bool valid = false;
  };
  TorsoMemory torso_;
  // The pelvis carried by the chest (CarriedPelvis): reused, so no allocation per frame once warm.
  ModelMatch carried_pelvis_;
  // With the chest's pose and no pelvis pose (a three-marker pelvis with one marker hidden and no
  // track, hockey pants slid beyond the layout): the pelvis where the chest puts it, as the two
  // were the last time both had a pose. nullptr when there is no such time.
  // The pose is then corrected by the pelvis' own markers where two of them are seen
  // (CorrectByTwoSeenMarkers).
  const ModelMatch* CarriedPelvis(const ModelMatch& chest, std::span<const Vec3d> points,
                                  std::span<const ModelMatch> matches);
  // A carried pelvis moved onto its two hip markers' points, when those are the only two of its
  // rigid markers seen: each the nearest point no model took within half the marker's distance to
  // its nearest neighbour in the layout, the two as far apart as the layout has them (within the
  // model's tolerance). Turned about the carried pair's midpoint by the least rotation that aligns
  // the pair, then moved onto the seen pair's midpoint.
  void CorrectByTwoSeenMarkers(std::span<const Vec3d> points, std::span<const ModelMatch> matches, ModelMatch* m);
  std::vector<char> taken_by_a_model_;  // per point, for CorrectByTwoSeenMarkers (capacity kept)
  // Where a leg's chain starts: the hip joint centre (config.hip_centres) or the hip marker.
  Vec3d LegStart(size_t side, const Rigid3& world_from_pelvis) const;
  void FitLimbs(std::span<const Vec3d> points, std::span<const ModelMatch> matches, const fitting::Spine& spine,
                const Rigid3& world_from_pelvis, uint64_t frame_index);
  // What the memory says about a limb joint's marker now: its last offset from its parent joint,
  // moved on at the offset's last rate of change. Invalid beyond predict_frames.
  fitting::ExpectedJoint Expected(Joint joint, uint64_t frame_index) const;
  void RememberLimbs(uint64_t frame_index);
  // A limb none of whose whole chains (`whole`) follows its history (a toe hidden for longer than
  // predict_frames: no chain reaches the foot, or only through other markers, and the knee and
  // ankle seen went with it): the chains through its first joints only, as many as the history
  // follows (fitting::EndsEarlyOnTheHistory), into `ended`. One is chosen (by continuity) only
  // where the limb's choice afresh finds no whole chain either: a whole chain is evidence an ended
  // one lacks, and where whole chains disagree with the history, the history may be the wrong one
  // (a child's toe marker taken for the ankle while the ankle was hidden, the heel for the toe:
  // ended, that pick was followed for the rest of the take).
  void FindChainsEndingEarly(const Vec3d& fixed_joint, std::span<const double> segment_mm,
                             std::span<const double> tolerance_mm, std::span<const Vec3d> points,
                             std::span<const fitting::ExpectedJoint> expected, std::span<const fitting::Chain> whole,
                             std::vector<fitting::Chain>* ended);
  std::array<std::vector<fitting::Chain>, 4> ended_chains_;  // per limb as chains_, FindChainsEndingEarly's
  // A joint standing in between its parent and a child that is a real marker the history follows
  // (a knee hidden for half a second of a walk while the ankle and the toe are seen): moved onto
  // the circle of points at its last measured distances from both, to the point nearest where the
  // memory put it, once it has stood in for half of predict_frames. Its memory then goes on from
  // there (anchored_) instead of running out after predict_frames: the stand-in, extrapolated at
  // its last rate, had drifted until the seen ankle left its shell, and the seen ankle and toe
  // went with it.
  void AnchorStandIns(std::span<const Vec3d> points, const Vec3d& fixed_joint, const Joint* joints, size_t count,
                      fitting::Chain* chain, uint64_t frame_index);
  std::array<bool, kNumJoints> anchored_{};  // this frame: a stand-in AnchorStandIns placed
  // The last fitted frame's limb markers (the points of the limb joints and the bands' partners)
  // and where the pelvis' markers were.
  struct LimbPoints {
    std::array<Vec3d, 12> mm{};
    size_t count = 0;
    std::vector<Vec3d> pelvis_mm;
    uint64_t frame = 0;
    bool valid = false;
  };
  LimbPoints limb_points_;
  void RememberLimbPoints(std::span<const Vec3d> points, const ModelMatch& pelvis, uint64_t frame_index);
  // The recognizer's pelvis takes a point, away from where that pelvis marker was, that was one of
  // this actor's limb markers in the last frame (a hockey player's pelvis with three of its markers
  // hidden for a third of a second, found on a wrist band marker, an upper-arm marker and one ASIS,
  // and held for the rest of the take): not this pelvis. Marker identity holds across frames.
  bool PelvisOnLastLimbMarkers(std::span<const Vec3d> points, uint64_t frame_index) const;
  // Takes a model match of this frame (matches_) as not found, its points back to the limbs, and
  // has the recognizer look for the model afresh next frame.
  void RefuseMatch(int model_index);
  // The chain chosen by continuity (`chosen`, index into `chains`) has a stand-in whose memory is
  // anchored, and its marker is seen again: the chain with the same markers and stand-ins
  // elsewhere and a real marker there (the one nearest the stand-in) takes its place. The anchored
  // place is known to lie on a circle only, so the marker may come back well off it (a walk's knee
  // 42 mm), beyond any gate, while the shells still hold it. Its joints' memories start anew.
  int TakeBackAnchoredJoints(std::span<const fitting::Chain> chains, int chosen, size_t count, const Joint* joints,
                             std::span<const Vec3d> points);

  // Last measurement of each limb joint's marker, relative to its parent joint then.
  struct JointMemory {
    Vec3d offset_mm{0.0}, offset_velocity_mm{0.0};  // velocity per frame
    // How fast the segment's rate itself changes (mm per frame per frame), learned from its last
    // measurements: the envelope of the change between two rates, fading by kAccelerationFade a
    // measurement. A joint hidden while its segment starts to swing is that far off its line.
    double acceleration_mm = 0.0;
    uint64_t frame = 0;
    int confirmed = 0;  // consecutive measurements that agreed with the memory
    bool valid = false, has_velocity = false;
    // The last state is a stand-in AnchorStandIns placed, not a measurement: its marker, seen
    // again, may lie anywhere on the circle it was put on (TakeBackAnchoredJoints).
    bool anchored = false;
  };
  // A memory stands in for a hidden marker only once this many measurements agreed with it: one
  // wrong pick (a ghost) must not lock out the real marker for predict_frames.
  static constexpr int kConfirmedToStandIn = 3;
  static constexpr double kAccelerationFade = 0.8;
  // This frame's chosen limb joints and their parents (before IK), for the memory, and whether
  // each agreed with what the memory expected.
  std::array<Vec3d, kNumJoints> chain_position_{}, chain_parent_{};
  std::array<bool, kNumJoints> agreed_{};
  std::array<bool, kNumJoints> set_before_history_{};  // step 10: which joints the limbs' steps had set
  // This frame: a joint whose marker identity was changed on evidence that outranks the history
  // (a wrist band's two markers against a followed marker that never had a partner). The history
  // step does not drop it, and its memory starts anew (no rate from the old marker). Also a joint
  // whose parent was just anchored or taken back (AnchorStandIns, TakeBackAnchoredJoints): its
  // marker is the same, but its offset from the moved parent jumps.
  std::array<bool, kNumJoints> identity_changed_{};
  std::array<fitting::ExpectedJoint, kNumJoints> expected_{};
  // This frame's leg shells (segment length and tolerance per leg joint), kept for the legs'
  // choice after both arms are chosen.
  std::array<std::array<double, 3>, 2> leg_segment_mm_{}, leg_tolerance_mm_{};
  std::array<double, 2> leg_misfit_{};
  int arm_joints_refused_ = 0;  // this frame's arms not placed: every chain contradicted a fresh memory
  std::array<bool, 2> arm_refused_{};  // per arm: refused in frame arm_refused_frame_ (one frame at a time)
  std::array<uint64_t, 2> arm_refused_frame_{};
  bool pelvis_layout_followed_ = false;  // this frame's pelvis match: ModelMatch::layout_followed
  // The last wrist band per side, moved along with the marker seen where only one is.
  struct BandMemory {
    std::array<Vec3d, 2> marker{};  // [0]: the followed marker (the wrist joint), [1]: the other
    Vec3d elbow{0.0};               // where the elbow was then: the band moves along with it
    // The band centre's move per frame between its last two states (0 until it has two).
    Vec3d velocity_mm_per_frame{0.0};
    bool paced = false;  // velocity_mm_per_frame is known
    uint64_t frame = 0;
    bool valid = false;
  };
  std::array<BandMemory, 2> band_{};
  // The wrist joint of a two-marker band: the band's followed marker, measured or (hidden) where
  // the other one and the band's last state put it; sets the wrist, its point, wrist_band_partner.
  void FollowWristBand(size_t side, std::span<const Vec3d> points, const fitting::Chain& arm, uint64_t frame_index);
  std::array<JointMemory, kNumJoints> memory_{};
  // Whether the head model and the chest, both found in this frame, are turned against each other
  // by more than a neck can turn them from where the static had them (config head_relation).
  bool HeadTurnedBeyondANeck(std::span<const ModelMatch> matches) const;
  // Whether the head model's pose (if any) lies where a head can be on the chest found with it.
  bool HeadOnTheTorso(std::span<const ModelMatch> matches) const;
  // The pelvis' origin, in the chest's frame, lies within 1.5 spine lengths (the static's chest to
  // pelvis offset) of where the static put it: a spine's bend keeps it there, a chest found on the
  // legs does not. True without the static's relation (nothing to judge by).
  bool TorsoTogether(const Rigid3& world_from_chest, const Rigid3& world_from_pelvis) const;
  // The recognizer's reach of the pelvis from the chest (ModelRecognizer::SetReach), from the config.
  void SetTorsoReach();
  void SetLimbClusterReach();  // after SetTorsoReach (which clears every reach)
  // Each leg segment's marker distance as measured while its marker was followed: [side][hip-knee,
  // knee-ankle, ankle-foot] = {shortest, longest}. Starts at the taught length and grows with
  // every length measured on a marker the history followed (and fades back towards the taught
  // length, 1 mm per frame, where nothing is measured); the shell searched is this range grown by
  // the tolerance. Learned from the take itself: flexion changes the distance between skin
  // markers (a child's knee-ankle distance shrinks by 30 mm in swing), pelvis markers on sliding
  // clothing move the hip centres, by amounts no static shows. The foot (ankle-foot) is a rigid
  // bone and keeps its taught shell: LearnLegRanges widens the thigh and shank only.
  std::array<std::array<std::array<double, 2>, 3>, 2> leg_range_mm_{};
  // Per leg: frames without a knee (the leg lost), up to kLostLegWideningFrames, one less per frame
  // with one; its thigh's shell widens by half a tolerance per frame counted.
  static constexpr int kLostLegWideningFrames = 4;
  std::array<int, 2> leg_lost_frames_{};
  std::array<bool, 2> leg_widened_{};  // this frame's thigh shell was widened (leg_lost_frames_ > 0)
  void ResetLegRanges();
  void LearnLegRanges();

  MocapConfig config_;
  ModelRecognizer recognizer_;
  int head_index_ = -1, chest_index_ = -1, pelvis_index_ = -1;
  std::array<int, 2> shoulder_markers_{}, hip_markers_{};
  std::array<int, kNumJoints> limb_model_of_{};  // model index giving a limb joint, or -1
  SkeletonQueue queue_;
  SkeletonFit fit_, last_valid_;
  bool has_last_valid_ = false;
  uint64_t last_frame_ = 0;
  // The last head, for frames without the head model.
  Vec3d last_head_{0.0};
  Mat3d last_head_rotation_{1.0};
  bool has_last_head_ = false;
  // Scratch, reused every frame.
  std::vector<ModelMatch> matches_;
  std::vector<int32_t> free_points_;
  std::array<std::vector<fitting::Chain>, 4> chains_;
};

}  // namespace irmocap
