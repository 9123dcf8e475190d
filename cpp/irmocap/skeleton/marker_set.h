#pragma once
// A marker set as data (`markerset.toml`, format "irmocap.markerset/1"): how a lab's marker labels
// map onto the suit's roles, so that a new set is a file, not code.
//
//   format = "irmocap.markerset/1"
//   name = "plug-in-gait"            # what users type (--markerset plug-in-gait)
//   family = "plug-in-gait"          # optional: variants of one set; the labels choose
//   markers = ["LFHD", ...]          # every label the set knows (the rest are extras: no joint)
//   [models.<name>]                  # the rigid models: one "head", and "chest" + "pelvis" or "body",
//                                    # and any number of limb clusters ("segment")
//   role = "head" | "chest" | "pelvis" | "body" | "segment"
//   markers = [...]                  # >= 3 labels
//   origin = "T10" | ["LPSI", "RPSI"]   # the model frame's origin: a marker or the centre of several
//   left = ..., right = ...          # the frame's X axis points from the centre of right to left's
//                                    # (not for a segment: its frame comes from its own markers)
//   loose = [...]                    # markers that move against the model (an acromion on a thorax)
//   hip_centres = "harrington"       # pelvis only: the legs start at the hip joint centres, from
//                                    # left/right (the ASIS) and origin (PSIS or sacrum) by
//                                    # Harrington et al. 2007's regression; default: at the hip markers
//   [joints]                         # every limb joint of the skeleton: one marker or the centre of two
//   l_shoulder = "LSHO"              # shoulders: markers of the chest (or body) model
//   l_hip = "LASI"                   # hips: markers of the pelvis (or body) model
//   l_wrist = ["LWRA", "LWRB"]       # ... elbows, wrists, knees, ankles, metatarsals
//   r_knee = { cluster = "r_thigh", at = ["R.Knee.Lat", "R.Knee.Med"] }
//                                    # a point of a limb cluster (a "segment" model): in the static
//                                    # the centre of the `at` markers, which the motion need not
//                                    # have (calibration markers); in motion the cluster's pose
//                                    # carries it (the .mocap's [[limb_model]])
//
// The frame convention of the models is H-Anim's (X to the subject's left, Y up, Z forward); "up"
// comes from the static trial. Built-in sets: BuiltinMarkerSetNames().
#include <array>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "irmocap/skeleton/skeleton.h"

namespace irmocap {

// kSegment: a cluster of >= 3 markers on one limb segment (a thigh or shank plate) whose pose
// gives joints (MarkerSet::joint_cluster).
enum class ModelRole : uint8_t { kHead, kChest, kPelvis, kBody, kSegment };
std::string_view ModelRoleName(ModelRole role);

struct MarkerSetModel {
  std::string name;  // the models.toml name it teaches
  ModelRole role = ModelRole::kHead;
  std::vector<std::string> markers;
  std::vector<std::string> origin;       // one label, or several whose centre is the origin
  std::vector<std::string> left, right;  // X axis: centre(right) -> centre(left)
  std::vector<std::string> loose;
  std::string hip_centres;  // pelvis: "harrington" or "" (the hip markers are the joints)
};

// The 14 limb joints a marker set names, in this order.
inline constexpr std::array<Joint, 14> kMarkerSetJoints = {
    Joint::kLShoulder, Joint::kRShoulder, Joint::kLHip,   Joint::kRHip,   Joint::kLElbow,
    Joint::kRElbow,    Joint::kLWrist,    Joint::kRWrist, Joint::kLKnee,  Joint::kRKnee,
    Joint::kLAnkle,    Joint::kRAnkle,    Joint::kLMetatarsal, Joint::kRMetatarsal};

struct MarkerSet {
  std::string name, family, description;
  std::string source;  // the file it came from, or "built-in <name>"
  std::vector<std::string> markers;
  std::vector<MarkerSetModel> models;
  // Per kMarkerSetJoints entry: its marker, or the two whose centre is the joint.
  // For a joint that is a point of a limb cluster: those are the static's calibration markers
  // (`at`) whose centre is the joint, and joint_cluster names the "segment" model; else "".
  std::array<std::vector<std::string>, kMarkerSetJoints.size()> joint_markers;
  std::array<std::string, kMarkerSetJoints.size()> joint_cluster;

  const MarkerSetModel* ModelWithRole(ModelRole role) const;
  const std::vector<std::string>& JointMarkers(Joint joint) const;
  // The "segment" model whose pose gives `joint`, or "" (the joint is one marker or two).
  const std::string& JointCluster(Joint joint) const;
  // The labels a static trial must have: every model marker and every joint marker (a cluster
  // joint's calibration markers too: a motion trial need not have those).
  std::vector<std::string> RequiredLabels() const;
  // The known markers that are neither model nor joint markers (finger, thigh, heel, T12, ...).
  // Those on the trunk ride on a torso model as loose markers (TeachFromLabelledStatic), so the
  // limb search never takes them; those on the limbs are no joint's, but may still be taken.
  std::vector<std::string> OtherMarkers() const;
  // Of RequiredLabels(), those not in `labels`.
  std::vector<std::string> MissingLabels(std::span<const std::string> labels) const;

  // Throws FileError naming the file and the line of what is wrong (an unknown label, a model
  // with fewer than 3 markers or fewer than 3 rigid ones, a joint or marker named twice, ...).
  static MarkerSet Load(const std::filesystem::path& path);
  // The same from text; `source` names it in messages.
  static MarkerSet Parse(std::string_view toml_text, const std::string& source);
};

// "plug-in-gait", "plug-in-gait-sacr", "cmu-41", "thesis-suit".
std::vector<std::string> BuiltinMarkerSetNames();
// The built-in's file text (to copy and edit). Throws std::invalid_argument for an unknown name.
std::string_view BuiltinMarkerSetText(std::string_view name);
MarkerSet BuiltinMarkerSet(std::string_view name);

// `name_or_path`: a built-in set's name or family (the first variant whose required labels are
// all in `labels`: Plug-in-Gait with LPSI/RPSI or with SACR), or a markerset.toml file. Throws
// std::invalid_argument saying what each variant lacks when none fits.
MarkerSet ChooseMarkerSet(const std::string& name_or_path, std::span<const std::string> labels);

}  // namespace irmocap
