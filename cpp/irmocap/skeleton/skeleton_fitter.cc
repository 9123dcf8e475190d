#include "irmocap/skeleton/skeleton_fitter.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

int ModelIndex(const std::vector<RigidModel>& models, const std::string& name, const char* key) {
  for (size_t i = 0; i < models.size(); ++i)
    if (models[i].name == name) return static_cast<int>(i);
  std::string known;
  for (const RigidModel& m : models) known += (known.empty() ? "'" : ", '") + m.name + "'";
  IRMOCAP_THROW_CHECK(false) << "the .mocap's " << key << " names model '" << name << "' but the models are "
                             << (known.empty() ? std::string("none") : known)
                             << "; teach it or change " << key;
  return -1;
}

// A chain's joint farther than this many of its gates from where a fresh memory expects it
// contradicts it: a marker that moved within the gate's acceleration allowance lies within 1-1.1
// gates (a hockey wrist shot's elbow, 40 mm against a 39 mm gate); another marker taken for it lies
// at 1.8 gates or more (a band's other marker 57-60 mm from the followed one's place, 31-35 mm gates).
constexpr double kContradictingGates = 1.5;
constexpr Joint kShoulder[2] = {Joint::kLShoulder, Joint::kRShoulder};
constexpr Joint kHip[2] = {Joint::kLHip, Joint::kRHip};
constexpr Joint kArm[2][2] = {{Joint::kLElbow, Joint::kLWrist}, {Joint::kRElbow, Joint::kRWrist}};
constexpr Joint kLeg[2][3] = {{Joint::kLKnee, Joint::kLAnkle, Joint::kLMetatarsal},
                              {Joint::kRKnee, Joint::kRAnkle, Joint::kRMetatarsal}};

}  // namespace

const char* FitStatusName(FitStatus status) {
  switch (status) {
    case FitStatus::kFitted: return "fitted";
    case FitStatus::kNoBodyModel: return "no body model (last valid skeleton)";
    case FitStatus::kBodyTilted: return "body model tilted (last valid skeleton)";
    case FitStatus::kTorsoApart: return "chest and pelvis apart (last valid skeleton)";
  }
  return "?";
}

namespace {
// The models' max_tilt_deg is measured against the actor's world up.
ModelRecognizerOptions WithUp(ModelRecognizerOptions options, const Vec3d& up) {
  options.up = up;
  return options;
}
}  // namespace

SkeletonFitter::SkeletonFitter(std::vector<RigidModel> models, MocapConfig config, ModelRecognizerOptions recognizer)
    : config_(std::move(config)),
      recognizer_(std::move(models), WithUp(recognizer, config_.world_up)),
      queue_(config_.history_depth) {
  if (auto problem = config_.Validate()) IRMOCAP_THROW_CHECK(false) << "SkeletonFitter: " << *problem;
  ResolveRoles();
  SetTorsoReach();
  SetLimbClusterReach();
  matches_.reserve(recognizer_.models().size());
  free_points_.reserve(256);
  for (auto& c : chains_) c.reserve(256);
  for (auto& c : ended_chains_) c.reserve(256);
  ResetLegRanges();
}

void SkeletonFitter::ResetLegRanges() {
  for (size_t side = 0; side < 2; ++side) {
    const LimbDistances& d = side == 0 ? config_.left : config_.right;
    const double taught[3] = {d.hip_knee_mm, d.knee_ankle_mm, d.ankle_foot_mm};
    for (size_t j = 0; j < 3; ++j) leg_range_mm_[side][j] = {taught[j], taught[j]};
  }
  leg_lost_frames_.fill(0);
  leg_widened_.fill(false);
}

void SkeletonFitter::LearnLegRanges() {
  constexpr double kLegRangeFadeMm = 1.0;  // per frame
  const std::array<double, 3> tolerance = config_.LegTolerances();
  for (size_t side = 0; side < 2; ++side) {
    const LimbDistances& d = side == 0 ? config_.left : config_.right;
    const double taught[3] = {d.hip_knee_mm, d.knee_ankle_mm, d.ankle_foot_mm};
    // The thigh and the shank only: their markers slide on skin over a moving knee (a child's
    // knee-ankle 30 mm shorter in swing than at the static). The foot is one rigid bone under its
    // markers (ankle-toe within 5-11 mm over every trial we have, against 20-35 mm knee-ankle):
    // its shell stays as taught, so a heel taken once for the ankle (its heel-toe distance is
    // 25-40 mm longer) cannot widen the foot's shell until it fits, and be followed for good.
    // Per segment: the length measured this frame (NaN: none).
    std::array<double, 3> measured;
    measured.fill(std::numeric_limits<double>::quiet_NaN());
    for (size_t j = 0; j < 2; ++j) {
      const auto index = static_cast<size_t>(kLeg[side][j]);
      // A marker that the history followed, measured from a measured parent.
      if (fit_.point_of_joint[index] < 0 || !agreed_[index]) continue;
      if (j > 0 && fit_.point_of_joint[static_cast<size_t>(kLeg[side][j - 1])] < 0) continue;
      // Within a tolerance of the taught length. Beyond it only the thigh, while the pelvis'
      // markers are followed beyond the skin's drift (clothing that slides carries the hip joint
      // centres along: hip-knee 60-70 mm longer after a hockey player's turn, at under 1 mm per
      // frame at 240 Hz, 5.6 mm at 120), by at most half the segment's tolerance per frame (a
      // frame's growth is bounded by what the frame rate makes of the slide, not by a constant: at
      // 2 mm per frame the shell lost the knee at 120 Hz). Elsewhere a wrong chain followed for a
      // few frames (a child's thigh, tibia and shank markers) would widen the shell until it fits.
      auto& range = leg_range_mm_[side][j];
      // A thigh found in a shell widened for its lost leg grows its range as the pelvis' followed
      // layout lets it: else the next frame's narrower shell loses it again.
      const double grow_mm = j == 0 && (pelvis_layout_followed_ || leg_widened_[side]) ? 0.5 * tolerance[j] : 0.0;
      const double length = std::clamp(glm::length(chain_position_[index] - chain_parent_[index]),
                                       std::min(taught[j] - tolerance[j], range[0] - grow_mm),
                                       std::max(taught[j] + tolerance[j], range[1] + grow_mm));
      range[0] = std::min(range[0], length);
      range[1] = std::max(range[1], length);
      measured[j] = length;
    }
    // What is not measured again fades back towards the taught length (a wrong pick, a ghost
    // followed for a frame, must not widen the shell for the rest of the take); never past this
    // frame's length, so a thigh that keeps growing is not chased from one frame behind.
    for (size_t j = 0; j < 3; ++j) {
      auto& range = leg_range_mm_[side][j];
      const double low_floor = std::isnan(measured[j]) ? taught[j] : std::min(taught[j], measured[j]);
      const double high_floor = std::isnan(measured[j]) ? taught[j] : std::max(taught[j], measured[j]);
      range[0] = std::min(range[0] + kLegRangeFadeMm, low_floor);
      range[1] = std::max(range[1] - kLegRangeFadeMm, high_floor);
    }
  }
}

void SkeletonFitter::ResolveRoles() {
  const auto& models = recognizer_.models();
  // No head model (a set without head markers): no skullbase, and nothing judges a head.
  head_index_ = config_.head_model.empty() ? -1 : ModelIndex(models, config_.head_model, "models.head");
  if (config_.TwoTorsoModels()) {
    chest_index_ = ModelIndex(models, config_.chest_model, "models.chest");
    pelvis_index_ = ModelIndex(models, config_.pelvis_model, "models.pelvis");
  } else {
    chest_index_ = pelvis_index_ = ModelIndex(models, config_.body_model, "models.body");
  }
  limb_model_of_.fill(-1);
  for (const LimbModel& limb : config_.limb_models) {
    const auto joint = JointFromName(limb.joint);
    IRMOCAP_THROW_CHECK(joint.has_value()) << "limb_model: no joint '" << limb.joint << "'";
    limb_model_of_[static_cast<size_t>(*joint)] = ModelIndex(models, limb.model, "limb_model");
  }
  shoulder_markers_ = fitting::ShoulderMarkers(models[static_cast<size_t>(chest_index_)], config_);
  hip_markers_ = fitting::HipMarkers(models[static_cast<size_t>(pelvis_index_)], config_);
}

void SkeletonFitter::SetTorsoReach() {
  // An actor's pelvis lies within a trunk's length of its chest, and a trunk is shorter than a leg
  // (a child's too): another actor's pelvis or a ghost quad metres away is not this one's. Nor is
  // a pelvis turned further from its chest than a spine bends and twists (flexion 60-80 degrees,
  // twist 30-45; the hockey wrist shot's reached 61 in its body frames): a pelvis found front to
  // back, turned 140-180 degrees, is a triangle of other markers.
  constexpr double kMaxTrunkTurnDeg = 120.0;
  recognizer_.ClearReach();
  if (!config_.TwoTorsoModels()) return;
  const double leg_mm = std::max(config_.left.hip_knee_mm + config_.left.knee_ankle_mm,
                                 config_.right.hip_knee_mm + config_.right.knee_ankle_mm);
  recognizer_.SetReach(static_cast<size_t>(pelvis_index_), static_cast<size_t>(chest_index_), leg_mm,
                       kMaxTrunkTurnDeg);
}

void SkeletonFitter::SetLimbClusterReach() {
  // A limb cluster's joint lies a segment's length from its parent joint, where a model gives that
  // one too (the hip centre or hip marker in the pelvis, the shoulder marker in the chest, the
  // joint of the cluster above): a nearly isosceles plate of three found turned over puts its
  // joint hundreds of mm off (a runner's shank plate: the ankle on the wrong side of the knee).
  // The shell is twice the segment's tolerance: the fitter's own shells widen as they learn.
  // Stronger where the static taught the cluster's place of the joint above (parent_in_model_mm).
  const auto& models = recognizer_.models();
  const std::array<double, 2> arm = config_.ArmTolerances();
  const std::array<double, 3> leg = config_.LegTolerances();
  for (size_t side = 0; side < 2; ++side) {
    const LimbDistances& d = side == 0 ? config_.left : config_.right;
    struct Link {
      Joint parent, joint;
      double distance_mm, tolerance_mm;
    };
    const Link links[] = {{kShoulder[side], kArm[side][0], d.shoulder_elbow_mm, arm[0]},
                          {kArm[side][0], kArm[side][1], d.elbow_wrist_mm, arm[1]},
                          {kHip[side], kLeg[side][0], d.hip_knee_mm, leg[0]},
                          {kLeg[side][0], kLeg[side][1], d.knee_ankle_mm, leg[1]},
                          {kLeg[side][1], kLeg[side][2], d.ankle_foot_mm, leg[2]}};
    auto limb_model = [&](Joint joint) -> const LimbModel* {
      if (limb_model_of_[static_cast<size_t>(joint)] < 0) return nullptr;
      for (const LimbModel& limb : config_.limb_models)
        if (JointFromName(limb.joint) == joint) return &limb;
      return nullptr;
    };
    auto model_point = [&](Joint joint) -> std::optional<std::pair<int, Vec3d>> {
      const LimbModel* limb = limb_model(joint);
      if (limb == nullptr) return std::nullopt;
      return std::pair{limb_model_of_[static_cast<size_t>(joint)], limb->joint_in_model_mm};
    };
    for (const Link& link : links) {
      const auto child = model_point(link.joint);
      if (!child) continue;
      std::optional<std::pair<int, Vec3d>> parent = model_point(link.parent);
      if (!parent && link.parent == kHip[side] && (config_.hip_centres || hip_markers_[side] >= 0)) {
        const RigidModel& pelvis = models[static_cast<size_t>(pelvis_index_)];
        parent = std::pair{pelvis_index_, config_.hip_centres
                                              ? (side == 0 ? config_.left_hip_centre_mm : config_.right_hip_centre_mm)
                                              : pelvis.markers_mm[static_cast<size_t>(hip_markers_[side])]};
      } else if (!parent && link.parent == kShoulder[side] && shoulder_markers_[side] >= 0) {
        parent = std::pair{chest_index_, models[static_cast<size_t>(chest_index_)]
                                             .markers_mm[static_cast<size_t>(shoulder_markers_[side])]};
      }
      if (!parent || parent->first == child->first) continue;
      // Where the joint above is another cluster's (the knee a thigh's plate gives, for the shank's)
      // and the static showed it in this cluster too, the two segments share it: the cluster's place
      // of it must be where the segment above has it, within twice the segment's tolerance (a plate
      // turned over about an axis along the limb keeps its joint's distance from the knee within 30
      // mm but moves its place of the knee 150 mm; the true places part by the plates' soft tissue,
      // in Hamner's runner 12-21 mm at the median, 51 at most). Else the distance: from the pelvis
      // the hip centre is an estimate (Harrington's, 10-20 mm off the joint) and the shoulder a
      // marker on the acromion.
      const bool parent_is_a_cluster = limb_model(link.parent) != nullptr;
      if (const auto& shared = limb_model(link.joint)->parent_in_model_mm; shared && parent_is_a_cluster) {
        recognizer_.SetJointReach(static_cast<size_t>(child->first), *shared, static_cast<size_t>(parent->first),
                                  parent->second, 0.0, 2.0 * link.tolerance_mm);
      } else {
        recognizer_.SetJointReach(static_cast<size_t>(child->first), child->second, static_cast<size_t>(parent->first),
                                  parent->second, link.distance_mm, 2.0 * link.tolerance_mm);
      }
    }
  }
}

void SkeletonFitter::SetConfig(MocapConfig config) {
  if (auto problem = config.Validate()) IRMOCAP_THROW_CHECK(false) << "SkeletonFitter: " << *problem;
  // What can fail comes first (the new queue's allocation, the roles); then everything is taken
  // at once: a failed call leaves the fitter as it was (once, a failed allocation kept the new
  // depth without its queue).
  std::optional<SkeletonQueue> queue;
  if (config.history_depth != config_.history_depth) queue.emplace(config.history_depth);
  std::optional<ModelRecognizer> recognizer;
  if (config.world_up != config_.world_up) recognizer.emplace(recognizer_.models(), WithUp(recognizer_.options(), config.world_up));
  const MocapConfig old = config_;
  config_ = std::move(config);
  try {
    ResolveRoles();
  } catch (...) {
    config_ = old;
    ResolveRoles();
    throw;
  }
  if (queue) queue_ = std::move(*queue);
  if (recognizer) recognizer_ = std::move(*recognizer);
  SetTorsoReach();
  SetLimbClusterReach();
  ResetLegRanges();
}

void SkeletonFitter::Reset() {
  queue_.Clear();
  memory_.fill(JointMemory{});
  band_.fill(BandMemory{});
  recognizer_.ResetTracking();
  has_last_valid_ = has_last_head_ = false;
  torso_ = TorsoMemory{};
  pelvis_layout_followed_ = false;
  arm_refused_.fill(false);
  ResetLegRanges();
}

const SkeletonFit& SkeletonFitter::Fit(std::span<const Vec3d> points, uint64_t frame_index) {
  recognizer_.Recognize(points, &matches_);
  const bool head_turned_away = HeadTurnedBeyondANeck(matches_);
  if (head_turned_away) {
    // The head or the chest was matched front to back (a chest with its clavicle marker hidden
    // fits its layout turned round as well as the right way); which one, a fresh search of both
    // tells: the chest's and pelvis' tracks are not followed into the next frame.
    recognizer_.ForgetTrack(static_cast<size_t>(chest_index_));
    recognizer_.ForgetTrack(static_cast<size_t>(pelvis_index_));
  }
  if (head_index_ >= 0 && (head_turned_away || !HeadOnTheTorso(matches_))) {
    // Not this actor's head (the cap's two markers seen and three foot markers of its shape in a
    // take's first frame): its points go back to the limbs, and the next frame looks afresh.
    RefuseMatch(head_index_);
  }
  // Not this actor's pelvis: it is carried by its chest this frame.
  if (PelvisOnLastLimbMarkers(points, frame_index)) RefuseMatch(pelvis_index_);
  const SkeletonFit& fit = FitRecognized(points, matches_, frame_index);
  if (fit.status == FitStatus::kTorsoApart) {
    // One of the two is not this actor's; both are searched afresh next frame (the same stray
    // markers would otherwise be followed).
    recognizer_.ForgetTrack(static_cast<size_t>(chest_index_));
    recognizer_.ForgetTrack(static_cast<size_t>(pelvis_index_));
  }
  if (fit.status == FitStatus::kBodyTilted) {
    // A wrong torso is not held: the tracker would follow the same stray markers next frame.
    for (const int index : {chest_index_, pelvis_index_}) {
      const ModelMatch& match = matches_[static_cast<size_t>(index)];
      if (fitting::BodyTiltDeg(match.world_from_model, config_.world_up) > config_.tilt_max_deg)
        recognizer_.ForgetTrack(static_cast<size_t>(index));
    }
  }
  return fit;
}

bool SkeletonFitter::TorsoTogether(const Rigid3& world_from_chest, const Rigid3& world_from_pelvis) const {
  if (!config_.TwoTorsoModels() || !config_.torso_relation) return true;
  const Vec3d taught = config_.pelvis_in_chest_mm;
  const Vec3d now = world_from_chest.Inverse() * world_from_pelvis.translation;
  // 1.5 spine lengths: the chord of a bend of about 100 degrees at the static's length (the ten
  // trials of the acceptance measure reach 0.08-0.44, a crouched hockey shot 0.37).
  constexpr double kSpineLengths = 1.5;
  return glm::length(now - taught) <= kSpineLengths * glm::length(taught);
}

bool SkeletonFitter::HeadTurnedBeyondANeck(std::span<const ModelMatch> matches) const {
  if (!config_.head_relation || head_index_ < 0) return false;
  const ModelMatch& head = matches[static_cast<size_t>(head_index_)];
  const ModelMatch& chest = matches[static_cast<size_t>(chest_index_)];
  if (!head.found || !chest.found) return false;  // a predicted pose says nothing new
  // Judged from a head of four markers or more: three points of a cap pose it two ways as well (a
  // hockey shot's cap of three turned 105-166 degrees against a right chest, its fourth hidden).
  if (head.num_matched < 4) return false;
  // A neck turns the head about 80 degrees to either side, bends it 50-70 degrees forward or
  // back and 45 to the side; the head's turn against the chest, from where the static had it,
  // stays well under 120 degrees in any motion, while a model matched front to back is turned
  // about 180 degrees.
  constexpr double kMaxHeadTurnDeg = 120.0;
  const Mat3d taught = fitting::RotationFromEulerXyzDeg(config_.head_in_chest_deg);
  const Mat3d now = glm::transpose(chest.world_from_model.rotation) * head.world_from_model.rotation;
  return RotationAngleDeg(glm::transpose(taught) * now) > kMaxHeadTurnDeg;
}

bool SkeletonFitter::HeadOnTheTorso(std::span<const ModelMatch> matches) const {
  if (head_index_ < 0) return true;
  const ModelMatch& head = matches[static_cast<size_t>(head_index_)];
  const ModelMatch& chest = matches[static_cast<size_t>(chest_index_)];
  if (!head.HasPose() || !chest.HasPose() || head.marker_in_world.empty()) return true;  // nothing to judge by
  // The head sits on the shoulders' side of the chest, within twice the shoulders' width of their
  // midpoint, whichever way the trunk leans (the chest's own up, not the world's: a bow).
  const Vec3d left = chest.marker_in_world[static_cast<size_t>(shoulder_markers_[0])];
  const Vec3d right = chest.marker_in_world[static_cast<size_t>(shoulder_markers_[1])];
  const Vec3d mid = 0.5 * (left + right);
  Vec3d centre(0.0);
  for (const Vec3d& m : head.marker_in_world) centre += m;
  centre /= static_cast<double>(head.marker_in_world.size());
  const Vec3d chest_up = chest.world_from_model.rotation[1];
  return glm::dot(centre - mid, chest_up) > 0.0 && glm::length(centre - mid) <= 2.0 * glm::length(left - right);
}

fitting::ExpectedJoint SkeletonFitter::Expected(Joint joint, uint64_t frame_index) const {
  const JointMemory& m = memory_[static_cast<size_t>(joint)];
  fitting::ExpectedJoint e;
  if (!m.valid || frame_index <= m.frame) return e;
  const uint64_t age = frame_index - m.frame;
  if (age > static_cast<uint64_t>(config_.predict_frames)) return e;
  e.valid = true;
  e.stand_in = m.confirmed >= kConfirmedToStandIn;
  e.offset_from_parent_mm = m.offset_mm + (m.has_velocity ? m.offset_velocity_mm * static_cast<double>(age) : Vec3d(0.0));
  // The gate grows with how fast the segment turns: a prediction is off by up to about one
  // frame's change when the motion stops dead (a foot at heel strike); and with how fast that
  // rate changes, by the square of the age: a shank at the end of its stance, still when its ankle
  // was last seen, swings 50 mm off the extrapolated line in three frames at 50 Hz.
  // Not for the followed marker of a two-marker wrist band: its partner lies a band's width (40-80
  // mm) away, so a wider gate takes it for the followed one (the band's own state follows a hidden
  // marker instead).
  const double rate = m.has_velocity ? glm::length(m.offset_velocity_mm) : 0.0;
  const double frames = static_cast<double>(age);
  const bool banded_wrist = (joint == Joint::kLWrist && config_.left.wrist_band_mm > 0.0) ||
                            (joint == Joint::kRWrist && config_.right.wrist_band_mm > 0.0);
  const double acceleration = banded_wrist ? 0.0 : m.acceleration_mm;
  e.agree_gate_mm = config_.identity_gate_mm + rate * frames;
  e.gate_mm = e.agree_gate_mm + 0.5 * acceleration * frames * frames;
  return e;
}

const SkeletonFit& SkeletonFitter::FitRecognized(std::span<const Vec3d> points, std::span<const ModelMatch> matches,
                                                 uint64_t frame_index) {
  IRMOCAP_THROW_CHECK(matches.size() == recognizer_.models().size())
      << "FitRecognized: " << matches.size() << " model matches for " << recognizer_.models().size() << " models";
  last_frame_ = frame_index;
  const ModelMatch& chest = matches[static_cast<size_t>(chest_index_)];
  const ModelMatch* carried = nullptr;
  if (chest.HasPose() && !matches[static_cast<size_t>(pelvis_index_)].HasPose())
    carried = CarriedPelvis(chest, points, matches);
  const ModelMatch& pelvis = carried != nullptr ? *carried : matches[static_cast<size_t>(pelvis_index_)];
  static const ModelMatch kNoHead;  // a set without head markers: never found
  const ModelMatch& head = head_index_ >= 0 ? matches[static_cast<size_t>(head_index_)] : kNoHead;

  // Step 11: no body model, or one leaning further than an actor can -> the last valid skeleton.
  auto send_last_valid = [&](FitStatus status) -> const SkeletonFit& {
    if (has_last_valid_) {
      fit_ = last_valid_;
    } else {
      fit_ = SkeletonFit{};
    }
    fit_.point_of_joint.fill(-1);  // the old skeleton's points are not this frame's
    fit_.status = status;
    return fit_;
  };
  if (!chest.HasPose() || !pelvis.HasPose()) return send_last_valid(FitStatus::kNoBodyModel);
  // A chest and a pelvis further apart than a spine bends: one of them is not this actor's (a
  // chest triangle of shank and foot markers 900 mm below the pelvis, in another lab's running
  // trial whose chest had one thorax marker). Judged between two models seen in this frame: a
  // coasting one is the last frames' guess.
  if (chest.found && pelvis.found && carried == nullptr &&
      !TorsoTogether(chest.world_from_model, pelvis.world_from_model))
    return send_last_valid(FitStatus::kTorsoApart);
  // The thesis' tilt rule judges a torso found afresh: one that continues the last frames' (a
  // trunk bending over in a hockey shot, a child picking something up) is not a wrong model.
  const bool body_followed = TorsoFollowed(chest.world_from_model, pelvis.world_from_model, frame_index);
  if (!body_followed && (fitting::BodyTiltDeg(chest.world_from_model, config_.world_up) > config_.tilt_max_deg ||
                         fitting::BodyTiltDeg(pelvis.world_from_model, config_.world_up) > config_.tilt_max_deg)) {
    return send_last_valid(FitStatus::kBodyTilted);
  }
  torso_ = TorsoMemory{chest.world_from_model, pelvis.world_from_model, frame_index, true};

  fit_.status = FitStatus::kFitted;
  fit_.skeleton.Clear();
  fit_.point_of_joint.fill(-1);
  fit_.head_from_past = false;
  fit_.predicted.fill(false);
  identity_changed_.fill(false);
  fit_.body_predicted = !chest.found || !pelvis.found;
  fit_.body_followed = body_followed;
  fit_.history_dropped = fit_.legs_swapped = fit_.joints_across_spine = 0;
  fit_.candidates.fill(0);
  fit_.wrist_band_partner = {-1, -1};
  fit_.chains_truncated = false;

  // Step 1: head; without a head model the last head stands in.
  if (head.HasPose()) {
    const fitting::HeadPose pose = fitting::HeadFromModel(head, config_);
    fit_.skeleton.Set(Joint::kSkullbase, pose.skullbase_mm);
    fit_.world_from_head = pose.world_from_head;
    last_head_ = pose.skullbase_mm;
    last_head_rotation_ = pose.world_from_head;
    has_last_head_ = true;
  } else if (has_last_head_) {
    fit_.skeleton.Set(Joint::kSkullbase, last_head_);
    fit_.world_from_head = last_head_rotation_;
    fit_.head_from_past = true;
  }

  // Step 2: shoulders and hips from the torso model(s)' own marker lists (hidden ones count).
  Vec3d shoulder[2], hip[2];
  for (size_t side = 0; side < 2; ++side) {
    const auto s = static_cast<size_t>(shoulder_markers_[side]);
    const auto h = static_cast<size_t>(hip_markers_[side]);
    shoulder[side] = chest.marker_in_world[s];
    hip[side] = pelvis.marker_in_world[h];
    fit_.skeleton.Set(kShoulder[side], shoulder[side]);
    fit_.skeleton.Set(kHip[side], hip[side]);
    fit_.point_of_joint[static_cast<size_t>(kShoulder[side])] = chest.point_of_marker[s];
    fit_.point_of_joint[static_cast<size_t>(kHip[side])] = pelvis.point_of_marker[h];
  }

  // Step 3: vertebrae.
  const fitting::Spine spine =
      fitting::Vertebrae(shoulder[0], shoulder[1], chest.world_from_model, pelvis.world_from_model, config_);
  fit_.skeleton.Set(Joint::kVc7, spine.vc7_mm);
  fit_.skeleton.Set(Joint::kVt10, spine.vt10_mm);
  fit_.skeleton.Set(Joint::kVl15, spine.vl15_mm);
  fit_.skeleton.Set(Joint::kHumanoidRoot, spine.root_mm);
  fit_.skeleton.Set(Joint::kSacroiliac, spine.root_mm);

  // Step 4: free markers.
  fitting::FreeMarkers(points, matches, config_.vest_filter_radius_mm, &free_points_);

  // Steps 5-9: limbs.
  FitLimbs(points, matches, spine, pelvis.world_from_model, frame_index);

  // Step 10: history.
  for (size_t j = 0; j < kNumJoints; ++j) set_before_history_[j] = fit_.skeleton.IsSet(static_cast<Joint>(j));
  fit_.history_dropped =
      arm_joints_refused_ +
      queue_.Filter(fit_.skeleton, frame_index, config_.max_step, config_.history_factor, identity_changed_);
  // A wrist chosen beyond an elbow the history refused was chosen from a wrong elbow (the elbow
  // hidden and a point 136 mm off taken for it: a forearm marker in that point's shell became the
  // wrist, 52 mm from the band's marker, for one frame): it goes too, unless it is where its own
  // memory expects it. (Not the legs: after a jump of the whole body, a synthetic walk cut to a
  // wave, the history refuses the knees for a frame while the ankles are right, and an ankle
  // dropped then kept a stale memory that took a wrong point three frames later.)
  auto drop_orphans = [&](const Joint* chain, size_t count) {
    for (size_t j = 1; j < count; ++j) {
      const Joint parent = chain[j - 1], child = chain[j];
      if (!set_before_history_[static_cast<size_t>(parent)] || fit_.skeleton.IsSet(parent)) continue;
      if (!fit_.skeleton.IsSet(child) || agreed_[static_cast<size_t>(child)]) continue;
      fit_.skeleton.Unset(child);
      ++fit_.history_dropped;
    }
  };
  for (size_t side = 0; side < 2; ++side) drop_orphans(kArm[side], 2);
  for (size_t j = 0; j < kNumJoints; ++j) {
    if (fit_.skeleton.IsSet(static_cast<Joint>(j))) continue;
    fit_.point_of_joint[j] = -1;
    fit_.predicted[j] = false;
  }
  RememberLimbs(frame_index);
  pelvis_layout_followed_ = pelvis.layout_followed;
  LearnLegRanges();
  ComputeJointRotations(fit_.skeleton, fit_.world_from_head, chest.world_from_model.rotation,
                        pelvis.world_from_model.rotation, &fit_.rotations);
  queue_.Push(fit_.skeleton, frame_index);
  last_valid_ = fit_;
  has_last_valid_ = true;
  RememberLimbPoints(points, pelvis, frame_index);
  return fit_;
}

void SkeletonFitter::RefuseMatch(int model_index) {
  ModelMatch& m = matches_[static_cast<size_t>(model_index)];
  m.found = m.predicted = false;
  std::fill(m.point_of_marker.begin(), m.point_of_marker.end(), -1);
  m.marker_in_world.clear();
  m.num_matched = 0;
  recognizer_.ForgetTrack(static_cast<size_t>(model_index));
}

void SkeletonFitter::RememberLimbPoints(std::span<const Vec3d> points, const ModelMatch& pelvis, uint64_t frame_index) {
  limb_points_.frame = frame_index;
  limb_points_.valid = true;
  limb_points_.count = 0;
  auto add = [&](int32_t p) {
    if (p >= 0 && limb_points_.count < limb_points_.mm.size()) limb_points_.mm[limb_points_.count++] = points[static_cast<size_t>(p)];
  };
  for (size_t side = 0; side < 2; ++side) {
    for (const Joint joint : kArm[side]) add(fit_.point_of_joint[static_cast<size_t>(joint)]);
    for (const Joint joint : kLeg[side]) add(fit_.point_of_joint[static_cast<size_t>(joint)]);
    add(fit_.wrist_band_partner[side]);
  }
  limb_points_.pelvis_mm.assign(pelvis.marker_in_world.begin(), pelvis.marker_in_world.end());
}

bool SkeletonFitter::PelvisOnLastLimbMarkers(std::span<const Vec3d> points, uint64_t frame_index) const {
  const ModelMatch& pelvis = matches_[static_cast<size_t>(pelvis_index_)];
  if (!pelvis.found || !limb_points_.valid || frame_index != limb_points_.frame + 1 ||
      limb_points_.pelvis_mm.size() != pelvis.point_of_marker.size())
    return false;
  const double gate = config_.identity_gate_mm;
  for (size_t k = 0; k < pelvis.point_of_marker.size(); ++k) {
    const int32_t p = pelvis.point_of_marker[k];
    if (p < 0) continue;
    const Vec3d& q = points[static_cast<size_t>(p)];
    if (glm::length(q - limb_points_.pelvis_mm[k]) <= gate) continue;  // where this marker was
    for (size_t i = 0; i < limb_points_.count; ++i)
      if (glm::length(q - limb_points_.mm[i]) <= gate) return true;
  }
  return false;
}

const ModelMatch* SkeletonFitter::CarriedPelvis(const ModelMatch& chest, std::span<const Vec3d> points,
                                                std::span<const ModelMatch> matches) {
  // The upper body goes on without its pelvis (arms hang on the chest's shoulders), the legs start
  // from hips where the trunk last held them; body_predicted says so.
  if (!config_.TwoTorsoModels() || !(torso_.valid || config_.torso_relation)) return nullptr;
  const RigidModel& model = recognizer_.models()[static_cast<size_t>(pelvis_index_)];
  const Rigid3 chest_from_pelvis =
      torso_.valid ? torso_.world_from_chest.Inverse() * torso_.world_from_pelvis
                   : Rigid3{fitting::RotationFromEulerXyzDeg(config_.pelvis_in_chest_deg), config_.pelvis_in_chest_mm};
  ModelMatch& m = carried_pelvis_;
  m.found = false;
  m.predicted = true;
  m.layout_followed = false;
  m.world_from_model = chest.world_from_model * chest_from_pelvis;
  m.position_mm = m.world_from_model.translation;
  m.rms_mm = 0.0;
  m.num_matched = 0;
  m.point_of_marker.assign(model.markers_mm.size(), -1);
  m.marker_in_world.resize(model.markers_mm.size());
  for (size_t k = 0; k < model.markers_mm.size(); ++k) m.marker_in_world[k] = m.world_from_model * model.markers_mm[k];
  CorrectByTwoSeenMarkers(points, matches, &m);
  return &m;
}

void SkeletonFitter::CorrectByTwoSeenMarkers(std::span<const Vec3d> points, std::span<const ModelMatch> matches,
                                             ModelMatch* m) {
  // Where the chest carries the pelvis is a guess: from the static's relation (a take's first
  // frames) the ASIS of a walking subject lay 49 mm off, and the hips and the legs started there,
  // to jump 53 mm once the pelvis was seen. Two of its markers seen say where it is (three would
  // have posed it in the recognizer). Only the hip markers are moved onto (see below).
  const RigidModel& model = recognizer_.models()[static_cast<size_t>(pelvis_index_)];
  const size_t n = model.markers_mm.size();
  taken_by_a_model_.assign(points.size(), 0);
  for (const ModelMatch& match : matches)
    for (const int32_t p : match.point_of_marker)
      if (p >= 0 && static_cast<size_t>(p) < points.size()) taken_by_a_model_[static_cast<size_t>(p)] = 1;
  size_t seen[2] = {0, 0};
  int32_t point_of[2] = {-1, -1};
  int num_seen = 0;
  for (size_t k = 0; k < n; ++k) {
    if (!model.IsRigid(k)) continue;
    double neighbour_mm = std::numeric_limits<double>::infinity();
    for (size_t l = 0; l < n; ++l)
      if (l != k && model.IsRigid(l))
        neighbour_mm = std::min(neighbour_mm, glm::length(model.markers_mm[l] - model.markers_mm[k]));
    // Within half the way to the nearest other marker a point can be no other marker's of this model.
    double nearest_mm = 0.5 * neighbour_mm;
    int32_t nearest = -1;
    for (size_t p = 0; p < points.size(); ++p) {
      if (taken_by_a_model_[p]) continue;
      const double d = glm::length(points[p] - m->marker_in_world[k]);
      if (d < nearest_mm) {
        nearest_mm = d;
        nearest = static_cast<int32_t>(p);
      }
    }
    if (nearest < 0) continue;
    if (num_seen == 2) return;  // three or more: the recognizer refused to pose them; so do we
    seen[num_seen] = k;
    point_of[num_seen] = nearest;
    ++num_seen;
  }
  if (num_seen < 2 || point_of[0] == point_of[1]) return;
  // The two hip markers only: they fix the hips the legs start from, and the pelvis' turn about
  // them matters little. Any other pair leaves a hip's place to the turn about the pair (a child's
  // pelvis of LASI, RASI and SACR with RASI hidden: turned onto LASI and SACR, RASI's place moved
  // 19 mm the wrong way, and the right leg took the left heel for its ankle; moved only, 43 mm off).
  const bool the_hips = (static_cast<int>(seen[0]) == hip_markers_[0] && static_cast<int>(seen[1]) == hip_markers_[1]) ||
                        (static_cast<int>(seen[0]) == hip_markers_[1] && static_cast<int>(seen[1]) == hip_markers_[0]);
  if (!the_hips) return;
  const Vec3d seen_a = points[static_cast<size_t>(point_of[0])], seen_b = points[static_cast<size_t>(point_of[1])];
  const Vec3d carried_a = m->marker_in_world[seen[0]], carried_b = m->marker_in_world[seen[1]];
  const double layout_mm = glm::length(model.markers_mm[seen[1]] - model.markers_mm[seen[0]]);
  if (std::abs(glm::length(seen_b - seen_a) - layout_mm) > model.tolerance_mm) return;
  const Mat3d turn = RotationBetweenDirections(carried_b - carried_a, seen_b - seen_a);
  const Vec3d carried_mid = 0.5 * (carried_a + carried_b), seen_mid = 0.5 * (seen_a + seen_b);
  const Rigid3 correction{turn, seen_mid - turn * carried_mid};
  m->world_from_model = correction * m->world_from_model;
  m->position_mm = m->world_from_model.translation;
  for (size_t k = 0; k < n; ++k) m->marker_in_world[k] = m->world_from_model * model.markers_mm[k];
  m->point_of_marker[seen[0]] = point_of[0];
  m->point_of_marker[seen[1]] = point_of[1];
  m->num_matched = 2;
}

bool SkeletonFitter::TorsoFollowed(const Rigid3& world_from_chest, const Rigid3& world_from_pelvis,
                                   uint64_t frame_index) const {
  if (!torso_.valid || frame_index <= torso_.frame || frame_index - torso_.frame > kTorsoFollowFrames) return false;
  const double frames = static_cast<double>(frame_index - torso_.frame);
  const double max_deg_per_frame = recognizer_.options().track_max_rotation_deg;
  auto near = [&](const Rigid3& now, const Rigid3& then) {
    return RotationAngleDeg(glm::transpose(then.rotation) * now.rotation) <= max_deg_per_frame * frames &&
           glm::length(now.translation - then.translation) <= kTorsoFollowMmPerFrame * frames;
  };
  return near(world_from_chest, torso_.world_from_chest) && near(world_from_pelvis, torso_.world_from_pelvis);
}

Vec3d SkeletonFitter::LegStart(size_t side, const Rigid3& world_from_pelvis) const {
  if (!config_.hip_centres) return *fit_.skeleton.Get(kHip[side]);
  return world_from_pelvis * (side == 0 ? config_.left_hip_centre_mm : config_.right_hip_centre_mm);
}

void SkeletonFitter::FitLimbs(std::span<const Vec3d> points, std::span<const ModelMatch> matches,
                              const fitting::Spine& spine, const Rigid3& world_from_pelvis, uint64_t frame_index) {
  const LimbDistances* distances[2] = {&config_.left, &config_.right};
  fitting::Chain chosen_arm[2], chosen_leg[2];
  arm_joints_refused_ = 0;
  anchored_.fill(false);
  bool leg_followed[2] = {false, false};  // the leg's chain chosen by continuity (the same markers)
  // The legs hang from the pelvis: with two torso models their rules (the choice, the side of
  // the body) use the pelvis' own vertical axis midway between the legs' starts, not the spine
  // line vc7 -> root. A trunk bent forward (a hockey stance, a child picking something up) turns
  // the spine line towards the pelvis' forward axis, and the plane through both no longer
  // separates the legs; and the root need not lie midway between the legs (posterior pelvis
  // markers on a belt off the midline put it 160 mm to one side in a hockey trial).
  fitting::Spine leg_spine = spine;
  if (config_.TwoTorsoModels()) {
    const double length = std::max(glm::length(spine.vc7_mm - spine.root_mm), 1.0);
    leg_spine.root_mm = 0.5 * (LegStart(0, world_from_pelvis) + LegStart(1, world_from_pelvis));
    leg_spine.vc7_mm = leg_spine.root_mm + world_from_pelvis.rotation[1] * length;
  }
  for (size_t side = 0; side < 2; ++side) {
    const LimbDistances& d = *distances[side];
    const Vec3d shoulder = *fit_.skeleton.Get(kShoulder[side]);
    const Vec3d hip = LegStart(side, world_from_pelvis);
    const double arm_segments[2] = {d.shoulder_elbow_mm, d.elbow_wrist_mm};
    // The legs' shells: each segment's range as learned so far, grown by its tolerance.
    double leg_segments[3];
    std::array<double, 3> leg_tolerances = config_.LegTolerances();
    for (size_t j = 0; j < 3; ++j) {
      const auto& range = leg_range_mm_[side][j];
      leg_segments[j] = 0.5 * (range[0] + range[1]);
      leg_tolerances[j] += 0.5 * (range[1] - range[0]);
    }
    // A leg lost while its thigh kept growing (a hockey player's hip centres slid with the
    // clothing: hip-knee 470 -> 550 mm while the knee was a stand-in, and the learned range, not
    // measured, faded back) is never found again in the learned shell, and the range only learns
    // from a leg that is found. Lost, the thigh's shell reaches half its tolerance further per
    // frame, up to twice the tolerance; the shank and the foot keep theirs, so the chain still has
    // to be a leg below the knee.
    const double widened_mm = 0.5 * config_.LegTolerances()[0] * leg_lost_frames_[side];
    leg_segments[0] += 0.5 * widened_mm;  // longer only: a thigh marker nearer the hip stays out
    leg_tolerances[0] += 0.5 * widened_mm;
    leg_widened_[side] = leg_lost_frames_[side] > 0;
    std::vector<fitting::Chain>& arms = chains_[side];
    std::vector<fitting::Chain>& legs = chains_[2 + side];
    const std::array<double, 2> arm_tolerances = config_.ArmTolerances();
    // Marker identity over time: where the history expects each joint's marker.
    std::array<fitting::ExpectedJoint, 2> arm_expected{};
    std::array<fitting::ExpectedJoint, 3> leg_expected{};
    if (config_.prefer_continuity) {
      for (size_t j = 0; j < 2; ++j) arm_expected[j] = Expected(kArm[side][j], frame_index);
      for (size_t j = 0; j < 3; ++j) leg_expected[j] = Expected(kLeg[side][j], frame_index);
    }
    if (config_.predict_frames <= 0) {
      for (auto& e : arm_expected) e.stand_in = false;
      for (auto& e : leg_expected) e.stand_in = false;
    }
    // Rigid models on the limbs give their joints directly.
    auto from_model = [&](Joint joint, fitting::ExpectedJoint& e) {
      const int m = limb_model_of_[static_cast<size_t>(joint)];
      if (m < 0 || !matches[static_cast<size_t>(m)].HasPose()) return;
      for (const LimbModel& limb : config_.limb_models) {
        if (JointFromName(limb.joint) == joint) {
          e.from_model_mm = matches[static_cast<size_t>(m)].world_from_model * limb.joint_in_model_mm;
        }
      }
    };
    for (size_t j = 0; j < 2; ++j) from_model(kArm[side][j], arm_expected[j]);
    for (size_t j = 0; j < 3; ++j) from_model(kLeg[side][j], leg_expected[j]);
    for (size_t j = 0; j < 2; ++j) expected_[static_cast<size_t>(kArm[side][j])] = arm_expected[j];
    for (size_t j = 0; j < 3; ++j) expected_[static_cast<size_t>(kLeg[side][j])] = leg_expected[j];
    // Step 5: chains through the free markers (and the stand-ins of hidden ones).
    bool complete =
        fitting::FindChains(shoulder, arm_segments, arm_tolerances, points, free_points_, &arms, {}, arm_expected);
    complete &= fitting::FindChains(hip, leg_segments, leg_tolerances, points, free_points_, &legs, {}, leg_expected);
    fit_.chains_truncated |= !complete;
    // Step 6: leg reduction.
    fitting::ReduceLegs(hip, world_from_pelvis, points, &legs, config_.toe_behind_fraction);
    FindChainsEndingEarly(shoulder, arm_segments, arm_tolerances, points, arm_expected, arms, &ended_chains_[side]);
    FindChainsEndingEarly(hip, leg_segments, leg_tolerances, points, leg_expected, legs, &ended_chains_[2 + side]);
    fitting::ReduceLegs(hip, world_from_pelvis, points, &ended_chains_[2 + side], config_.toe_behind_fraction);
    fit_.candidates[side] = arms.size();
    fit_.candidates[2 + side] = legs.size();

    // Predictions alone do not outvote real markers: a chain of stand-ins only counts when no
    // chain has a real marker (the whole limb is hidden).
    auto drop_stand_in_only = [](std::vector<fitting::Chain>& chains, size_t joints) {
      const bool any_real = std::any_of(chains.begin(), chains.end(),
                                        [&](const fitting::Chain& c) { return fitting::RealJoints(c, joints) > 0; });
      if (any_real) std::erase_if(chains, [&](const fitting::Chain& c) { return fitting::RealJoints(c, joints) == 0; });
    };
    drop_stand_in_only(arms, 2);
    // A fresh memory of the arm (both joints may stand in) that every chain of real markers
    // contradicts, each beyond kContradictingGates of a joint's gate: the arm's markers are hidden
    // or taken this frame, and it is not placed (its memory goes on). Taken, such a chain (a small
    // hockey player's elbow and band hidden: the forearm marker 78 mm from the elbow's place, the
    // upper-arm marker 397 mm from the wrist's) gave the next frames' rate, the true elbow then lay
    // beyond the gate, and continuity held the forearm and finger markers for ten frames.
    // One frame at a time: refused again, a memory the arm outran (a large player's fast shot) would
    // keep the true chain out until it expired (five frames).
    const bool refused_last_frame = arm_refused_[side] && frame_index == arm_refused_frame_[side] + 1;
    arm_refused_[side] = false;
    if (config_.prefer_continuity && !refused_last_frame && arm_expected[0].valid && arm_expected[0].stand_in &&
        arm_expected[1].valid && arm_expected[1].stand_in && !arms.empty()) {
      auto agrees = [&](const fitting::Chain& c) {
        for (size_t j = 0; j < 2; ++j) {
          if (c.IsFromModel(j) || c.IsStandIn(j)) continue;
          const Vec3d& parent = j == 0 ? shoulder : c.Position(points, j - 1);
          if (glm::length(c.Position(points, j) - (parent + arm_expected[j].offset_from_parent_mm)) >
              kContradictingGates * arm_expected[j].gate_mm)
            return false;
        }
        return true;
      };
      if (std::none_of(arms.begin(), arms.end(), agrees)) {
        arms.clear();
        arm_joints_refused_ += 2;
        arm_refused_[side] = true;
        arm_refused_frame_[side] = frame_index;
      }
    }
    // Step 7: final choice. Continuity first (the same markers as before), else the thesis' rule
    // among the chains of real markers only.
    // A set with a two-marker wrist band: a wrist marker with its band partner beside it beats
    // one without, also against continuity (a hand held against the thigh offers the thigh marker
    // in the elbow's shell; the thesis' rule takes the chain farthest from the spine, and once
    // taken with both band markers hidden, continuity would keep it).
    auto band_partner = [&](const fitting::Chain& c) -> int32_t {
      if (d.wrist_band_mm <= 0.0 || c.IsFromModel(1) || c.points[1] < 0) return -1;
      return fitting::FindWristBandPartner(points, free_points_, c.points[1], c.points[0], c.Position(points, 0),
                                           d.wrist_band_mm, config_.WristBandTolerance(), d.elbow_wrist_mm,
                                           arm_tolerances[1]);
    };
    auto has_band_partner = [&](const fitting::Chain& c) { return band_partner(c) >= 0; };
    const bool any_band = std::any_of(arms.begin(), arms.end(), has_band_partner);
    int arm = config_.prefer_continuity ? fitting::ChooseByContinuity(shoulder, points, arms, 2, arm_expected) : -1;
    arm = TakeBackAnchoredJoints(arms, arm, 2, kArm[side], points);
    // A followed wrist marker that never had its band partner beside it (the band's memory holds
    // no recent state) gives way to a banded chain.
    const BandMemory& band = band_[side];
    const bool band_known = band.valid && frame_index > band.frame &&
                            frame_index - band.frame <= static_cast<uint64_t>(std::max(config_.predict_frames, 1));
    bool band_outranks_history = false;
    if (arm >= 0 && any_band && !band_known && !has_band_partner(arms[static_cast<size_t>(arm)])) {
      arm = -1;
      band_outranks_history = true;
    }
    if (arm < 0) {
      std::erase_if(arms, [](const fitting::Chain& c) { return fitting::RealJoints(c, 2) < 2; });
      if (any_band) {
        std::erase_if(arms, [&](const fitting::Chain& c) { return !has_band_partner(c); });
        // Of the banded chains, those whose pair fits the band best: its width, and both markers at
        // the elbow-wrist distance (a finger marker beside a band marker is farther from the elbow).
        auto band_misfit = [&](const fitting::Chain& c) {
          return fitting::WristBandMisfit(c.Position(points, 0), c.Position(points, 1),
                                          points[static_cast<size_t>(band_partner(c))], d.wrist_band_mm,
                                          config_.WristBandTolerance(), d.elbow_wrist_mm, arm_tolerances[1]);
        };
        constexpr double kSameFit = 0.25 * 0.25;  // squared, in tolerances
        double least = std::numeric_limits<double>::infinity();
        for (const fitting::Chain& c : arms) least = std::min(least, band_misfit(c));
        std::erase_if(arms, [&](const fitting::Chain& c) { return band_misfit(c) > least + kSameFit; });
      }
      // As for the legs: of the chains left, those whose segments fit the arm's best (a finger
      // marker lies in the elbow's shell, a hand's length beyond the wrist); the thesis' rule
      // (farthest from the spine) among them.
      {
        constexpr double kSameFit = 0.25 * 0.25;  // squared, in tolerances
        auto misfit = [&](const fitting::Chain& c) {
          return fitting::ChainMisfit(shoulder, arm_segments, arm_tolerances, points, c);
        };
        double least = std::numeric_limits<double>::infinity();
        for (const fitting::Chain& c : arms) least = std::min(least, misfit(c));
        std::erase_if(arms, [&](const fitting::Chain& c) { return misfit(c) > least + kSameFit; });
      }
      arm = fitting::ChooseArm(spine, points, arms);
    }
    if (arm >= 0) {
      chosen_arm[side] = arms[static_cast<size_t>(arm)];
    } else if (!arm_refused_[side]) {
      const std::vector<fitting::Chain>& ended = ended_chains_[side];
      const int e = fitting::ChooseByContinuity(shoulder, points, ended, 2, arm_expected);
      if (e >= 0) chosen_arm[side] = ended[static_cast<size_t>(e)];
    }
    if (band_outranks_history && arm >= 0)
      for (size_t j = 0; j < 2; ++j) identity_changed_[static_cast<size_t>(kArm[side][j])] = true;
    for (size_t j = 0; j < 3; ++j) {
      leg_segment_mm_[side][j] = leg_segments[j];
      leg_tolerance_mm_[side][j] = leg_tolerances[j];
    }
  }
  // The legs, once both arms are chosen: a marker is one joint, and a hand held low (a hockey
  // stance, a child's hands on the knees) offers its elbow and wrist markers to the legs' shells.
  // A leg chain through a marker an arm took is no candidate.
  auto shares_a_marker = [](const fitting::Chain& a, size_t a_joints, const fitting::Chain& b, size_t b_joints) {
    for (size_t i = 0; i < a_joints; ++i) {
      if (a.points[i] < 0) continue;
      for (size_t j = 0; j < b_joints; ++j)
        if (a.points[i] == b.points[j]) return true;
    }
    return false;
  };
  auto choose_leg = [&](size_t side) {
    std::vector<fitting::Chain>& legs = chains_[2 + side];
    const Vec3d hip = LegStart(side, world_from_pelvis);
    const bool any_real = std::any_of(legs.begin(), legs.end(),
                                      [&](const fitting::Chain& c) { return fitting::RealJoints(c, 3) > 0; });
    if (any_real) std::erase_if(legs, [&](const fitting::Chain& c) { return fitting::RealJoints(c, 3) == 0; });
    std::array<fitting::ExpectedJoint, 3> leg_expected;
    for (size_t j = 0; j < 3; ++j) leg_expected[j] = expected_[static_cast<size_t>(kLeg[side][j])];
    int leg = config_.prefer_continuity ? fitting::ChooseByContinuity(hip, points, legs, 3, leg_expected) : -1;
    leg_followed[side] = leg >= 0;
    if (leg >= 0) {
      // Continuity judges the joints the history expects only; chains with the same markers there
      // and as many real ones, differing below (no ankle remembered yet, early in a take), are
      // told apart by their shells, not by the order they were found in (a child's left knee
      // followed, and the right heel beside the left ankle taken for it: 8 mm off the foot's
      // length where the ankle was 0.3).
      const fitting::Chain chosen = legs[static_cast<size_t>(leg)];
      double best_misfit = fitting::LegMisfit(hip, leg_segment_mm_[side], leg_tolerance_mm_[side], points, chosen);
      for (size_t i = 0; i < legs.size(); ++i) {
        const fitting::Chain& other = legs[i];
        bool same_where_expected = fitting::RealJoints(other, 3) == fitting::RealJoints(chosen, 3);
        for (size_t j = 0; j < 3 && same_where_expected; ++j)
          if (leg_expected[j].valid) same_where_expected = other.points[j] == chosen.points[j];
        if (!same_where_expected) continue;
        const double misfit = fitting::LegMisfit(hip, leg_segment_mm_[side], leg_tolerance_mm_[side], points, other);
        if (misfit < best_misfit) {
          best_misfit = misfit;
          leg = static_cast<int>(i);
        }
      }
      leg = TakeBackAnchoredJoints(legs, leg, 3, kLeg[side], points);
    }
    if (leg < 0) {
      std::erase_if(legs, [](const fitting::Chain& c) { return !fitting::RealOrEndedAfterModel(c, 3); });
      // Chosen afresh, a leg must pass step 8's side rule whole: a chain through a marker across
      // the spine (a child's other thigh marker, at the thigh's length from this hip) would lose
      // that joint and every joint below it there, while the true leg stood among the candidates.
      // Where every candidate crosses (legs crossed in a turn), step 8 judges as before.
      const int hip_side = side == 0 ? +1 : -1;
      auto crosses = [&](const fitting::Chain& c) {
        for (size_t j = 0; j < 3; ++j)
          if (c.points[j] != -1 && !c.SidedByModel(j) &&  // a limb cluster knows its side
              fitting::SideOfSpine(leg_spine, world_from_pelvis, c.Position(points, j)) == -hip_side)
            return true;
        return false;
      };
      if (!std::all_of(legs.begin(), legs.end(), crosses)) std::erase_if(legs, crosses);
      leg = fitting::ChooseLeg(leg_spine, hip, leg_segment_mm_[side], leg_tolerance_mm_[side], points, legs);
    }
    chosen_leg[side] = leg >= 0 ? legs[static_cast<size_t>(leg)] : fitting::Chain{};
    if (leg < 0) {
      const std::vector<fitting::Chain>& ended = ended_chains_[2 + side];
      const int e = fitting::ChooseByContinuity(hip, points, ended, 3, leg_expected);
      leg_followed[side] = e >= 0;
      if (e >= 0) chosen_leg[side] = ended[static_cast<size_t>(e)];
    }
    leg_misfit_[side] = leg >= 0 ? fitting::LegMisfit(hip, leg_segment_mm_[side], leg_tolerance_mm_[side], points,
                                                     chosen_leg[side])
                                 : 0.0;
  };
  for (size_t side = 0; side < 2; ++side) {
    for (std::vector<fitting::Chain>* legs : {&chains_[2 + side], &ended_chains_[2 + side]}) {
      std::erase_if(*legs, [&](const fitting::Chain& leg) {
        return shares_a_marker(leg, 3, chosen_arm[0], 2) || shares_a_marker(leg, 3, chosen_arm[1], 2);
      });
    }
    choose_leg(side);
  }
  // Both legs on one marker (a knee in both hips' shells): the leg followed from the last frames
  // keeps it, else the one that fits its shells better; the other chooses again without it.
  if (shares_a_marker(chosen_leg[0], 3, chosen_leg[1], 3)) {
    size_t yields = leg_misfit_[0] <= leg_misfit_[1] ? 1 : 0;
    if (leg_followed[0] != leg_followed[1]) yields = leg_followed[0] ? 1 : 0;
    const fitting::Chain kept = chosen_leg[1 - yields];
    for (std::vector<fitting::Chain>* legs : {&chains_[2 + yields], &ended_chains_[2 + yields]})
      std::erase_if(*legs, [&](const fitting::Chain& leg) { return shares_a_marker(leg, 3, kept, 3); });
    choose_leg(yields);
  }

  // Step 8: validation of the legs, of new picks only: a leg whose markers were followed from the
  // last frames keeps them wherever they are (feet close together, crossed in a turn); the
  // thesis' side rules are for a chain chosen afresh, which may be the other leg.
  if (!leg_followed[0] || !leg_followed[1]) {
    fit_.legs_swapped = fitting::RepairSwappedLegs(leg_spine, world_from_pelvis, points, &chosen_leg[0], &chosen_leg[1]);
  }
  for (size_t side = 0; side < 2; ++side) {
    if (leg_followed[side]) continue;
    fit_.joints_across_spine += fitting::DropLegJointsAcrossSpine(leg_spine, world_from_pelvis, points,
                                                                  side == 0 ? +1 : -1, &chosen_leg[side]);
  }

  auto take = [&](const fitting::Chain& chain, size_t j, Joint joint, const Vec3d& fixed) {
    if (chain.points[j] == -1) return;
    const auto index = static_cast<size_t>(joint);
    const Vec3d& position = chain.Position(points, j);
    fit_.skeleton.Set(joint, position);
    fit_.point_of_joint[index] = chain.points[j] < 0 ? -1 : chain.points[j];
    fit_.predicted[index] = chain.IsStandIn(j);
    chain_position_[index] = position;
    chain_parent_[index] = j == 0 ? fixed : chain.Position(points, j - 1);
    const fitting::ExpectedJoint& e = expected_[index];
    agreed_[index] = e.valid && glm::length(position - (chain_parent_[index] + e.offset_from_parent_mm)) <= e.agree_gate_mm;
  };
  for (size_t side = 0; side < 2; ++side) {
    const Vec3d shoulder = *fit_.skeleton.Get(kShoulder[side]);
    const Vec3d hip = LegStart(side, world_from_pelvis);
    AnchorStandIns(points, shoulder, kArm[side], 2, &chosen_arm[side], frame_index);
    AnchorStandIns(points, hip, kLeg[side], 3, &chosen_leg[side], frame_index);
    for (size_t j = 0; j < 2; ++j) take(chosen_arm[side], j, kArm[side][j], shoulder);
    if (distances[side]->wrist_band_mm > 0.0 && chosen_arm[side].points[1] != -1 && !chosen_arm[side].IsFromModel(1)) {
      FollowWristBand(side, points, chosen_arm[side], frame_index);
    }
    // A leg joint dropped by step 8 leaves its children without a parent: they go too.
    for (size_t j = 0; j < 3; ++j) {
      if (j > 0 && chosen_leg[side].points[j - 1] == -1) chosen_leg[side].points[j] = -1;
      take(chosen_leg[side], j, kLeg[side][j], hip);
    }
    // Found again, the widening goes as it came, a step a frame, once the history follows the
    // knee (only then does the learned range follow the thigh: LearnLegRanges, half the tolerance
    // a frame).
    const bool knee_followed = chosen_leg[side].points[0] >= 0 && agreed_[static_cast<size_t>(kLeg[side][0])];
    // Lost only after the history had followed the knee (confirmed): a leg not yet found at the
    // take's start has no learned thigh to outgrow, and a wide shell there took a forearm marker
    // for the knee of a hockey player's leg.
    const JointMemory& knee_memory = memory_[static_cast<size_t>(kLeg[side][0])];
    if (chosen_leg[side].points[0] == -1 && knee_memory.valid && knee_memory.confirmed >= kConfirmedToStandIn) {
      leg_lost_frames_[side] = std::min(leg_lost_frames_[side] + 1, kLostLegWideningFrames);
    } else if (knee_followed) {
      leg_lost_frames_[side] = std::max(leg_lost_frames_[side] - 1, 0);
    }
    // Step 9: the elbow by IK (it keeps its marker's label; only the position moves).
    const auto elbow = fit_.skeleton.Get(kArm[side][0]);
    const auto wrist = fit_.skeleton.Get(kArm[side][1]);
    if (config_.ik_enabled && elbow && wrist) {
      const LimbDistances& d = *distances[side];
      fit_.skeleton.Set(kArm[side][0],
                        fitting::ElbowByIk(shoulder, *elbow, *wrist, d.shoulder_elbow_mm, d.elbow_wrist_mm,
                                           world_from_pelvis, side == 0));
    }
  }
}

void SkeletonFitter::FollowWristBand(size_t side, std::span<const Vec3d> points, const fitting::Chain& arm,
                                     uint64_t frame_index) {
  // The wrist of a two-marker band is one of its markers, the same one from frame to frame (the
  // band's followed marker), as every other limb joint of the fitter is a marker; the band's centre
  // is the midpoint with fit.wrist_band_partner. A wrist that moved from the centre to the marker
  // seen where one was hidden, or from one marker to the other, moved by half or all of the band
  // (41 / 82 mm on an adult's Plug-in-Gait wrist, 130 mm on hockey gloves), and a wrong partner
  // put every centre off (a band re-strapped after its static).
  const LimbDistances& d = side == 0 ? config_.left : config_.right;
  const auto wrist = static_cast<size_t>(kArm[side][1]);
  const Vec3d elbow = arm.Position(points, 0);
  BandMemory& band = band_[side];
  const bool recent = band.valid && frame_index > band.frame &&
                      frame_index - band.frame <= static_cast<uint64_t>(std::max(config_.predict_frames, 1));
  const double gate = config_.identity_gate_mm;
  // Where the band's markers would be had the band moved with the elbow.
  const Vec3d moved = elbow - band.elbow;
  // Which of the band's markers a point is (0: the followed one, 1: the other): the one whose place
  // lies within half the band of it, the places carried on (in this order) at the band's own pace
  // (its centre's last step per frame), moved with the elbow, and as they were. The elbow's move is
  // trusted while it is less than the band's width: an arm that swung further also turned its
  // forearm (a child's fast arm: the places moved with the elbow 26-60 mm off after three frames,
  // where a finger marker then took the followed marker's place). The pace comes first: a wrong
  // point taken for the elbow (another actor passing) had moved the places 63 mm where the band
  // moved 28, and the band's markers swapped for 17 frames. -1: neither (a forearm or finger marker
  // the chain took).
  const bool elbow_kept = recent && glm::length(moved) <= glm::length(band.marker[1] - band.marker[0]);
  const Vec3d carried = band.velocity_mm_per_frame * static_cast<double>(frame_index - band.frame);
  std::array<Vec3d, 3> shifts{};
  size_t num_shifts = 0;
  if (recent && band.paced) shifts[num_shifts++] = carried;
  if (elbow_kept) shifts[num_shifts++] = moved;
  shifts[num_shifts++] = Vec3d(0.0);
  auto band_identity = [&](const Vec3d& p) -> int {
    if (!recent) return -1;
    const double half_band = 0.5 * glm::length(band.marker[1] - band.marker[0]);
    for (size_t k = 0; k < num_shifts; ++k) {
      const Vec3d& shift = shifts[k];
      const double d0 = glm::length(p - (band.marker[0] + shift)), d1 = glm::length(p - (band.marker[1] + shift));
      if (std::min(d0, d1) <= half_band) return d0 <= d1 ? 0 : 1;
    }
    return -1;
  };
  // This frame's band markers: `seen` (the chain's, or with the chain's hidden, a free point where
  // the band's last state puts one of them) and its partner.
  int32_t seen = arm.IsStandIn(1) ? -1 : arm.points[1];
  // The free point nearest where the band, moved by `shift` (with the elbow: `moved`), puts one of
  // its markers (not marker `skip`), within `radius_mm`; neither `exclude` nor the chain's elbow.
  // -1: none.
  auto at_band_place = [&](int skip, int32_t exclude, double radius_mm, const Vec3d& shift) {
    int32_t found = -1;
    double best = radius_mm;
    for (int32_t p : free_points_) {
      if (p == exclude || p == arm.points[0]) continue;
      for (int j = 0; j < 2; ++j) {
        if (j == skip) continue;
        const double distance = glm::length(points[static_cast<size_t>(p)] - (band.marker[static_cast<size_t>(j)] + shift));
        if (distance <= best) {
          best = distance;
          found = p;
        }
      }
    }
    return found;
  };
  if (seen < 0) {
    if (!recent) return;  // the chain's stand-in stays the wrist
    // Where the band's own pace carries it first, as band_identity looks: the elbow the band was
    // last stored with may have stood in (its marker hidden, the stand-in 33 mm off), and the places
    // moved with the real elbow seen again lay that far off the band's markers, seen where they were.
    if (band.paced) seen = at_band_place(-1, -1, gate, carried);
    if (seen < 0) seen = at_band_place(-1, -1, gate, moved);
    if (seen < 0) return;
  }
  int32_t partner = -1;
  if (!arm.IsStandIn(1)) {
    const Vec3d& seen_mm = points[static_cast<size_t>(seen)];
    const int k = band_identity(seen_mm);
    std::optional<Vec3d> expected_partner;
    if (k >= 0) expected_partner = band.marker[1 - k] + (seen_mm - band.marker[k]);
    // The band's width as last measured: a strap that slides along the forearm changes it (20 mm
    // over a child's trial); the static's width starts it.
    const double band_mm = recent ? glm::length(band.marker[1] - band.marker[0]) : d.wrist_band_mm;
    partner = fitting::FindWristBandPartner(points, free_points_, seen, arm.points[0] < 0 ? -1 : arm.points[0], elbow,
                                            band_mm, config_.WristBandTolerance(), d.elbow_wrist_mm,
                                            config_.ArmTolerances()[1], expected_partner, gate);
    // No partner where the chain's marker puts it, but a point where the band, moved with the
    // elbow, puts one of its markers (the other one, where the chain's marker is one), and not at
    // the band's width from the chain's marker: the chain took a stray point beside the hidden band
    // marker (a ghost 33-47 mm off it), and the point seen is the band's other marker.
    if (partner < 0 && recent) {
      const int32_t other = at_band_place(k, seen, 0.5 * gate, moved);
      if (other >= 0 &&
          std::abs(glm::length(points[static_cast<size_t>(other)] - seen_mm) - band_mm) > config_.WristBandTolerance())
        seen = other;
    }
  }
  auto output = [&](int32_t point, const Vec3d& position, bool predicted) {
    fit_.skeleton.Set(kArm[side][1], position);
    fit_.point_of_joint[wrist] = point;
    fit_.predicted[wrist] = predicted;
    chain_position_[wrist] = position;
  };
  // The band's pace: its centre's move per frame since its last state, kept while it is recent.
  auto pace = [&](const std::array<Vec3d, 2>& now) {
    if (!recent) return Vec3d(0.0);
    return (0.5 * (now[0] + now[1]) - 0.5 * (band.marker[0] + band.marker[1])) / static_cast<double>(frame_index - band.frame);
  };
  // `continues`: the pair is the band's last pair (its pace carries on); else a new pair, whose centre
  // may lie anywhere beside the old one's: no pace until its next state.
  auto start_band = [&](int32_t followed, int32_t other, bool continues) {
    const std::array<Vec3d, 2> now{points[static_cast<size_t>(followed)], points[static_cast<size_t>(other)]};
    const bool paced = continues && recent;
    band = BandMemory{now, elbow, paced ? pace(now) : Vec3d(0.0), paced, frame_index, true};
    fit_.wrist_band_partner[side] = other;
    output(followed, band.marker[0], false);
  };
  const int seen_id = band_identity(points[static_cast<size_t>(seen)]);
  const int partner_id = partner >= 0 ? band_identity(points[static_cast<size_t>(partner)]) : -1;
  if (partner >= 0 && seen_id >= 0 && partner_id >= 0 && seen_id != partner_id) {
    // Both seen where the band was: the followed one stays the wrist.
    if (seen_id == 0) start_band(seen, partner, true);
    else start_band(partner, seen, true);
    return;
  }
  // The chain's marker and its partner are not where the band was, or only one of them is: a
  // pair that fits the band better than the remembered pair does now is the band (the band
  // started on a finger marker beside one band marker while the other was hidden). Judged from an
  // elbow that is where the band's was, give or take the band's width: from a wrong one (the
  // elbow marker hidden and an upper-arm marker 480 mm off taken for it), a glove's finger marker
  // and the band's other marker fit as well as the band did.
  if (partner >= 0 && recent && elbow_kept && (seen_id < 0 || partner_id < 0 || seen_id == partner_id)) {
    const Vec3d& one_mm = points[static_cast<size_t>(partner_id >= 0 ? partner : seen)];
    const int k = partner_id >= 0 ? partner_id : std::max(seen_id, 0);
    const Vec3d remembered_other = band.marker[static_cast<size_t>(1 - k)] + (one_mm - band.marker[static_cast<size_t>(k)]);
    auto misfit = [&](const Vec3d& a, const Vec3d& b) {
      return fitting::WristBandMisfit(elbow, a, b, d.wrist_band_mm, config_.WristBandTolerance(), d.elbow_wrist_mm,
                                      config_.ArmTolerances()[1]);
    };
    constexpr double kClearlyBetter = 1.0;  // in tolerances squared
    if (misfit(points[static_cast<size_t>(seen)], points[static_cast<size_t>(partner)]) + kClearlyBetter <
        misfit(one_mm, remembered_other)) {
      start_band(seen, partner, false);
      return;
    }
  }
  if (seen_id < 0 && partner_id < 0) {
    // No band state, or neither point where it puts the band: afresh, the chain's marker. The band
    // starts here with a partner beside it that makes a pair as the static taught (a ghost or a
    // finger marker at about the band's width from it does not); otherwise the marker is the wrist.
    constexpr double kBandStartMisfit = 1.0;  // in tolerances squared (WristBandMisfit)
    if (partner >= 0 && fitting::WristBandMisfit(elbow, points[static_cast<size_t>(seen)],
                                                 points[static_cast<size_t>(partner)], d.wrist_band_mm,
                                                 config_.WristBandTolerance(), d.elbow_wrist_mm,
                                                 config_.ArmTolerances()[1]) <= kBandStartMisfit) {
      start_band(seen, partner, false);
    } else if (seen != arm.points[1]) {
      output(seen, points[static_cast<size_t>(seen)], false);
    }
    return;
  }
  // One band marker seen (the other hidden, or a point that is not the band's): the band's state
  // moves along with it; the followed marker is it, or where the band puts it (predicted).
  const bool seen_is_band = seen_id >= 0 && (partner_id < 0 || seen_id == partner_id);
  const int32_t one = seen_is_band ? seen : partner;
  const int k = seen_is_band ? seen_id : partner_id;
  const Vec3d& one_mm = points[static_cast<size_t>(one)];
  // The band sits on the forearm and turns with it: the hidden marker keeps its place against the
  // seen one turned as the forearm (elbow -> seen marker) turned since the band's last state.
  // Shifted alone, the predicted wrist lay within 2 mm of its hidden marker in 68 % of such frames
  // over ten real trials (walks, turns, hockey; bench/wrist_band_prediction.py), turned in 84 %
  // (p90 3.7 -> 2.4 mm); the forearm's twist about its own axis is what is left. Not from an elbow
  // that is a stand-in or that moved more than the band's width (it may be a wrong point).
  const bool forearm_seen = elbow_kept && (arm.points[0] >= 0 || arm.IsFromModel(0));
  const Mat3d forearm_turn =
      forearm_seen ? RotationBetweenDirections(band.marker[static_cast<size_t>(k)] - band.elbow, one_mm - elbow) : Mat3d(1.0);
  std::array<Vec3d, 2> now = band.marker;
  now[static_cast<size_t>(1 - k)] =
      one_mm + forearm_turn * (band.marker[static_cast<size_t>(1 - k)] - band.marker[static_cast<size_t>(k)]);
  now[static_cast<size_t>(k)] = one_mm;
  if (k == 1 && forearm_seen) {
    // The followed marker predicted while a free point lies where the band puts it, within half
    // the band, at the band's width from the marker seen: it is seen again. Otherwise a prediction
    // off by the forearm's twist (13 mm a frame on a dancer's 127 mm bar, the chain's wrist a
    // stand-in, so no partner was sought) carries the band's state on, the band stays recent, and
    // the marker, seen 100 mm from its prediction, is never taken back (CMU ballet: r_wrist 0.67
    // -> 0.38 once the hidden marker turned with the forearm). Judged from an elbow seen where the
    // band's was: beside a stand-in elbow the band's other marker was taken for it (a child's band
    // swapped for four frames).
    const double band_mm = glm::length(band.marker[1] - band.marker[0]);
    double nearest_mm = 0.5 * band_mm;
    int32_t back = -1;
    for (const int32_t p : free_points_) {
      if (p == one || p == arm.points[0]) continue;
      const Vec3d& q = points[static_cast<size_t>(p)];
      const double distance = glm::length(q - now[0]);
      if (distance < nearest_mm && std::abs(glm::length(q - one_mm) - band_mm) <= config_.WristBandTolerance()) {
        nearest_mm = distance;
        back = p;
      }
    }
    if (back >= 0) {
      start_band(back, one, true);
      return;
    }
  }
  band.velocity_mm_per_frame = pace(now);
  band.paced = recent;
  band.marker = now;
  band.elbow = elbow;
  band.frame = frame_index;
  if (k == 0) {
    output(one, one_mm, false);
  } else {
    fit_.wrist_band_partner[side] = one;
    output(-1, band.marker[0], true);
  }
}

void SkeletonFitter::FindChainsEndingEarly(const Vec3d& fixed_joint, std::span<const double> segment_mm,
                                           std::span<const double> tolerance_mm, std::span<const Vec3d> points,
                                           std::span<const fitting::ExpectedJoint> expected,
                                           std::span<const fitting::Chain> whole, std::vector<fitting::Chain>* ended) {
  ended->clear();
  if (!config_.prefer_continuity || expected.empty() || !expected[0].valid) return;
  if (fitting::ChooseByContinuity(fixed_joint, points, whole, segment_mm.size(), expected) >= 0) return;
  // The longest ending first: a knee and an ankle the history follows beat the knee alone.
  for (size_t joints = segment_mm.size() - 1; joints >= 1; --joints) {
    fit_.chains_truncated |= !fitting::FindChains(fixed_joint, segment_mm.first(joints), tolerance_mm.first(joints),
                                                  points, free_points_, ended, {}, expected.first(joints));
    std::erase_if(*ended, [&](const fitting::Chain& c) {
      return !fitting::EndsEarlyOnTheHistory(fixed_joint, points, c, joints, expected);
    });
    if (!ended->empty()) return;
  }
}

void SkeletonFitter::AnchorStandIns(std::span<const Vec3d> points, const Vec3d& fixed_joint, const Joint* joints,
                                    size_t count, fitting::Chain* chain, uint64_t frame_index) {
  for (size_t j = 0; j + 1 < count; ++j) {
    if (!chain->IsStandIn(j) || chain->points[j + 1] < 0) continue;
    const auto index = static_cast<size_t>(joints[j]), child = static_cast<size_t>(joints[j + 1]);
    const JointMemory& own = memory_[index];
    const JointMemory& below = memory_[child];
    const fitting::ExpectedJoint& e = expected_[child];
    if (!own.valid || !below.valid || !e.valid) continue;
    // Only after the stand-in has stood in for half of predict_frames, or once anchored: for a
    // few frames its last rate predicts better than a circle does, and the anchored memory has no
    // rate (nothing measured its motion). Anchored at once, a marker hidden for a frame lost its
    // rate and the next frames' picks jumped (9 jumps over ten seeds of the measure's 10 %
    // hidden); after 3 frames, the 20 % hidden and a child's take at 1.3 times the size lost
    // 1.5-2.5 % (a knee hidden for 3 frames came back, its ankle stood in 31 mm off). Waiting all
    // of predict_frames was too late: a walk's ankle left the shell of its knee's drifting
    // stand-in after 8 frames.
    const uint64_t wait = static_cast<uint64_t>(std::max(config_.predict_frames / 2, 1));
    if (!own.anchored && frame_index < own.frame + wait) continue;
    const Vec3d parent = j == 0 ? fixed_joint : chain->Position(points, j - 1);
    const Vec3d& stand_in = chain->stand_in_mm[j];
    const Vec3d& seen = points[static_cast<size_t>(chain->points[j + 1])];
    // The child is the marker the history follows there: within the gate of agreement.
    if (glm::length(seen - (stand_in + e.offset_from_parent_mm)) > e.agree_gate_mm) continue;
    // The circle of points at distance a from the parent and b from the child; a limb straighter
    // than its last lengths allow (skin markers slide by a few mm): the point on the line between
    // them that divides it as a and b do.
    const double a = glm::length(own.offset_mm), b = glm::length(below.offset_mm);
    const Vec3d axis = seen - parent;
    const double d = glm::length(axis);
    if (d < 1e-6 || d < std::abs(a - b) || a + b < 1e-6) continue;
    const Vec3d u = axis / d;
    if (d >= a + b) {
      chain->stand_in_mm[j] = parent + u * (d * a / (a + b));
    } else {
      const double along = (d * d + a * a - b * b) / (2.0 * d);
      const double radius = std::sqrt(std::max(a * a - along * along, 0.0));
      const Vec3d centre = parent + u * along;
      Vec3d across = stand_in - centre;
      across -= u * glm::dot(across, u);
      const double across_mm = glm::length(across);
      if (across_mm < 1e-6) continue;
      chain->stand_in_mm[j] = centre + across * (radius / across_mm);
    }
    anchored_[index] = true;
    // The first time, the child's offset jumps with its parent's move: no rate from before.
    if (!own.anchored) identity_changed_[child] = true;
  }
}

int SkeletonFitter::TakeBackAnchoredJoints(std::span<const fitting::Chain> chains, int chosen, size_t count,
                                           const Joint* joints, std::span<const Vec3d> points) {
  if (chosen < 0) return chosen;
  const fitting::Chain& c = chains[static_cast<size_t>(chosen)];
  auto anchored = [&](size_t k) { return c.IsStandIn(k) && memory_[static_cast<size_t>(joints[k])].anchored; };
  bool any = false;
  for (size_t k = 0; k < count; ++k) any |= anchored(k);
  if (!any) return chosen;
  int best = chosen;
  double best_mm = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < chains.size(); ++i) {
    const fitting::Chain& other = chains[i];
    bool same_elsewhere = true;
    double off_mm = 0.0;
    for (size_t k = 0; k < count && same_elsewhere; ++k) {
      if (anchored(k)) {
        same_elsewhere = other.points[k] >= 0;
        if (same_elsewhere) off_mm += glm::length(points[static_cast<size_t>(other.points[k])] - c.stand_in_mm[k]);
      } else {
        same_elsewhere = other.points[k] == c.points[k];
      }
    }
    if (same_elsewhere && off_mm < best_mm) {
      best_mm = off_mm;
      best = static_cast<int>(i);
    }
  }
  if (best != chosen) {
    for (size_t k = 0; k < count; ++k)
      if (anchored(k))
        for (size_t below = k; below < count; ++below) identity_changed_[static_cast<size_t>(joints[below])] = true;
  }
  return best;
}

void SkeletonFitter::RememberLimbs(uint64_t frame_index) {
  // Only markers measured in this frame (and kept by the history check) feed the memory.
  for (size_t side = 0; side < 2; ++side) {
    for (const Joint* joints : {kArm[side], kLeg[side]}) {
      const size_t count = joints == kArm[side] ? 2 : 3;
      for (size_t j = 0; j < count; ++j) {
        const auto index = static_cast<size_t>(joints[j]);
        JointMemory& m = memory_[index];
        if (anchored_[index] && fit_.predicted[index]) {
          // Goes on where AnchorStandIns put it, without a rate (nothing measured its motion).
          m.offset_mm = chain_position_[index] - chain_parent_[index];
          m.offset_velocity_mm = Vec3d(0.0);
          m.has_velocity = false;
          m.acceleration_mm = 0.0;
          m.frame = frame_index;
          m.anchored = true;
          continue;
        }
        if (fit_.point_of_joint[index] < 0) continue;
        const Vec3d offset = chain_position_[index] - chain_parent_[index];
        // A rate from measurements at most 3 frames apart: older ones say little about now.
        const bool had_velocity = m.has_velocity;
        const Vec3d old_velocity = m.offset_velocity_mm;
        m.has_velocity = m.valid && frame_index > m.frame && frame_index <= m.frame + 3 && !identity_changed_[index];
        const double gap = m.has_velocity ? static_cast<double>(frame_index - m.frame) : 1.0;
        m.offset_velocity_mm = m.has_velocity ? (offset - m.offset_mm) / gap : Vec3d(0.0);
        const double change = had_velocity && m.has_velocity ? glm::length(m.offset_velocity_mm - old_velocity) / gap : 0.0;
        m.acceleration_mm = m.has_velocity ? std::max(change, kAccelerationFade * m.acceleration_mm) : 0.0;
        m.confirmed = agreed_[index] ? m.confirmed + 1 : 1;
        m.offset_mm = offset;
        m.frame = frame_index;
        m.valid = true;
        m.anchored = false;
      }
    }
  }
}

}  // namespace irmocap
