#include "irmocap/skeleton/labelled_static.h"

#include <algorithm>
#include <cmath>
#include <array>
#include <map>

#include "irmocap/skeleton/fitting_steps.h"
#include "irmocap/skeleton/joint_rotations.h"
#include "irmocap/track/model_teaching.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

// Recognition and limb-search tolerances for skin-mounted markers (mm, degrees). Measured on
// the BTKData walk (chest and pelvis markers move up to ~15 mm against each other; acromion
// markers 25-30 mm against the thorax). Issue 14 replaces these with ranges learned per subject.
constexpr double kHeadToleranceMm = 5.0;
constexpr double kTorsoToleranceMm = 12.0;
constexpr double kLooseSlackMm = 60.0;
constexpr double kTorsoMaxTiltDeg = 90.0;
// Skin carries a torso marker against the others by up to ~3 tolerances over a take (a child's
// chest: 8-16 mm from its static's layout); the tracker follows that far and no further. Pelvis
// markers sit on bone (ASIS, PSIS, sacrum) and move half as far: with 3 tolerances a ghost near a
// hidden PSIS was taken in the BTKData walk (24 limb jumps in 30 runs of 10 % hidden + 5 ghosts
// against 17 with 1.5; the ice-hockey shot needs the drift: 0.968 -> 0.980 with it).
constexpr double kSkinDriftTolerances = 3.0;
constexpr double kPelvisSkinDriftTolerances = 1.5;
constexpr double kLimbAccuracyMm = 45.0;   // hip and shoulder markers sit beside their joints
constexpr double kElbowWristMm = 30.0;
constexpr double kKneeAnkleMm = 25.0;      // keeps the heel marker out of the ankle's shell
constexpr double kAnkleFootMm = 25.0;
constexpr double kWristBandMm = 15.0;      // WRA-WRB: 78 mm standing, 78-91 mm while walking
// The limb tolerances above were measured on an adult's walk (PiG_Motion-FlatFoot-One) whose legs
// (hip-knee + knee-ankle, the two sides' mean) are this long. A longer-legged subject moves its
// markers against its joints as far in proportion, and the tolerances grow with its legs (a hockey
// player 1.3 times as large: the shoulder-elbow shell lost the elbow in 68 frames of the clean shot,
// 0.982 -> 0.9999). A shorter one keeps them (the children's walks hold with them as they are).
constexpr double kToleranceReferenceLegMm = 886.0;
// A set's extra marker on the trunk (T2, T6, T12 of Plug-in-Gait) rides on the torso model it is
// nearest as a loose marker, so the limb search never takes it for an elbow. Its slack: the
// acromion's, and at most half its distance at the static to the nearest limb joint marker.
constexpr double kRidingSlackMm = kLooseSlackMm;

// The subject stands upright in a static: up runs from the feet to the head.
template <typename Centre>
Vec3d UpFromStatic(const MarkerSet& set, const Centre& centre, std::vector<std::string>* notes) {
  std::vector<std::string> feet;
  for (Joint joint : {Joint::kLAnkle, Joint::kRAnkle, Joint::kLMetatarsal, Joint::kRMetatarsal})
    for (const std::string& label : set.JointMarkers(joint)) feet.push_back(label);
  // The head's origin, or without a head model the trunk's (the chest's, the vest's).
  const MarkerSetModel* top = set.ModelWithRole(ModelRole::kHead);
  if (top == nullptr) top = set.ModelWithRole(ModelRole::kChest);
  if (top == nullptr) top = set.ModelWithRole(ModelRole::kBody);
  const Vec3d rise = centre(top->origin) - centre(feet);
  IRMOCAP_THROW_CHECK(glm::length(rise) > 500.0)
      << "the static's " << (top->role == ModelRole::kHead ? "head" : "trunk") << " is only " << glm::length(rise)
      << " mm from its feet: the subject does not stand "
      << "upright (or the labels are wrong); give the world's up instead";
  Vec3d up = glm::normalize(rise);
  static const char* const kAxis[3] = {"X", "Y", "Z"};
  for (int axis = 0; axis < 3; ++axis) {
    if (std::abs(up[axis]) >= std::cos(20.0 * 3.14159265358979 / 180.0)) {
      Vec3d snapped(0.0);
      snapped[axis] = up[axis] > 0.0 ? 1.0 : -1.0;
      if (axis != 2 || up[axis] < 0.0) {
        notes->push_back(StrCat("the static stands along ", up[axis] > 0.0 ? "+" : "-", kAxis[axis],
                                ": that is the world's up for this actor (body.world_up)"));
      }
      return snapped;
    }
  }
  notes->push_back(StrCat("the static stands along (", up.x, ", ", up.y, ", ", up.z,
                          "), no axis: that is the world's up for this actor (body.world_up)"));
  return up;
}

// Harrington et al. 2007 (J Biomech 40:595, from MRI of adults, children and children with
// cerebral palsy): the hip joint centres from the pelvis width PW (ASIS to ASIS) and depth PD
// (mid-ASIS to mid-PSIS or the sacrum), in the pelvis' frame at mid-ASIS: 0.24 PD + 9.9 mm
// posterior, 0.30 PW + 10.9 mm inferior, 0.33 PW + 7.3 mm lateral. [left, right], world mm.
std::array<Vec3d, 2> HarringtonHipCentres(const Vec3d& left_asis, const Vec3d& right_asis, const Vec3d& back) {
  const Vec3d mid = 0.5 * (left_asis + right_asis);
  const double width = glm::length(left_asis - right_asis);
  const Vec3d left = (left_asis - right_asis) / width;
  Vec3d forward = mid - back;
  forward -= left * glm::dot(forward, left);
  const double depth = glm::length(mid - back);
  IRMOCAP_THROW_CHECK(width > 50.0 && glm::length(forward) > 20.0)
      << "the pelvis markers do not span a pelvis (ASIS " << width << " mm apart, " << depth
      << " mm in front of the back markers): check their labels";
  forward = glm::normalize(forward);
  const Vec3d up = glm::cross(forward, left);  // H-Anim: X left, Y up, Z forward
  const Vec3d common = mid - (0.24 * depth + 9.9) * forward - (0.30 * width + 10.9) * up;
  const Vec3d lateral = (0.33 * width + 7.3) * left;
  return {common + lateral, common - lateral};
}

std::string Join(const std::vector<std::string>& list) {
  std::string out;
  for (const std::string& s : list) out += (out.empty() ? "" : ", ") + s;
  return out;
}


bool IsValidPosition(const Vec3d& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && !(v.x == 0.0 && v.y == 0.0 && v.z == 0.0);
}

double DistanceToSegment(const Vec3d& p, const Vec3d& a, const Vec3d& b) {
  const Vec3d ab = b - a;
  const double length2 = glm::dot(ab, ab);
  const double t = length2 > 0.0 ? std::clamp(glm::dot(p - a, ab) / length2, 0.0, 1.0) : 0.0;
  return glm::length(p - (a + t * ab));
}

// The set's extra markers that sit on the trunk become loose markers of the nearest torso model
// (chest, pelvis or body; not the head): an extra rides on a model when one of the model's rigid
// markers is nearer to it than every limb is (each limb as the bones between its joint markers:
// shoulder-elbow-wrist, hip-knee-ankle-toe). The rest (upper-arm and forearm wands, finger,
// thigh, shank, heel) stay extras. A limb's bones, not only its joint markers: a static in a
// crouch (a hockey stance, hands at the knees) puts a forearm marker nearer an ASIS than the elbow
// or the wrist, but it still lies on the forearm. Notes say which rode on which model.
void RideExtrasOnTheTorso(const MarkerSet& set, std::span<const std::string> labels, std::span<const Vec3d> points_mm,
                          const std::map<std::string, Vec3d>& p, const std::map<std::string, Rigid3>& world_from_taught,
                          TaughtActor* taught) {
  auto joint_at = [&](Joint joint) {
    Vec3d sum(0.0);
    const std::vector<std::string>& markers = set.JointMarkers(joint);
    for (const std::string& label : markers) sum += p.at(label);
    return sum / static_cast<double>(markers.size());
  };
  std::vector<std::array<Vec3d, 2>> limb_bones;
  for (const auto& chain : {std::array{Joint::kLShoulder, Joint::kLElbow, Joint::kLWrist, Joint::kLWrist},
                            std::array{Joint::kRShoulder, Joint::kRElbow, Joint::kRWrist, Joint::kRWrist},
                            std::array{Joint::kLHip, Joint::kLKnee, Joint::kLAnkle, Joint::kLMetatarsal},
                            std::array{Joint::kRHip, Joint::kRKnee, Joint::kRAnkle, Joint::kRMetatarsal}}) {
    // The shoulder's and the hip's markers are the trunk's: the first bone counts from its middle
    // on, so a trunk extra beside the acromion or the ASIS is not taken for the limb's.
    const Vec3d start = joint_at(chain[0]), elbow_or_knee = joint_at(chain[1]);
    limb_bones.push_back({0.5 * (start + elbow_or_knee), elbow_or_knee});
    for (size_t j = 1; j + 1 < chain.size(); ++j) limb_bones.push_back({joint_at(chain[j]), joint_at(chain[j + 1])});
  }
  std::vector<std::string> rode;
  for (const std::string& label : set.OtherMarkers()) {
    const auto at = std::find(labels.begin(), labels.end(), label);
    if (at == labels.end()) continue;
    const Vec3d& extra = points_mm[static_cast<size_t>(at - labels.begin())];
    if (!IsValidPosition(extra)) continue;
    double nearest_limb_mm = 1e300;
    for (const auto& [a, b] : limb_bones) nearest_limb_mm = std::min(nearest_limb_mm, DistanceToSegment(extra, a, b));
    const MarkerSetModel* best = nullptr;
    double best_mm = nearest_limb_mm;
    for (const MarkerSetModel& m : set.models) {
      if (m.role == ModelRole::kHead || m.role == ModelRole::kSegment) continue;
      for (const std::string& marker : m.markers) {
        if (std::find(m.loose.begin(), m.loose.end(), marker) != m.loose.end()) continue;
        const double d = glm::length(extra - p.at(marker));
        if (d < best_mm) best_mm = d, best = &m;
      }
    }
    if (best == nullptr) continue;
    RigidModel& model = *std::find_if(taught->models.begin(), taught->models.end(),
                                      [&](const RigidModel& r) { return r.name == best->name; });
    AddMarker(&model, world_from_taught.at(best->name), extra, label, std::min(kRidingSlackMm, 0.5 * nearest_limb_mm));
    rode.push_back(StrCat(label, " on ", best->name));
  }
  if (!rode.empty()) {
    taught->notes.push_back(StrCat("extra markers riding on the torso as loose markers (never a joint): ", Join(rode)));
  }
}

}  // namespace

TaughtActor TeachFromLabelledStatic(const MarkerSet& set, std::span<const std::string> labels,
                                    std::span<const Vec3d> points_mm, const LabelledStaticOptions& options) {
  IRMOCAP_THROW_CHECK(labels.size() == points_mm.size())
      << "TeachFromLabelledStatic: " << labels.size() << " labels for " << points_mm.size() << " points";
  const std::vector<std::string> missing = set.MissingLabels(labels);
  IRMOCAP_THROW_CHECK(missing.empty()) << "the static trial lacks " << set.name << " markers " << Join(missing)
                                       << "; label them or use another trial or marker set";
  std::map<std::string, Vec3d> p;
  std::vector<std::string> invalid;
  for (const std::string& label : set.RequiredLabels()) {
    const size_t i = static_cast<size_t>(std::find(labels.begin(), labels.end(), label) - labels.begin());
    if (!IsValidPosition(points_mm[i])) invalid.push_back(label);
    p[label] = points_mm[i];
  }
  IRMOCAP_THROW_CHECK(invalid.empty()) << "the static trial has no valid position for " << Join(invalid)
                                       << "; use a frame where every marker is seen";
  auto centre = [&](const std::vector<std::string>& of) {
    Vec3d sum(0.0);
    for (const std::string& label : of) sum += p.at(label);
    return sum / static_cast<double>(of.size());
  };
  TaughtActor taught;
  const Vec3d up = options.up ? *options.up : UpFromStatic(set, centre, &taught.notes);
  IRMOCAP_THROW_CHECK(std::isfinite(glm::length(up)) && glm::length(up) > 1e-6)
      << "TeachFromLabelledStatic: up must be a direction";

  std::map<std::string, Rigid3> world_from_taught;  // each model's frame at the static
  for (const MarkerSetModel& m : set.models) {
    std::vector<Vec3d> markers;
    for (const std::string& label : m.markers) markers.push_back(p.at(label));
    Rigid3 world_from_model;
    TeachOptions teach;
    if (m.role == ModelRole::kSegment) {
      // A limb cluster: its frame from its own markers (the centroid, towards the first, the
      // second in the XY plane); only the joint's place in it matters. A limb turns any way.
      try {
        world_from_model = FrameFromMarkers(centre(m.markers), markers[0], markers[1]);
      } catch (const std::invalid_argument&) {
        IRMOCAP_THROW_CHECK(false) << "limb cluster '" << m.name << "': its markers (" << Join(m.markers)
                                   << ") lie on a line in the static; a cluster's pose needs three not in a line";
      }
      teach.tolerance_mm = kTorsoToleranceMm;  // skin-mounted, as the torso's
      teach.max_tilt_deg = 180.0;
    } else {
      // H-Anim frame: X towards the subject's left, Y up.
      const Vec3d origin = centre(m.origin);
      const Vec3d left = centre(m.left) - centre(m.right);  // H-Anim X
      try {
        world_from_model = FrameFromMarkers(origin, origin + left, origin + 1000.0 * up);
      } catch (const std::invalid_argument&) {
        IRMOCAP_THROW_CHECK(false) << "model '" << m.name << "': its left and right markers ("
                                   << Join(m.left) << " / " << Join(m.right)
                                   << ") do not span a left-right direction across world up; check the labels";
      }
      teach.tolerance_mm = m.role == ModelRole::kHead ? kHeadToleranceMm : kTorsoToleranceMm;
      teach.max_tilt_deg = kTorsoMaxTiltDeg;
    }
    teach.skin_drift_mm =
        (m.role == ModelRole::kPelvis ? kPelvisSkinDriftTolerances : kSkinDriftTolerances) * teach.tolerance_mm;
    if (!m.loose.empty()) {
      for (const std::string& label : m.markers) {
        teach.marker_slack_mm.push_back(std::find(m.loose.begin(), m.loose.end(), label) != m.loose.end() ? kLooseSlackMm : 0.0);
      }
    }
    taught.models.push_back(TeachModel(m.name, markers, world_from_model, m.markers, teach));
    world_from_taught[m.name] = world_from_model;
  }
  RideExtrasOnTheTorso(set, labels, points_mm, p, world_from_taught, &taught);

  MocapConfig& config = taught.config;
  config.actor = options.actor;
  const MarkerSetModel* head = set.ModelWithRole(ModelRole::kHead);
  config.head_model = head != nullptr ? head->name : "";
  if (const MarkerSetModel* body = set.ModelWithRole(ModelRole::kBody)) {
    config.body_model = body->name;
    config.chest_model.clear();
    config.pelvis_model.clear();
  } else {
    config.chest_model = set.ModelWithRole(ModelRole::kChest)->name;
    config.pelvis_model = set.ModelWithRole(ModelRole::kPelvis)->name;
    const Rigid3 chest_from_pelvis =
        world_from_taught.at(config.chest_model).Inverse() * world_from_taught.at(config.pelvis_model);
    config.torso_relation = true;
    config.pelvis_in_chest_mm = chest_from_pelvis.translation;
    config.pelvis_in_chest_deg = fitting::EulerXyzDegFromRotation(chest_from_pelvis.rotation);
  }
  if (head != nullptr) {
    const std::string& trunk = config.TwoTorsoModels() ? config.chest_model : config.body_model;
    const Rigid3 chest_from_head = world_from_taught.at(trunk).Inverse() * world_from_taught.at(config.head_model);
    config.head_relation = true;
    config.head_in_chest_deg = fitting::EulerXyzDegFromRotation(chest_from_head.rotation);
  }
  auto marker_of = [&](Joint joint) -> const std::vector<std::string>& { return set.JointMarkers(joint); };
  config.left_shoulder_marker = marker_of(Joint::kLShoulder)[0];
  config.right_shoulder_marker = marker_of(Joint::kRShoulder)[0];
  config.left_hip_marker = marker_of(Joint::kLHip)[0];
  config.right_hip_marker = marker_of(Joint::kRHip)[0];

  // A joint that is a point of a limb cluster: the centre of its calibration markers, in the
  // cluster's frame as the static showed it; the fitter takes it from the cluster's pose
  // ([[limb_model]]) and searches no shell for it.
  for (Joint joint : kMarkerSetJoints) {
    const std::string& cluster = set.JointCluster(joint);
    if (cluster.empty()) continue;
    config.limb_models.push_back(
        LimbModel{std::string(JointName(joint)), cluster, world_from_taught.at(cluster).Inverse() * centre(marker_of(joint))});
  }
  if (!config.limb_models.empty()) {
    std::vector<std::string> given;
    for (const LimbModel& limb : config.limb_models) given.push_back(StrCat(limb.joint, " by ", limb.model));
    taught.notes.push_back(StrCat("joints given by limb clusters (the .mocap's limb_model tables; their calibration "
                                  "markers need not be in the motion): ", Join(given)));
  }
  // Limb chains run marker to marker; a two-marker joint is reached at either marker.
  for (Joint joint : kMarkerSetJoints) {
    const bool wrist = joint == Joint::kLWrist || joint == Joint::kRWrist;
    IRMOCAP_THROW_CHECK(wrist || marker_of(joint).size() == 1 || !set.JointCluster(joint).empty())
        << set.source << ": joints." << JointName(joint) << " is the centre of two markers; so far the fitter "
        << "takes two-marker joints at the wrists only (a band): give one marker (e.g. the lateral one), or make the "
        << "joint a point of a limb cluster (" << JointName(joint) << " = { cluster = \"...\", at = [...] })";
  }
  // The hip joint centres, where the marker set asks for them (the legs' chains start there).
  std::array<Vec3d, 2> hip_centre{};
  const MarkerSetModel* pelvis = set.ModelWithRole(ModelRole::kPelvis);
  if (pelvis != nullptr && pelvis->hip_centres == "harrington") {
    hip_centre = HarringtonHipCentres(centre(pelvis->left), centre(pelvis->right), centre(pelvis->origin));
    const Rigid3 pelvis_from_world = world_from_taught.at(pelvis->name).Inverse();
    config.hip_centres = true;
    config.left_hip_centre_mm = pelvis_from_world * hip_centre[0];
    config.right_hip_centre_mm = pelvis_from_world * hip_centre[1];
  }
  // Each cluster's place of the joint above it (the hip centre or hip marker, the knee, ...), as
  // the static shows it: the segments share that point (SkeletonFitter checks a cluster's pose by it).
  for (LimbModel& limb : config.limb_models) {
    const Joint joint = *JointFromName(limb.joint);
    const std::optional<Joint> parent = ParentOf(joint);  // H-Anim: the knee's is the hip
    if (!parent) continue;
    const bool hip = *parent == Joint::kLHip || *parent == Joint::kRHip;
    const Vec3d parent_mm = hip && config.hip_centres ? hip_centre[*parent == Joint::kLHip ? 0 : 1] : centre(marker_of(*parent));
    limb.parent_in_model_mm = world_from_taught.at(limb.model).Inverse() * parent_mm;
  }
  // Where the chain reaches a joint: at its marker, either of a band's two, or a cluster's point
  // (the centre of its calibration markers).
  auto reached_at = [&](Joint joint) {
    if (!set.JointCluster(joint).empty()) return std::vector<Vec3d>{centre(marker_of(joint))};
    std::vector<Vec3d> at;
    for (const std::string& label : marker_of(joint)) at.push_back(p.at(label));
    return at;
  };
  auto distance = [&](Joint a, Joint b) {
    double sum = 0.0;
    const std::vector<Vec3d> from = reached_at(a), to = reached_at(b);
    for (const Vec3d& x : from)
      for (const Vec3d& y : to) sum += glm::length(x - y);
    return sum / static_cast<double>(from.size() * to.size());
  };
  const Joint kSides[2][7] = {
      {Joint::kLShoulder, Joint::kLElbow, Joint::kLWrist, Joint::kLHip, Joint::kLKnee, Joint::kLAnkle, Joint::kLMetatarsal},
      {Joint::kRShoulder, Joint::kRElbow, Joint::kRWrist, Joint::kRHip, Joint::kRKnee, Joint::kRAnkle, Joint::kRMetatarsal}};
  for (int side = 0; side < 2; ++side) {
    const auto& j = kSides[side];
    LimbDistances& d = side == 0 ? config.left : config.right;
    d.shoulder_elbow_mm = distance(j[0], j[1]);
    d.elbow_wrist_mm = distance(j[1], j[2]);
    if (config.hip_centres) {  // from the hip joint centre, not the hip marker
      double sum = 0.0;
      const std::vector<Vec3d> knee = reached_at(j[4]);
      for (const Vec3d& k : knee) sum += glm::length(k - hip_centre[static_cast<size_t>(side)]);
      d.hip_knee_mm = sum / static_cast<double>(knee.size());
    } else {
      d.hip_knee_mm = distance(j[3], j[4]);
    }
    d.knee_ankle_mm = distance(j[4], j[5]);
    d.ankle_foot_mm = distance(j[5], j[6]);
    const auto& band = marker_of(j[2]);
    d.wrist_band_mm = band.size() == 2 && set.JointCluster(j[2]).empty() ? glm::length(p.at(band[0]) - p.at(band[1])) : 0.0;
  }
  const double legs_mm = 0.5 * (config.left.hip_knee_mm + config.left.knee_ankle_mm + config.right.hip_knee_mm +
                                config.right.knee_ankle_mm);
  const double size = std::max(1.0, legs_mm / kToleranceReferenceLegMm);
  config.arm_accuracy_mm = kLimbAccuracyMm * size;
  config.leg_accuracy_mm = kLimbAccuracyMm * size;
  config.segment_tolerance.elbow_wrist_mm = kElbowWristMm * size;
  config.segment_tolerance.knee_ankle_mm = kKneeAnkleMm * size;
  // From the hip joint centre the thigh is a bone like the shank: its tolerance, not the hip
  // marker's (a wide shell there reaches the other leg's knee when the legs are together).
  if (config.hip_centres) config.segment_tolerance.hip_knee_mm = kKneeAnkleMm * size;
  config.segment_tolerance.ankle_foot_mm = kAnkleFootMm * size;
  config.segment_tolerance.wrist_band_mm = kWristBandMm;
  config.ik_enabled = false;  // the markers are the joints (SYSTEM.md §4); IK would move them
  config.world_up = glm::normalize(up);
  if (auto problem = config.Validate()) {
    IRMOCAP_THROW_CHECK(false) << "the static trial gives an invalid MoCap configuration: " << *problem;
  }

  taught.notes.push_back(StrCat("marker set ", set.name, " (", set.source, ")"));
  std::vector<std::string> others_seen;
  for (const std::string& label : set.OtherMarkers()) {
    if (std::find(labels.begin(), labels.end(), label) == labels.end()) continue;
    bool riding = false;
    for (const RigidModel& model : taught.models) riding |= model.MarkerIndex(label) >= 0;
    if (!riding) others_seen.push_back(label);
  }
  if (!others_seen.empty()) {
    taught.notes.push_back(StrCat("extra markers of the set on the limbs (no joint's, but the limb search may still ",
                                  "take one that sits where a joint marker is expected): ", Join(others_seen)));
  }
  for (const RigidModel& model : taught.models) {
    std::vector<RigidModel> others;
    for (const RigidModel& o : taught.models)
      if (o.name != model.name) others.push_back(o);
    for (const std::string& problem : CheckDistinct(model, others)) taught.notes.push_back(problem);
  }
  // A shoulder marker rigid on the chest (a trunk with one thorax marker leaves no other choice)
  // moves with the shoulder girdle: the static holds it where this posture put it (a T-pose's
  // acromia 342 mm apart, 391-414 while running, so the chest was found in 20 % of the run). Not
  // the thesis' vest: a garment holds its shoulder markers (SYSTEM.md).
  for (const RigidModel& model : taught.models) {
    if (!config.TwoTorsoModels() || model.name != config.chest_model) continue;
    std::vector<std::string> rigid_shoulders;
    for (const std::string& marker : {config.left_shoulder_marker, config.right_shoulder_marker}) {
      const int i = model.MarkerIndex(marker);
      if (i >= 0 && model.IsRigid(static_cast<size_t>(i))) rigid_shoulders.push_back(marker);
    }
    if (!rigid_shoulders.empty()) {
      taught.notes.push_back(StrCat("model '", model.name, "' holds its shoulder marker(s) ", Join(rigid_shoulders),
                                    " rigid: they move with the shoulder girdle, and this static's posture may not be ",
                                    "how they sit in motion; teach with a range of motion (irmocap teach ... --rom ",
                                    "TRIAL, a labelled trial of the subject) to learn the shape the model moves in"));
    }
  }
  return taught;
}

}  // namespace irmocap
