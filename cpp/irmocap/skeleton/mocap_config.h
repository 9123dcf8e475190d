#pragma once
// The actor configuration of the MoCap module (SYSTEM.md §6), one `.mocap` file per actor:
//   format = "irmocap.mocap/1"
//   [head] [spine] [distances_mm.left] [distances_mm.right] [tolerance_mm] [filter]
//   [history] [history.max_step_mm] [ik] [body] [models]
// Every parameter has a default; a file may set any subset. Unknown keys warn, bad values
// fail with the file, the key and what is allowed. Lengths in mm, angles in degrees.
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "irmocap/geometry/types.h"

namespace irmocap {

// Marker-to-marker distances along one side's limbs (measured on the actor, or by the initial pose).
struct LimbDistances {
  double shoulder_elbow_mm = 290.0;
  double elbow_wrist_mm = 250.0;
  double hip_knee_mm = 420.0;
  double knee_ankle_mm = 410.0;
  double ankle_foot_mm = 150.0;
  // A wrist band with two markers (front/back, e.g. Plug-in-Gait's WRA/WRB): their distance. The
  // wrist joint is then one of the band's markers, the same one every frame (where the band puts
  // it while hidden); SkeletonFit::wrist_band_partner is the other. 0: one marker.
  double wrist_band_mm = 0.0;
};

// Per-segment sphere-shell tolerances; 0 = the arm or leg accuracy. Markers that sit beside a
// joint change their distance with flexion by different amounts per segment (a hip marker on
// the pelvis far more than an ankle marker): a tight shell where the distance is stable keeps
// nearby extra markers (a heel beside the ankle) out.
struct SegmentTolerances {
  double shoulder_elbow_mm = 0.0;
  double elbow_wrist_mm = 0.0;
  double hip_knee_mm = 0.0;
  double knee_ankle_mm = 0.0;
  double ankle_foot_mm = 0.0;
  double wrist_band_mm = 0.0;  // the band markers' distance may differ this much (0: 10 mm)
};

// Largest plausible movement of a joint between two frames (the history check).
struct MaxStep {
  double head_mm = 60.0;
  double body_mm = 60.0;
  double elbow_mm = 100.0;
  double wrist_mm = 150.0;
  double knee_mm = 100.0;
  double ankle_mm = 120.0;
  double foot_mm = 150.0;
};

// A rigid model on a limb segment (beyond the thesis): when found, it gives `joint` directly
// (the joint's place in the model's frame), and the shell search for that joint is skipped.
struct LimbModel {
  std::string joint;               // an H-Anim limb joint: l_elbow, r_wrist, l_knee, ...
  std::string model;               // a models.toml name
  Vec3d joint_in_model_mm{0.0};
  // Where the joint above (the hip centre for a thigh's cluster, the knee for a shank's) lies in
  // the model's frame, as the static showed it: the two segments share that point, so a model
  // found turned over (a plate of three nearly isosceles) puts it far from where the segment above
  // has it. Unset: not taught (a .mocap written before, or a model on a hand-made limb).
  std::optional<Vec3d> parent_in_model_mm;
};

struct MocapConfig {
  std::string actor = "default";
  // Head (§5.6.1): skullbase = head model centroid + offset (head model frame).
  Vec3d head_offset_mm{0.0, -100.0, -30.0};
  Vec3d head_rotation_deg{0.0, 0.0, 0.0};  // user rotation offset, Euler X, Y, Z
  // Vertebrae (§5.6.3): humanoidroot = sacroiliac = body origin + offset (body frame);
  // vt10 and vl15 at fractions of vc7 -> sacroiliac, shifted along body Z for the curve.
  Vec3d root_offset_mm{0.0, -20.0, 80.0};  // the vest's central marker sits on the back: the root is in front
  double vt10_fraction = 0.4;
  double vl15_fraction = 0.7;
  double spine_curve_mm = -20.0;
  LimbDistances left, right;
  double arm_accuracy_mm = 40.0;  // sphere-shell tolerance of the arms
  double leg_accuracy_mm = 50.0;  // and of the legs
  SegmentTolerances segment_tolerance;  // overrides per segment (0 = the accuracy above)
  // The tolerances in use, segment by segment: arm (shoulder-elbow, elbow-wrist), leg
  // (hip-knee, knee-ankle, ankle-foot).
  std::array<double, 2> ArmTolerances() const;
  std::array<double, 3> LegTolerances() const;
  double WristBandTolerance() const { return segment_tolerance.wrist_band_mm > 0.0 ? segment_tolerance.wrist_band_mm : 10.0; }
  double vest_filter_radius_mm = 25.0;  // free markers this close to a model marker are dropped
  int history_depth = 5;                // past skeletons kept; <= 0 disables the history check
  // The most past skeletons kept (each a few hundred bytes; 8 million once took 3.8 GB).
  static constexpr int kMaxHistoryDepth = 100000;
  double history_factor = 1.0;          // max step x age x factor
  MaxStep max_step;
  bool ik_enabled = true;               // elbow by two-bone IK
  double tilt_max_deg = 60.0;           // a body model found afresh with its Y axis this far from up: wrong
  // How far the foot's marker may lie behind the ankle along the pelvis' forward axis, as a fraction
  // of the ankle-foot distance: the foot points down at push-off, the pelvis leads in a turn. A
  // walk's toe stays within a quarter; a runner's went 0.35 behind at push-off (Hamner 2010), which
  // a range of motion teaches (range_of_motion.h).
  double toe_behind_fraction = 0.25;
  // The world's up in this actor's data (our world is Z up; a Y-up lab's files are read as they
  // are): the tilt rule and the models' max_tilt_deg measure against it. Taught from the static.
  Vec3d world_up{0.0, 0.0, 1.0};
  // The legs' chains start at the hip joint centres (in the pelvis model's frame) instead of the
  // hip markers: an ASIS marker's distance to the knee changes by ~100 mm with hip flexion, the
  // joint centre's by a few mm. Taught from the static (Harrington et al. 2007). The skeleton's
  // hip joints stay at the hip markers (SYSTEM.md §4: the markers are the joints).
  bool hip_centres = false;
  Vec3d left_hip_centre_mm{0.0}, right_hip_centre_mm{0.0};
  // Two torso models: the pelvis model's origin and turn (Euler X Y Z) in the chest model's frame
  // as the static showed them. Where the chest is found and the pelvis is not, before the two were
  // ever seen together (a three-marker pelvis with a marker hidden in the first frame), the fitter
  // carries the pelvis there and goes on; later it carries it as they were last seen together.
  bool torso_relation = false;
  Vec3d pelvis_in_chest_mm{0.0}, pelvis_in_chest_deg{0.0};
  // The head model's turn (Euler X Y Z) in the chest's frame (or the vest's, with one torso model)
  // as the static showed them. A head turned against the chest by more than a neck can turn (see
  // SkeletonFitter::HeadTurnedBeyondANeck) is not this pose: one of the two was matched front to back.
  bool head_relation = false;
  Vec3d head_in_chest_deg{0.0};
  // Identity over time: of the limb candidates, prefer the one whose joints stay nearest to the
  // joints of the previous skeleton (within the history limits); the thesis' rule decides otherwise.
  bool prefer_continuity = true;
  // Of the candidates, only those whose joints lie within (this + the marker's last speed per
  // frame) x frames since it was seen, of where their markers are predicted, count as "the same
  // marker".
  double identity_gate_mm = 30.0;
  // A limb marker hidden for up to this many frames is predicted from its history (moving with
  // the chest or pelvis), so its chain still completes and it keeps its label; 0 disables.
  int predict_frames = 10;

  // Which rigid models (models.toml names) play which part. One rigid vest (`body_model`), or,
  // when both `chest_model` and `pelvis_model` are named, two torso models (SYSTEM.md §10):
  // shoulders and vt10 from the chest, hips, root and vl15 from the pelvis.
  std::string head_model = "head";
  std::string body_model = "vest";
  std::string chest_model;
  std::string pelvis_model;
  // Shoulder and hip markers by name in their model; empty: the thesis' rule (the two markers
  // with the largest local Y are the shoulders, the two with the smallest the hips; left = +X).
  std::string left_shoulder_marker, right_shoulder_marker, left_hip_marker, right_hip_marker;
  bool TwoTorsoModels() const { return !chest_model.empty() && !pelvis_model.empty(); }
  std::vector<LimbModel> limb_models;  // [[limb_model]] tables

  // The first problem, as "key: what is wrong and what is allowed", or nullopt.
  std::optional<std::string> Validate() const;
  // Throws FileError naming the file and the key.
  static MocapConfig Load(const std::filesystem::path& path);
  void Save(const std::filesystem::path& path) const;  // atomic
  std::string ToToml() const;
  // Every parameter, one per line, for people ("view all parameters", printable).
  std::string Listing() const;
};

}  // namespace irmocap
