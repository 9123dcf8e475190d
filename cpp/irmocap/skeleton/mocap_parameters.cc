#include "irmocap/skeleton/mocap_parameters.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

using C = MocapConfig;
using Ref = MocapParameterRef;
constexpr double kMaxLengthMm = 3000.0;   // no marker distance on a body is longer
constexpr double kMaxToleranceMm = 1000.0;
constexpr double kDepth = static_cast<double>(MocapConfig::kMaxHistoryDepth);

// name, attribute, unit, min, max, min_exclusive, meaning, field
const MocapParameter kParameters[] = {
    {"actor", "actor", "", 0, 0, false, "the actor's name", [](C& c) -> Ref { return &c.actor; }},
    {"head.offset_mm", "head_offset_mm", "mm", 0, 0, false, "skullbase = head centroid + offset (head frame)",
     [](C& c) -> Ref { return &c.head_offset_mm; }},
    {"head.rotation_deg", "head_rotation_deg", "deg", 0, 0, false, "head rotation offset, Euler X Y Z",
     [](C& c) -> Ref { return &c.head_rotation_deg; }},
    {"spine.root_offset_mm", "root_offset_mm", "mm", 0, 0, false, "humanoidroot = body origin + offset (body frame)",
     [](C& c) -> Ref { return &c.root_offset_mm; }},
    {"spine.vt10_fraction", "vt10_fraction", "", 0, 1, true, "vt10 at this fraction of vc7 -> sacroiliac",
     [](C& c) -> Ref { return &c.vt10_fraction; }},
    {"spine.vl15_fraction", "vl15_fraction", "", 0, 1, true, "vl15 at this fraction of vc7 -> sacroiliac",
     [](C& c) -> Ref { return &c.vl15_fraction; }},
    {"spine.curve_mm", "spine_curve_mm", "mm", -kMaxToleranceMm, kMaxToleranceMm, false,
     "vt10/vl15 shift along body Z (spine curve)", [](C& c) -> Ref { return &c.spine_curve_mm; }},
#define IRMOCAP_LIMB(side, key, member, meaning)                                                               \
  {"distances_mm." #side "." #key, #side "." #member, "mm", 0, kMaxLengthMm, true, meaning,                    \
   [](C& c) -> Ref { return &c.side.member; }}
    IRMOCAP_LIMB(left, shoulder_elbow, shoulder_elbow_mm, "shoulder to elbow marker"),
    IRMOCAP_LIMB(left, elbow_wrist, elbow_wrist_mm, "elbow to wrist marker"),
    IRMOCAP_LIMB(left, hip_knee, hip_knee_mm, "hip to knee marker"),
    IRMOCAP_LIMB(left, knee_ankle, knee_ankle_mm, "knee to ankle marker"),
    IRMOCAP_LIMB(left, ankle_foot, ankle_foot_mm, "ankle to foot marker"),
    {"distances_mm.left.wrist_band", "left.wrist_band_mm", "mm", 0, kMaxToleranceMm, false,
     "two-marker wrist band: their distance (0: one marker)", [](C& c) -> Ref { return &c.left.wrist_band_mm; }},
    IRMOCAP_LIMB(right, shoulder_elbow, shoulder_elbow_mm, "shoulder to elbow marker"),
    IRMOCAP_LIMB(right, elbow_wrist, elbow_wrist_mm, "elbow to wrist marker"),
    IRMOCAP_LIMB(right, hip_knee, hip_knee_mm, "hip to knee marker"),
    IRMOCAP_LIMB(right, knee_ankle, knee_ankle_mm, "knee to ankle marker"),
    IRMOCAP_LIMB(right, ankle_foot, ankle_foot_mm, "ankle to foot marker"),
    {"distances_mm.right.wrist_band", "right.wrist_band_mm", "mm", 0, kMaxToleranceMm, false,
     "two-marker wrist band: their distance (0: one marker)", [](C& c) -> Ref { return &c.right.wrist_band_mm; }},
#undef IRMOCAP_LIMB
    {"tolerance_mm.arm", "arm_accuracy_mm", "mm", 0, kMaxToleranceMm, true, "arm accuracy: sphere-shell tolerance",
     [](C& c) -> Ref { return &c.arm_accuracy_mm; }},
    {"tolerance_mm.leg", "leg_accuracy_mm", "mm", 0, kMaxToleranceMm, true, "leg accuracy: sphere-shell tolerance",
     [](C& c) -> Ref { return &c.leg_accuracy_mm; }},
#define IRMOCAP_SEGMENT(key)                                                                                   \
  {"tolerance_mm.segments." #key, "segment_tolerance." #key "_mm", "mm", 0, kMaxToleranceMm, false,           \
   "shell tolerance of this segment (0: arm/leg)", [](C& c) -> Ref { return &c.segment_tolerance.key##_mm; }}
    IRMOCAP_SEGMENT(shoulder_elbow),
    IRMOCAP_SEGMENT(elbow_wrist),
    IRMOCAP_SEGMENT(hip_knee),
    IRMOCAP_SEGMENT(knee_ankle),
    IRMOCAP_SEGMENT(ankle_foot),
    IRMOCAP_SEGMENT(wrist_band),
#undef IRMOCAP_SEGMENT
    {"filter.vest_radius_mm", "vest_filter_radius_mm", "mm", 0, kMaxToleranceMm, false, "free-marker filter radius",
     [](C& c) -> Ref { return &c.vest_filter_radius_mm; }},
    {"history.depth", "history_depth", "frames", -1, kDepth, false, "past skeletons kept; <= 0 disables the check",
     [](C& c) -> Ref { return &c.history_depth; }},
    {"history.factor", "history_factor", "", 0, 100, true, "allowed step = max step x age x factor",
     [](C& c) -> Ref { return &c.history_factor; }},
    {"history.identity_gate_mm", "identity_gate_mm", "mm", 0, kMaxToleranceMm, true,
     "same marker: within this of its prediction", [](C& c) -> Ref { return &c.identity_gate_mm; }},
    {"history.prefer_continuity", "prefer_continuity", "", 0, 0, false, "keep limb markers from frame to frame",
     [](C& c) -> Ref { return &c.prefer_continuity; }},
    {"history.predict_frames", "predict_frames", "frames", 0, kDepth, false,
     "hidden limb markers predicted this long; 0 = off", [](C& c) -> Ref { return &c.predict_frames; }},
#define IRMOCAP_STEP(key)                                                                                      \
  {"history.max_step_mm." #key, "max_step." #key "_mm", "mm", 0, 10 * kMaxLengthMm, true,                     \
   "largest movement per frame", [](C& c) -> Ref { return &c.max_step.key##_mm; }}
    IRMOCAP_STEP(head),
    IRMOCAP_STEP(body),
    IRMOCAP_STEP(elbow),
    IRMOCAP_STEP(wrist),
    IRMOCAP_STEP(knee),
    IRMOCAP_STEP(ankle),
    IRMOCAP_STEP(foot),
#undef IRMOCAP_STEP
    {"ik.enabled", "ik_enabled", "", 0, 0, false, "elbow by two-bone IK", [](C& c) -> Ref { return &c.ik_enabled; }},
    {"body.tilt_max_deg", "tilt_max_deg", "deg", 0, 180, true, "reject a body model found afresh beyond this tilt",
     [](C& c) -> Ref { return &c.tilt_max_deg; }},
    {"legs.toe_behind_fraction", "toe_behind_fraction", "", 0, 1, false,
     "the foot marker may lie this fraction of the foot behind the ankle (pelvis forward axis)",
     [](C& c) -> Ref { return &c.toe_behind_fraction; }},
    {"body.world_up", "world_up", "", 0, 0, false, "the data's up direction (tilt rule, models' max tilt)",
     [](C& c) -> Ref { return &c.world_up; }},
    {"body.hip_centres", "hip_centres", "", 0, 0, false, "legs start at the hip joint centres (not the markers)",
     [](C& c) -> Ref { return &c.hip_centres; }},
    {"body.left_hip_centre_mm", "left_hip_centre_mm", "mm", 0, 0, false, "left hip joint centre (pelvis model frame)",
     [](C& c) -> Ref { return &c.left_hip_centre_mm; }},
    {"body.right_hip_centre_mm", "right_hip_centre_mm", "mm", 0, 0, false, "right hip joint centre (pelvis model frame)",
     [](C& c) -> Ref { return &c.right_hip_centre_mm; }},
    {"body.torso_relation", "torso_relation", "", 0, 0, false,
     "the pelvis' place in the chest's frame is known (from the static)", [](C& c) -> Ref { return &c.torso_relation; }},
    {"body.pelvis_in_chest_mm", "pelvis_in_chest_mm", "mm", 0, 0, false, "pelvis model origin (chest model frame)",
     [](C& c) -> Ref { return &c.pelvis_in_chest_mm; }},
    {"body.pelvis_in_chest_deg", "pelvis_in_chest_deg", "deg", 0, 0, false,
     "pelvis model turn in the chest model frame, Euler X Y Z", [](C& c) -> Ref { return &c.pelvis_in_chest_deg; }},
    {"body.head_relation", "head_relation", "", 0, 0, false,
     "the head's turn in the chest's frame is known (from the static)", [](C& c) -> Ref { return &c.head_relation; }},
    {"body.head_in_chest_deg", "head_in_chest_deg", "deg", 0, 0, false,
     "head model turn in the chest (or vest) model frame, Euler X Y Z", [](C& c) -> Ref { return &c.head_in_chest_deg; }},
    {"body.left_shoulder_marker", "left_shoulder_marker", "", 0, 0, false, "marker name; empty: largest local Y",
     [](C& c) -> Ref { return &c.left_shoulder_marker; }},
    {"body.right_shoulder_marker", "right_shoulder_marker", "", 0, 0, false, "marker name; empty: largest local Y",
     [](C& c) -> Ref { return &c.right_shoulder_marker; }},
    {"body.left_hip_marker", "left_hip_marker", "", 0, 0, false, "marker name; empty: smallest local Y",
     [](C& c) -> Ref { return &c.left_hip_marker; }},
    {"body.right_hip_marker", "right_hip_marker", "", 0, 0, false, "marker name; empty: smallest local Y",
     [](C& c) -> Ref { return &c.right_hip_marker; }},
    {"models.head", "head_model", "", 0, 0, false, "head model (models.toml name)",
     [](C& c) -> Ref { return &c.head_model; }},
    {"models.body", "body_model", "", 0, 0, false, "rigid vest model", [](C& c) -> Ref { return &c.body_model; }},
    {"models.chest", "chest_model", "", 0, 0, false, "chest model (with pelvis: two torso models)",
     [](C& c) -> Ref { return &c.chest_model; }},
    {"models.pelvis", "pelvis_model", "", 0, 0, false, "pelvis model (with chest: two torso models)",
     [](C& c) -> Ref { return &c.pelvis_model; }},
};

std::string Number(double v) {
  std::ostringstream out;
  out << std::setprecision(17) << v;
  return out.str();
}

}  // namespace

MocapParameterKind MocapParameter::kind() const {
  MocapConfig probe;
  return static_cast<MocapParameterKind>(field(probe).index());
}

std::string_view MocapParameter::section() const {
  const std::string_view n(name);
  const size_t dot = n.rfind('.');
  return dot == std::string_view::npos ? std::string_view() : n.substr(0, dot);
}

std::string_view MocapParameter::key() const {
  const std::string_view n(name);
  const size_t dot = n.rfind('.');
  return dot == std::string_view::npos ? n : n.substr(dot + 1);
}

std::string MocapParameter::ValueText(const MocapConfig& config) const {
  const Ref ref = field(const_cast<MocapConfig&>(config));
  if (auto* d = std::get_if<double*>(&ref)) return Number(**d);
  if (auto* i = std::get_if<int*>(&ref)) return std::to_string(**i);
  if (auto* b = std::get_if<bool*>(&ref)) return **b ? "true" : "false";
  if (auto* v = std::get_if<Vec3d*>(&ref)) return "[" + Number((*v)->x) + ", " + Number((*v)->y) + ", " + Number((*v)->z) + "]";
  std::string quoted = "\"";
  for (char ch : **std::get_if<std::string*>(&ref)) {
    if (ch == '"' || ch == '\\') quoted += '\\';
    quoted += ch;
  }
  return quoted + "\"";
}

std::optional<std::string> MocapParameter::Check(const MocapConfig& config) const {
  const Ref ref = field(const_cast<MocapConfig&>(config));
  auto range = [&](double v) -> std::optional<std::string> {
    const bool low = min_exclusive ? !(v > min) : !(v >= min);
    if (!low && v <= max) return std::nullopt;
    if (min_exclusive && min == 0.0 && v <= 0.0) return StrCat(name, " = ", Number(v), ": must be positive");
    if (!min_exclusive && min == 0.0 && v < 0.0) return StrCat(name, ": must not be negative");
    return StrCat(name, " = ", Number(v), ": must be ", min_exclusive ? "more than " : "from ", Number(min),
                  min_exclusive ? " and at most " : " to ", Number(max), unit[0] ? " " : "", unit);
  };
  if (auto* d = std::get_if<double*>(&ref)) {
    if (!std::isfinite(**d)) return StrCat(name, ": must be a finite number");
    return range(**d);
  }
  if (auto* i = std::get_if<int*>(&ref)) return range(static_cast<double>(**i));
  if (auto* v = std::get_if<Vec3d*>(&ref)) {
    if (!std::isfinite((*v)->x) || !std::isfinite((*v)->y) || !std::isfinite((*v)->z)) return StrCat(name, ": must be finite");
  }
  return std::nullopt;
}

std::span<const MocapParameter> MocapParameters() { return kParameters; }

const MocapParameter* FindMocapParameter(std::string_view name_or_attribute) {
  for (const MocapParameter& p : kParameters)
    if (name_or_attribute == p.name || name_or_attribute == p.attribute) return &p;
  return nullptr;
}

}  // namespace irmocap
