#include "irmocap/skeleton/range_of_motion.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>

#include "irmocap/geometry/rigid_fit.h"
#include "irmocap/util/check.h"

namespace irmocap {
// Named, not anonymous: the build may join this file with others into one unit (UNITY_BUILD).
namespace range_of_motion_detail {

bool IsGap(const Vec3d& p) {
  return !std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || (p.x == 0.0 && p.y == 0.0 && p.z == 0.0);
}

// The q-quantile of `values` (0 <= q <= 1; nearest rank). `values` is reordered.
double Quantile(std::vector<double>& values, double q) {
  const size_t rank = static_cast<size_t>(std::ceil(q * static_cast<double>(values.size()))) - (q > 0.0 ? 1 : 0);
  const size_t k = std::min(rank, values.size() - 1);
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

std::string JoinLabels(const std::vector<std::string>& list) {
  std::string out;
  for (const std::string& s : list) out += (out.empty() ? "" : ", ") + s;
  return out;
}

std::string Mm(double v) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(1);
  out << v;
  return out.str();
}

// The trial's points by label, frame by frame.
class LabelledFrames {
 public:
  LabelledFrames(std::span<const std::string> labels, std::span<const Vec3d> frames_mm, size_t num_frames)
      : labels_(labels), frames_mm_(frames_mm), num_frames_(num_frames) {}
  size_t num_frames() const { return num_frames_; }
  int Column(const std::string& label) const {
    const auto at = std::find(labels_.begin(), labels_.end(), label);
    return at == labels_.end() ? -1 : static_cast<int>(at - labels_.begin());
  }
  // The point of `column` in `frame`, or nullopt (no such label, or a gap).
  std::optional<Vec3d> At(size_t frame, int column) const {
    if (column < 0) return std::nullopt;
    const Vec3d& p = frames_mm_[frame * labels_.size() + static_cast<size_t>(column)];
    if (IsGap(p)) return std::nullopt;
    return p;
  }

 private:
  std::span<const std::string> labels_;
  std::span<const Vec3d> frames_mm_;
  size_t num_frames_;
};

// The pose of `model` in `frame` from its labelled rigid markers (nullopt: fewer than 3 seen).
std::optional<Rigid3> PoseInFrame(const RigidModel& model, const std::vector<int>& columns, const LabelledFrames& trial,
                                  size_t frame) {
  std::vector<Vec3d> local, world;
  for (size_t i = 0; i < model.markers_mm.size(); ++i) {
    if (!model.IsRigid(i)) continue;
    if (auto p = trial.At(frame, columns[i])) {
      local.push_back(model.markers_mm[i]);
      world.push_back(*p);
    }
  }
  if (local.size() < 3) return std::nullopt;
  auto fit = FitRigid(local, world);
  if (!fit) return std::nullopt;
  return fit->target_from_source;
}

// The layout the trial holds a model's markers in, where the static's is not it. A T-pose static
// holds a runner's acromia 342 mm apart and the run 391-414 mm (Hamner 2010's set, whose trunk has
// one thorax marker, so the acromia are rigid on the chest): in most frames no triangle at the
// static's distances is there to be found, whatever the tolerance, and the chest was found in 15-20 %
// of the run. Where the static's rigid distances are off by more than the model's tolerance in the
// median frame, the layout becomes the trial's mean shape (generalized Procrustes over the frames
// that show every rigid marker), put on the static's layout by a least-squares fit so that the
// model's frame stays where the static put it (the relations taught between the models hold);
// each loose marker moves to its mean place in that frame. The static's layout stays where it
// holds: the Plug-in-Gait torso's distances stay within a few mm of it in a walk. Returns the note's
// text, empty when the layout stays.
std::string LearnLayout(RigidModel* model, const std::vector<int>& columns, const LabelledFrames& trial,
                        const RangeOfMotionOptions& options) {
  std::vector<size_t> rigid;
  for (size_t i = 0; i < model->markers_mm.size(); ++i)
    if (model->IsRigid(i)) rigid.push_back(i);
  std::vector<Vec3d> taught;
  for (size_t i : rigid) taught.push_back(model->markers_mm[i]);
  // The frames with every rigid marker, and how far the static's distances are off in each.
  std::vector<std::vector<Vec3d>> frames;
  std::vector<size_t> frame_of;  // each of `frames`' frame in the trial
  std::vector<double> deviation;
  for (size_t f = 0; f < trial.num_frames(); ++f) {
    std::vector<Vec3d> world;
    for (size_t i : rigid) {
      const std::optional<Vec3d> p = trial.At(f, columns[i]);
      if (!p) break;
      world.push_back(*p);
    }
    if (world.size() != rigid.size()) continue;
    double worst = 0.0;
    for (size_t a = 0; a < rigid.size(); ++a)
      for (size_t b = a + 1; b < rigid.size(); ++b)
        worst = std::max(worst, std::abs(glm::length(world[a] - world[b]) - glm::length(taught[a] - taught[b])));
    deviation.push_back(worst);
    frames.push_back(std::move(world));
    frame_of.push_back(f);
  }
  if (frames.size() < options.min_frames) return {};
  const double median_deviation = Quantile(deviation, 0.5);
  if (median_deviation <= model->tolerance_mm) return {};

  std::vector<Vec3d> layout = taught;
  for (int iteration = 0; iteration < 20; ++iteration) {
    std::vector<Vec3d> mean(rigid.size(), Vec3d(0.0));
    for (size_t f = 0; f < frames.size(); ++f) {
      const std::optional<RigidFit> fit = FitRigid(layout, frames[f]);
      if (!fit) return {};
      const Rigid3 local_from_world = fit->target_from_source.Inverse();
      for (size_t k = 0; k < rigid.size(); ++k) mean[k] += local_from_world * frames[f][k];
    }
    for (Vec3d& m : mean) m /= static_cast<double>(frames.size());
    const std::optional<RigidFit> onto_static = FitRigid(mean, taught);
    if (!onto_static) return {};
    double moved = 0.0;
    for (size_t k = 0; k < rigid.size(); ++k) {
      const Vec3d next = onto_static->target_from_source * mean[k];
      moved = std::max(moved, glm::length(next - layout[k]));
      layout[k] = next;
    }
    if (moved < 0.01) break;
  }
  // The pair whose distance changed most, for the note.
  size_t pair_a = 0, pair_b = 1;
  double most = -1.0;
  for (size_t a = 0; a < rigid.size(); ++a)
    for (size_t b = a + 1; b < rigid.size(); ++b) {
      const double change = std::abs(glm::length(layout[a] - layout[b]) - glm::length(taught[a] - taught[b]));
      if (change > most) {
        most = change;
        pair_a = a;
        pair_b = b;
      }
    }
  std::string note = StrCat("layout learned from the trial's mean shape (", frames.size(),
                            " frames; the static's distances were ", Mm(median_deviation), " mm off in the median frame, ",
                            "tolerance ", Mm(model->tolerance_mm), " mm; ", model->MarkerName(rigid[pair_a]), "-",
                            model->MarkerName(rigid[pair_b]), " ", Mm(glm::length(taught[pair_a] - taught[pair_b])), " -> ",
                            Mm(glm::length(layout[pair_a] - layout[pair_b])), " mm)");
  for (size_t k = 0; k < rigid.size(); ++k) model->markers_mm[rigid[k]] = layout[k];
  // A loose marker: its mean place in the poses of the new layout (each frame posed once).
  if (model->NumRigid() == model->markers_mm.size()) return note;
  std::vector<std::optional<Rigid3>> local_from_world(frames.size());
  for (size_t k = 0; k < frames.size(); ++k)
    if (const std::optional<RigidFit> fit = FitRigid(layout, frames[k])) local_from_world[k] = fit->target_from_source.Inverse();
  for (size_t i = 0; i < model->markers_mm.size(); ++i) {
    if (model->IsRigid(i)) continue;
    Vec3d sum(0.0);
    size_t seen = 0;
    for (size_t k = 0; k < frames.size(); ++k) {
      const std::optional<Vec3d> p = trial.At(frame_of[k], columns[i]);
      if (!local_from_world[k] || !p) continue;
      sum += *local_from_world[k] * *p;
      ++seen;
    }
    if (seen >= options.min_frames) model->markers_mm[i] = sum / static_cast<double>(seen);
  }
  return note;
}

void LearnModel(RigidModel* model, const LabelledFrames& trial, const RangeOfMotionOptions& options,
                std::vector<std::string>* notes) {
  std::vector<int> columns;
  for (size_t i = 0; i < model->markers_mm.size(); ++i)
    columns.push_back(i < model->marker_names.size() ? trial.Column(model->marker_names[i]) : -1);
  const std::string layout_note = LearnLayout(model, columns, trial, options);
  std::vector<double> pair_deviation, drift;
  std::vector<std::vector<double>> stray(model->markers_mm.size());
  for (size_t f = 0; f < trial.num_frames(); ++f) {
    const std::optional<Rigid3> pose = PoseInFrame(*model, columns, trial, f);
    if (!pose) continue;
    double worst_pair = 0.0, worst_drift = 0.0;
    for (size_t a = 0; a < model->markers_mm.size(); ++a) {
      const std::optional<Vec3d> pa = trial.At(f, columns[a]);
      if (!pa) continue;
      const double off = glm::length(*pose * model->markers_mm[a] - *pa);
      if (!model->IsRigid(a)) {
        stray[a].push_back(off);
        continue;
      }
      worst_drift = std::max(worst_drift, off);
      for (size_t b = a + 1; b < model->markers_mm.size(); ++b) {
        if (!model->IsRigid(b)) continue;
        if (auto pb = trial.At(f, columns[b])) {
          const double taught = glm::length(model->markers_mm[a] - model->markers_mm[b]);
          worst_pair = std::max(worst_pair, std::abs(glm::length(*pa - *pb) - taught));
        }
      }
    }
    pair_deviation.push_back(worst_pair);
    drift.push_back(worst_drift);
  }
  if (pair_deviation.size() < options.min_frames) {
    notes->push_back(StrCat("range of motion: model ", model->name, " posed in ", pair_deviation.size(), " frames (",
                            options.min_frames, " needed): its static tolerances stay"));
    return;
  }
  const double tolerance = Quantile(pair_deviation, options.coverage) + options.margin_mm;
  const double skin = Quantile(drift, options.coverage) + options.margin_mm;
  std::string note = StrCat("range of motion: model ", model->name, " (", drift.size(), " frames): ",
                            layout_note.empty() ? "" : layout_note + "; ", "distances within ", Mm(tolerance), " mm of ",
                            layout_note.empty() ? "the static's" : "that shape's", " (tolerance stays ",
                            Mm(model->tolerance_mm), ")");
  // The distance tolerance stays the static's: it is how far one frame's distances may differ from
  // the tracked layout, which follows the skin (tried: the trial's deviation from the static as
  // the tolerance, 12 -> 21-24 mm on the Plug-in-Gait torso, let ghosts and wrong triangles in:
  // hide10 0.976 -> 0.951). What a trial shows is how far the skin goes: the drift allowance and
  // a loose marker's slack widen to it (never narrower than the static's defaults).
  if (model->skin_drift_mm > 0.0 && skin > model->skin_drift_mm) {
    note += StrCat(", skin drift ", Mm(skin), " mm (default ", Mm(model->skin_drift_mm), ")");
    model->skin_drift_mm = skin;
  }
  for (size_t i = 0; i < stray.size(); ++i) {
    if (model->IsRigid(i) || stray[i].size() < options.min_frames) continue;  // a loose marker
    const double slack = Quantile(stray[i], options.coverage) + options.margin_mm;
    note += StrCat(", ", model->MarkerName(i), " strays ", Mm(slack), " mm",
                   slack > model->marker_slack_mm[i] ? StrCat(" (slack widened from ", Mm(model->marker_slack_mm[i]), ")")
                                                     : StrCat(" (slack stays ", Mm(model->marker_slack_mm[i]), ")"));
    model->marker_slack_mm[i] = std::max(model->marker_slack_mm[i], slack);
  }
  notes->push_back(note);
}

// One limb segment's learned range: [lo, hi] with the static's value inside.
struct SegmentRange {
  bool learned = false;
  double middle_mm = 0.0, half_range_mm = 0.0, lo_mm = 0.0, hi_mm = 0.0;
  size_t samples = 0;
};

SegmentRange LearnSegment(double static_mm, std::vector<double> samples, const RangeOfMotionOptions& options) {
  SegmentRange range;
  range.samples = samples.size();
  if (samples.size() < options.min_frames) return range;
  range.lo_mm = std::min(static_mm, Quantile(samples, 1.0 - options.coverage));
  range.hi_mm = std::max(static_mm, Quantile(samples, options.coverage));
  range.middle_mm = 0.5 * (range.lo_mm + range.hi_mm);
  range.half_range_mm = 0.5 * (range.hi_mm - range.lo_mm) * (1.0 + options.extrapolation) + options.margin_mm;
  range.learned = true;
  return range;
}

// How far behind the ankle the foot's marker went along the pelvis' forward axis, as a fraction of
// the foot (the leg rule's MocapConfig::toe_behind_fraction): a runner's toe tip at push-off lies
// 0.35 of the foot behind a pelvis leaning forward, where a walk's stays within the default
// quarter. Widened to the trial's, never narrowed. `places_in(frame, joint)`: where the joint is.
template <typename PlacesIn>
void LearnToeBehind(const std::vector<RigidModel>& models, const LabelledFrames& trial, const PlacesIn& places_in,
                    const RangeOfMotionOptions& options, MocapConfig* config, std::vector<std::string>* notes) {
  const std::string& pelvis_name = config->TwoTorsoModels() ? config->pelvis_model : config->body_model;
  const RigidModel* pelvis = nullptr;
  for (const RigidModel& m : models)
    if (m.name == pelvis_name) pelvis = &m;
  if (pelvis == nullptr) return;
  std::vector<int> columns;
  for (const std::string& name : pelvis->marker_names) columns.push_back(trial.Column(name));
  std::vector<double> behind;
  double foot_mm = 0.0;
  for (size_t f = 0; f < trial.num_frames(); ++f) {
    const std::optional<Rigid3> pose = PoseInFrame(*pelvis, columns, trial, f);
    if (!pose) continue;
    const Rigid3 pelvis_from_world = pose->Inverse();
    for (const auto& [ankle_joint, toe_joint] : {std::pair{Joint::kLAnkle, Joint::kLMetatarsal},
                                                 std::pair{Joint::kRAnkle, Joint::kRMetatarsal}}) {
      const std::vector<Vec3d> ankles = places_in(f, ankle_joint), toes = places_in(f, toe_joint);
      if (ankles.empty() || toes.empty()) continue;
      Vec3d ankle(0.0), toe(0.0);
      for (const Vec3d& a : ankles) ankle += a / static_cast<double>(ankles.size());
      for (const Vec3d& t : toes) toe += t / static_cast<double>(toes.size());
      const Vec3d a = pelvis_from_world * ankle, t = pelvis_from_world * toe;
      const double length = glm::length(t - a);
      if (!(length > 0.0)) continue;
      behind.push_back((a.z - t.z) / length);
      foot_mm += length;
    }
  }
  if (behind.size() < options.min_frames) return;
  foot_mm /= static_cast<double>(behind.size());
  // The margin is a few mm at the toe, as every learned range's.
  const double learned = std::min(0.95, Quantile(behind, options.coverage) + options.margin_mm / foot_mm);
  if (learned <= config->toe_behind_fraction) {
    notes->push_back(StrCat("range of motion: the foot's marker ",
                            learned > 0.0 ? StrCat("went ", Mm(100.0 * learned), " % of the foot behind the ankle")
                                          : std::string("stayed in front of the ankle"),
                            " (", behind.size(), " samples), within the rule's ", Mm(100.0 * config->toe_behind_fraction),
                            " % of the foot behind it"));
    return;
  }
  notes->push_back(StrCat("range of motion: the foot's marker went ", Mm(100.0 * learned), " % of the foot behind the ankle (",
                          behind.size(), " samples; the rule allowed ", Mm(100.0 * config->toe_behind_fraction),
                          " %): the legs' rule takes the trial's"));
  config->toe_behind_fraction = learned;
}

}  // namespace range_of_motion_detail

using namespace range_of_motion_detail;

void LearnFromRangeOfMotion(const MarkerSet& set, std::span<const std::string> labels, std::span<const Vec3d> frames_mm,
                            size_t num_frames, TaughtActor* taught, const RangeOfMotionOptions& options) {
  IRMOCAP_THROW_CHECK(taught != nullptr) << "LearnFromRangeOfMotion: no taught actor";
  IRMOCAP_THROW_CHECK(frames_mm.size() == num_frames * labels.size())
      << "the range-of-motion trial has " << frames_mm.size() << " points for " << num_frames << " frames of "
      << labels.size() << " labels";
  IRMOCAP_THROW_CHECK(options.coverage > 0.5 && options.coverage <= 1.0 && options.margin_mm >= 0.0)
      << "LearnFromRangeOfMotion: coverage must lie in (0.5, 1] and the margin be >= 0 mm";
  IRMOCAP_THROW_CHECK(num_frames >= options.min_frames)
      << "the range-of-motion trial has " << num_frames << " frames; it needs at least " << options.min_frames
      << " (a few seconds of the subject moving every joint)";
  const LabelledFrames trial(labels, frames_mm, num_frames);
  // Every model marker and every joint marker, but a cluster joint's calibration markers: the
  // static's only (a lab's motion trials carry the cluster instead).
  std::vector<std::string> missing;
  for (const std::string& label : set.MissingLabels(labels)) {
    bool calibration_only = true;
    for (const MarkerSetModel& m : set.models)
      calibration_only &= std::find(m.markers.begin(), m.markers.end(), label) == m.markers.end();
    for (size_t i = 0; i < kMarkerSetJoints.size(); ++i) {
      const auto& markers = set.joint_markers[i];
      if (set.joint_cluster[i].empty() && std::find(markers.begin(), markers.end(), label) != markers.end())
        calibration_only = false;
    }
    if (!calibration_only) missing.push_back(label);
  }
  IRMOCAP_THROW_CHECK(missing.empty()) << "the range-of-motion trial lacks " << set.name << " markers "
                                       << JoinLabels(missing) << "; label them (the static's labels) or leave --rom out";
  for (RigidModel& model : taught->models) LearnModel(&model, trial, options, &taught->notes);

  MocapConfig& config = taught->config;
  auto columns_of = [&](Joint joint) {
    std::vector<int> columns;
    for (const std::string& label : set.JointMarkers(joint)) columns.push_back(trial.Column(label));
    return columns;
  };
  // Where a joint is in frame f: its markers (all of them seen), or for a point of a limb cluster
  // (whose calibration markers the motion lacks) that point carried by the cluster's pose, as the
  // fitter places it. Empty: not known in that frame.
  struct ClusterJoint {
    const RigidModel* cluster = nullptr;
    std::vector<int> columns;
    Vec3d point_mm{0.0};
  };
  std::map<Joint, ClusterJoint> cluster_joints;
  for (const LimbModel& limb : config.limb_models) {
    const std::optional<Joint> joint = JointFromName(limb.joint);
    if (!joint) continue;
    for (const RigidModel& m : taught->models) {
      if (m.name != limb.model) continue;
      ClusterJoint c{&m, {}, limb.joint_in_model_mm};
      for (const std::string& name : m.marker_names) c.columns.push_back(trial.Column(name));
      cluster_joints[*joint] = std::move(c);
    }
  }
  auto places_in = [&](size_t f, Joint joint) {
    std::vector<Vec3d> places;
    if (const auto c = cluster_joints.find(joint); c != cluster_joints.end()) {
      if (auto pose = PoseInFrame(*c->second.cluster, c->second.columns, trial, f)) places.push_back(*pose * c->second.point_mm);
      return places;
    }
    for (int column : columns_of(joint)) {
      const auto p = trial.At(f, column);
      if (!p) return std::vector<Vec3d>{};
      places.push_back(*p);
    }
    return places;
  };
  // The static's distance definition (labelled_static.cc): the mean over the two joints' places.
  auto distance_in = [&](size_t f, Joint a, Joint b) -> std::optional<double> {
    const std::vector<Vec3d> from = places_in(f, a), to = places_in(f, b);
    if (from.empty() || to.empty()) return std::nullopt;
    double sum = 0.0;
    for (const Vec3d& x : from)
      for (const Vec3d& y : to) sum += glm::length(x - y);
    return sum / static_cast<double>(from.size() * to.size());
  };
  const RigidModel* pelvis = nullptr;
  std::vector<int> pelvis_columns;
  if (config.hip_centres) {
    for (const RigidModel& m : taught->models)
      if (m.name == config.pelvis_model || (config.pelvis_model.empty() && m.name == config.body_model)) pelvis = &m;
    if (pelvis != nullptr)
      for (const std::string& name : pelvis->marker_names) pelvis_columns.push_back(trial.Column(name));
  }
  const Joint kSides[2][7] = {
      {Joint::kLShoulder, Joint::kLElbow, Joint::kLWrist, Joint::kLHip, Joint::kLKnee, Joint::kLAnkle, Joint::kLMetatarsal},
      {Joint::kRShoulder, Joint::kRElbow, Joint::kRWrist, Joint::kRHip, Joint::kRKnee, Joint::kRAnkle, Joint::kRMetatarsal}};
  enum Segment { kShoulderElbow, kElbowWrist, kHipKnee, kKneeAnkle, kAnkleFoot, kWristBand, kNumSegments };
  static const char* const kSegmentName[kNumSegments] = {"shoulder-elbow", "elbow-wrist", "hip-knee",
                                                         "knee-ankle",     "ankle-foot",  "wrist band"};
  // Each segment's tolerance as the fitter reads it, and what the range of motion makes of it: the
  // larger side's.
  const std::array<double, 2> arm = config.ArmTolerances();
  const std::array<double, 3> leg = config.LegTolerances();
  const std::array<double, kNumSegments> default_tolerance = {arm[0], arm[1], leg[0], leg[1], leg[2],
                                                              config.WristBandTolerance()};
  std::array<double, kNumSegments> tolerance = default_tolerance;
  std::array<bool, kNumSegments> any_learned{};
  for (int side = 0; side < 2; ++side) {
    const auto& j = kSides[side];
    LimbDistances& d = side == 0 ? config.left : config.right;
    std::array<double*, kNumSegments> value = {&d.shoulder_elbow_mm, &d.elbow_wrist_mm, &d.hip_knee_mm,
                                               &d.knee_ankle_mm,     &d.ankle_foot_mm,  &d.wrist_band_mm};
    std::array<std::vector<double>, kNumSegments> samples;
    const Vec3d hip_centre_local = side == 0 ? config.left_hip_centre_mm : config.right_hip_centre_mm;
    const std::vector<int> band = columns_of(j[2]);
    const std::array<std::pair<Joint, Joint>, 5> pairs = {{{j[0], j[1]}, {j[1], j[2]}, {j[3], j[4]}, {j[4], j[5]}, {j[5], j[6]}}};
    for (size_t f = 0; f < num_frames; ++f) {
      for (size_t s = 0; s < pairs.size(); ++s) {
        if (s == kHipKnee && config.hip_centres) continue;
        if (auto dist = distance_in(f, pairs[s].first, pairs[s].second)) samples[s].push_back(*dist);
      }
      if (config.hip_centres && pelvis != nullptr) {
        if (auto pose = PoseInFrame(*pelvis, pelvis_columns, trial, f)) {
          const Vec3d hip = *pose * hip_centre_local;
          const std::vector<Vec3d> knee = places_in(f, j[4]);
          double sum = 0.0;
          for (const Vec3d& k : knee) sum += glm::length(k - hip);
          if (!knee.empty()) samples[kHipKnee].push_back(sum / static_cast<double>(knee.size()));
        }
      }
      if (band.size() == 2 && d.wrist_band_mm > 0.0) {
        const auto a = trial.At(f, band[0]), b = trial.At(f, band[1]);
        if (a && b) samples[kWristBand].push_back(glm::length(*a - *b));
      }
    }
    // A segment ending at a joint a limb cluster gives keeps the static's: the cluster's pose, not
    // a shell, places that joint. One starting there is learned (the ankle a shank cluster gives
    // to a runner's toe tip: 171-218 mm against 205 at the static, beyond the foot's shell).
    const std::array<std::pair<Joint, Joint>, kNumSegments> ends = {
        {{j[0], j[1]}, {j[1], j[2]}, {j[3], j[4]}, {j[4], j[5]}, {j[5], j[6]}, {j[2], j[2]}}};
    for (int s = 0; s < kNumSegments; ++s) {
      if (s == kWristBand && d.wrist_band_mm <= 0.0) continue;
      const auto [from, to] = ends[static_cast<size_t>(s)];
      if (!set.JointCluster(to).empty()) continue;
      const SegmentRange range = LearnSegment(*value[static_cast<size_t>(s)], samples[static_cast<size_t>(s)], options);
      if (!range.learned) {
        taught->notes.push_back(StrCat("range of motion: ", side == 0 ? "left " : "right ", kSegmentName[s], " seen in ",
                                       range.samples, " frames (", options.min_frames, " needed): the static's stays"));
        continue;
      }
      // The static's shell, its distance +- the default tolerance, widened to hold what the trial
      // needs: a learned range never narrows it (tried: the learned range alone, 6-19 mm where the
      // defaults are 25-45, took more true markers out than ghosts: hide10 0.9715 -> 0.9672 on a
      // child's walk taught with another of its walks).
      const double static_mm = *value[static_cast<size_t>(s)];
      const double lo = std::min(static_mm - default_tolerance[s], range.middle_mm - range.half_range_mm);
      const double hi = std::max(static_mm + default_tolerance[s], range.middle_mm + range.half_range_mm);
      const bool widened = hi - lo > 2.0 * default_tolerance[s] + 1e-9;
      taught->notes.push_back(StrCat("range of motion: ", side == 0 ? "left " : "right ", kSegmentName[s], " ",
                                     Mm(static_mm), " mm at the static, ", Mm(range.lo_mm), "-", Mm(range.hi_mm), " in ",
                                     range.samples, " frames",
                                     widened ? StrCat(": ", Mm(0.5 * (lo + hi)), " +- ", Mm(0.5 * (hi - lo)), " mm")
                                             : StrCat(", within the static's +- ", Mm(default_tolerance[s]), " mm")));
      if (!widened) continue;
      *value[static_cast<size_t>(s)] = 0.5 * (lo + hi);
      tolerance[static_cast<size_t>(s)] = std::max(tolerance[static_cast<size_t>(s)], 0.5 * (hi - lo));
      any_learned[static_cast<size_t>(s)] = true;
    }
  }
  LearnToeBehind(taught->models, trial, places_in, options, &config, &taught->notes);
  SegmentTolerances& t = config.segment_tolerance;
  std::array<double*, kNumSegments> tolerance_of = {&t.shoulder_elbow_mm, &t.elbow_wrist_mm, &t.hip_knee_mm,
                                                    &t.knee_ankle_mm,     &t.ankle_foot_mm,  &t.wrist_band_mm};
  for (size_t s = 0; s < kNumSegments; ++s)
    if (any_learned[s]) *tolerance_of[s] = tolerance[s];
  if (auto problem = config.Validate()) {
    IRMOCAP_THROW_CHECK(false) << "the range-of-motion trial gives an invalid MoCap configuration: " << *problem
                               << " (are its labels the static's subject's?)";
  }
}

}  // namespace irmocap
