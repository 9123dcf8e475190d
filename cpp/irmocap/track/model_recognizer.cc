#include "irmocap/track/model_recognizer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <numeric>

#include "irmocap/geometry/rigid_fit.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

// The tracker follows skin drift on a model of four or more rigid markers: three markers have no
// redundancy to tell a drifted marker from a wrong point (any triangle near the shape would do).
// Grid queries ask a little wider than the test they serve (which stays as it was, on the
// candidates): a point the old scan took at the edge of a radius is among them.
constexpr double kQueryPad = 1.0 + 1e-9;
constexpr double kQueryPadMm = 1e-6;
// A tracked pose whose loose markers are on average this far from any free point (in slacks, as
// LooseMiss) is doubtful: half of them unexplained. A pose found afresh replaces it when its cost
// is lower by this much (a tenth of the tolerance in rms and a fifth of the loose markers' slack
// together would not do).
constexpr double kDoubtfulLooseMiss = 0.5;
constexpr double kClearlyBetterCost = 0.5;

bool FollowsSkin(const RigidModel& model) { return model.skin_drift_mm > 0.0 && model.NumRigid() >= 4; }

// target_from_source mapping the triad (origin p0, X towards p1, p2 in the XY plane) of the source
// points onto that of the target points; nullopt when either triple is (nearly) collinear.
std::optional<Rigid3> TriadPose(const Vec3d& s0, const Vec3d& s1, const Vec3d& s2, const Vec3d& t0, const Vec3d& t1,
                                const Vec3d& t2) {
  auto triad = [](const Vec3d& p0, const Vec3d& p1, const Vec3d& p2) -> std::optional<Mat3d> {
    const Vec3d x = p1 - p0;
    const double lx = glm::length(x);
    if (lx < 1e-9) return std::nullopt;
    const Vec3d ux = x / lx;
    Vec3d y = (p2 - p0) - ux * glm::dot(p2 - p0, ux);
    const double ly = glm::length(y);
    if (ly < 1e-6 * lx) return std::nullopt;
    y /= ly;
    return Mat3d(ux, y, glm::cross(ux, y));
  };
  const auto source = triad(s0, s1, s2), target = triad(t0, t1, t2);
  if (!source || !target) return std::nullopt;
  // Centroids make the translation fair to all three points.
  const Mat3d rotation = *target * glm::transpose(*source);
  const Vec3d source_centre = (s0 + s1 + s2) / 3.0, target_centre = (t0 + t1 + t2) / 3.0;
  return Rigid3{rotation, target_centre - rotation * source_centre};
}

}  // namespace

void ModelRecognizerOptions::Check() const {
  IRMOCAP_THROW_CHECK(track_radius_mm > 0.0 && std::isfinite(track_radius_mm))
      << "ModelRecognizerOptions: track_radius_mm must be positive";
  IRMOCAP_THROW_CHECK(track_max_rotation_deg > 0.0 && track_max_rotation_deg <= 180.0)
      << "ModelRecognizerOptions: track_max_rotation_deg must be in (0, 180]";
  IRMOCAP_THROW_CHECK(max_track_gap_frames >= 0) << "ModelRecognizerOptions: max_track_gap_frames must not be negative";
  IRMOCAP_THROW_CHECK(coast_frames >= 0 && coast_frames <= max_track_gap_frames)
      << "ModelRecognizerOptions: coast_frames must lie in [0, max_track_gap_frames]";
  const double up_length = glm::length(up);
  IRMOCAP_THROW_CHECK(std::isfinite(up_length) && up_length > 1e-6) << "ModelRecognizerOptions: up must be a direction";
}

ModelRecognizer::ModelRecognizer(std::vector<RigidModel> models, ModelRecognizerOptions options)
    : models_(std::move(models)), options_(options) {
  options_.Check();
  up_ = glm::normalize(options_.up);
  tracks_.resize(models_.size());
  for (size_t m = 0; m < models_.size(); ++m) ResetTrack(m);
  for (const RigidModel& model : models_) {
    model.Check();
    const size_t n = model.markers_mm.size();
    std::vector<double> d(n * n, 0.0);
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < n; ++j) d[i * n + j] = glm::length(model.markers_mm[i] - model.markers_mm[j]);
    for (const double x : d) max_model_reach_mm_ = std::max(max_model_reach_mm_, x + model.tolerance_mm);
    model_distances_.push_back(std::move(d));
  }
  search_order_.resize(models_.size());
  std::iota(search_order_.begin(), search_order_.end(), size_t{0});
  std::stable_sort(search_order_.begin(), search_order_.end(), [&](size_t a, size_t b) {
    return models_[a].markers_mm.size() > models_[b].markers_mm.size();
  });
  search_rank_.resize(models_.size());
  for (size_t r = 0; r < search_order_.size(); ++r) search_rank_[search_order_[r]] = r;
  reach_.assign(models_.size(), Reach{});
  joint_reach_.assign(models_.size(), JointReach{});
  learned_layout_.resize(models_.size());
  for (size_t m = 0; m < models_.size(); ++m) learned_layout_[m].reserve(models_[m].markers_mm.size());  // no allocation when learned
  has_learned_layout_.assign(models_.size(), 0);
  followed_layout_.resize(models_.size());
  followed_distances_.resize(models_.size());
  for (size_t m = 0; m < models_.size(); ++m) {  // no allocation when kept
    followed_layout_[m].reserve(models_[m].markers_mm.size());
    followed_distances_[m].reserve(models_[m].markers_mm.size() * models_[m].markers_mm.size());
  }
  has_followed_layout_.assign(models_.size(), 0);
}

std::optional<RigidFit> ModelRecognizer::FitSourceToTarget() {
  // Bit for bit the same inputs (memcmp: -0.0 is not 0.0 here), so the same answer.
  auto same = [](const std::vector<Vec3d>& a, const std::vector<Vec3d>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3d)) == 0);
  };
  if (has_last_fit_ && same(fit_source_, last_fit_source_) && same(fit_target_, last_fit_target_)) return last_fit_;
  last_fit_ = FitRigid(fit_source_, fit_target_);
  last_fit_source_.assign(fit_source_.begin(), fit_source_.end());
  last_fit_target_.assign(fit_target_.begin(), fit_target_.end());
  has_last_fit_ = true;
  return last_fit_;
}

void ModelRecognizer::ResetTrack(size_t model_index) {
  Track& t = tracks_[model_index];
  t.has_last = t.has_before = false;
  t.frames_since = 0;
  t.two_marker_frames = 0;
  t.has_seen_local = t.layout_followed = t.kept_followed_layout = false;
  t.seen_local_frames_ago.assign(models_[model_index].markers_mm.size(), kNeverSeen);
  t.shape_frames_ago = kNeverSeen;
  t.shape_local.assign(models_[model_index].markers_mm.begin(), models_[model_index].markers_mm.end());
  t.seen_local.assign(models_[model_index].markers_mm.begin(), models_[model_index].markers_mm.end());
  t.loose_local.assign(models_[model_index].markers_mm.begin(), models_[model_index].markers_mm.end());
  t.loose_unseen_frames.assign(models_[model_index].markers_mm.size(), kNeverSeen);
  t.last_point_mm.assign(models_[model_index].markers_mm.size(), Vec3d(0.0));
  t.had_point.assign(models_[model_index].markers_mm.size(), 0);
}

void ModelRecognizer::ForgetTrack(size_t model_index) {
  IRMOCAP_THROW_CHECK(model_index < tracks_.size()) << "ForgetTrack: no model " << model_index;
  // The layouts may have come from the pose found impossible (a followed one only if this track
  // followed it: a wrong pose found afresh after the true track was lost leaves the true one's).
  if (tracks_[model_index].kept_followed_layout) has_followed_layout_[model_index] = 0;
  ResetTrack(model_index);
  has_learned_layout_[model_index] = 0;
}

void ModelRecognizer::SetReach(size_t model_index, size_t anchor_index, double reach_mm, double max_turn_deg) {
  IRMOCAP_THROW_CHECK(model_index < models_.size() && anchor_index < models_.size() && model_index != anchor_index)
      << "SetReach: models " << model_index << " and " << anchor_index << " of " << models_.size();
  IRMOCAP_THROW_CHECK(reach_mm > 0.0) << "SetReach: reach_mm must be > 0 (got " << reach_mm << ")";
  IRMOCAP_THROW_CHECK(max_turn_deg > 0.0 && max_turn_deg <= 180.0)
      << "SetReach: max_turn_deg must be in (0, 180] (got " << max_turn_deg << ")";
  reach_[model_index] = Reach{static_cast<int>(anchor_index), reach_mm, max_turn_deg};
}

void ModelRecognizer::SetJointReach(size_t model_index, const Vec3d& point_in_model_mm, size_t anchor_index,
                                    const Vec3d& point_in_anchor_mm, double distance_mm, double tolerance_mm) {
  IRMOCAP_THROW_CHECK(model_index < models_.size() && anchor_index < models_.size() && model_index != anchor_index)
      << "SetJointReach: models " << model_index << " and " << anchor_index << " of " << models_.size();
  IRMOCAP_THROW_CHECK(distance_mm >= 0.0 && tolerance_mm > 0.0 && std::isfinite(distance_mm + tolerance_mm))
      << "SetJointReach: distance_mm must be >= 0 and tolerance_mm > 0 (got " << distance_mm << ", " << tolerance_mm << ")";
  joint_reach_[model_index] =
      JointReach{static_cast<int>(anchor_index), point_in_model_mm, point_in_anchor_mm, distance_mm, tolerance_mm};
}

void ModelRecognizer::ClearReach() {
  reach_.assign(models_.size(), Reach{});
  joint_reach_.assign(models_.size(), JointReach{});
}

void ModelRecognizer::ResetTracking() {
  for (size_t m = 0; m < tracks_.size(); ++m) ResetTrack(m);
  has_learned_layout_.assign(models_.size(), 0);
  has_followed_layout_.assign(models_.size(), 0);
}

bool ModelRecognizer::Evaluate(const RigidModel& model, std::span<const Vec3d> points, Hypothesis* h,
                               double first_radius_mm, int min_matched, const std::vector<Vec3d>* layout,
                               std::span<const Vec3d> loose_layout) {
  const size_t n = model.markers_mm.size();
  const std::vector<Vec3d>& markers = layout != nullptr ? *layout : model.markers_mm;
  const std::span<const Vec3d> loose_places = loose_layout.empty() ? std::span<const Vec3d>(model.markers_mm) : loose_layout;
  rigid_count_ = model.NumRigid();
  const double min_up = std::cos(model.max_tilt_deg * std::numbers::pi / 180.0);
  // glm column 1 = the model's Y axis in world; along the world's up it is cos(tilt).
  auto plausible = [&](const Rigid3& pose) {
    return model.max_tilt_deg >= 180.0 || glm::dot(pose.rotation[1], up_) >= min_up;
  };
  if (!plausible(h->world_from_model)) return false;
  for (int pass = 0; pass < 2; ++pass) {
    const double radius = pass == 0 ? first_radius_mm : model.tolerance_mm;
    assignment_.assign(n, -1);
    fit_source_.clear();
    fit_target_.clear();
    ++stamp_;  // points taken in this pass carry the current stamp
    loose_in_world_.clear();
    for (size_t m = 0; m < n; ++m)
      if (!model.IsRigid(m)) loose_in_world_.push_back(h->world_from_model * loose_places[m]);
    size_t rigid_left = rigid_count_;
    for (size_t m = 0; m < n; ++m) {
      if (!model.IsRigid(m)) continue;  // loose markers are placed after the pose is known
      // Even if every marker still to come finds a point, too few to win: give up early.
      if (static_cast<int>(fit_source_.size() + rigid_left) < min_matched) return false;
      --rigid_left;
      const Vec3d predicted = h->world_from_model * markers[m];
      double best2 = radius * radius;
      grid_.Near(predicted, radius * kQueryPad + kQueryPadMm, &near_);
      for (const int32_t q : near_) {
        const auto p = static_cast<size_t>(q);
        if (used_[p] || taken_stamp_[p] == stamp_) continue;
        const Vec3d d = points[p] - predicted;
        const double d2 = glm::dot(d, d);
        if (d2 <= best2) {
          bool at_loose_place = false;
          for (const Vec3d& loose : loose_in_world_) {
            const Vec3d e = points[p] - loose;
            at_loose_place |= glm::dot(e, e) < d2;
          }
          if (at_loose_place) continue;
          best2 = d2;
          assignment_[m] = static_cast<int32_t>(p);
        }
      }
      if (assignment_[m] >= 0) {
        taken_stamp_[static_cast<size_t>(assignment_[m])] = stamp_;
        fit_source_.push_back(markers[m]);
        fit_target_.push_back(points[static_cast<size_t>(assignment_[m])]);
      }
    }
    // Too few markers to beat (or tie) the best hypothesis so far: no refit needed.
    if (fit_source_.size() < 3 || static_cast<int>(fit_source_.size()) < min_matched) return false;
    const auto fit = FitSourceToTarget();
    if (!fit || (pass == 1 && fit->rms_error_mm > model.tolerance_mm) || !plausible(fit->target_from_source)) return false;
    h->world_from_model = fit->target_from_source;
    h->rms_mm = fit->rms_error_mm;
    h->matched = static_cast<int>(fit_source_.size());
  }
  return true;
}

int32_t ModelRecognizer::NearestFreePoint(std::span<const Vec3d> points, const Vec3d& place, double radius_mm) {
  double best2 = radius_mm * radius_mm;
  int32_t nearest = -1;
  grid_.Near(place, radius_mm * kQueryPad + kQueryPadMm, &near_);
  for (const int32_t q : near_) {
    const auto p = static_cast<size_t>(q);
    if (used_[p]) continue;
    const Vec3d d = points[p] - place;
    if (glm::dot(d, d) <= best2) {
      best2 = glm::dot(d, d);
      nearest = q;
    }
  }
  return nearest;
}

Rigid3 ModelRecognizer::RecentredOnNearestPoints(const RigidModel& model, std::span<const Vec3d> points,
                                                 const Rigid3& pose, const std::vector<Vec3d>& layout, double radius_mm) {
  // (On the stack: a copied recognizer keeps no spare room in its vectors, and this runs rarely.)
  constexpr size_t kMostOffsets = 64;
  std::array<std::array<double, kMostOffsets>, 3> offsets;
  size_t count = 0;
  for (size_t m = 0; m < model.markers_mm.size() && count < kMostOffsets; ++m) {
    if (!model.IsRigid(m)) continue;
    const Vec3d place = pose * layout[m];
    const int32_t nearest = NearestFreePoint(points, place, radius_mm);
    if (nearest < 0) continue;
    const Vec3d offset = points[static_cast<size_t>(nearest)] - place;
    for (int k = 0; k < 3; ++k) offsets[static_cast<size_t>(k)][count] = offset[k];
    ++count;
  }
  if (count < 3) return pose;
  Vec3d median(0.0);
  for (int k = 0; k < 3; ++k) {
    auto& v = offsets[static_cast<size_t>(k)];
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(count / 2), v.begin() + static_cast<std::ptrdiff_t>(count));
    median[k] = v[count / 2];
  }
  Rigid3 moved = pose;
  moved.translation += median;
  return moved;
}

void ModelRecognizer::LearnLayout(size_t model_index, const std::vector<Vec3d>& layout) {
  const RigidModel& model = models_[model_index];
  // A layout within a quarter of the tolerance of the taught one poses the model as that does: the
  // full search need not try it too (it would double its cost).
  double farthest_mm = 0.0;
  for (size_t m = 0; m < model.markers_mm.size(); ++m)
    if (model.IsRigid(m)) farthest_mm = std::max(farthest_mm, glm::length(layout[m] - model.markers_mm[m]));
  has_learned_layout_[model_index] = farthest_mm > 0.25 * model.tolerance_mm;
  if (has_learned_layout_[model_index])
    learned_layout_[model_index].assign(layout.begin(), layout.end());  // within the capacity reserved
}

void ModelRecognizer::KeepFollowedLayout(size_t model_index, const std::vector<Vec3d>& layout) {
  const RigidModel& model = models_[model_index];
  const size_t n = model.markers_mm.size();
  std::vector<double>& d = followed_distances_[model_index];
  d.assign(n * n, 0.0);  // within the capacity reserved
  bool within_reach = true;
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j) {
      d[i * n + j] = glm::length(layout[i] - layout[j]);
      // The frame's neighbour lists reach as far as the farthest taught pair (and tolerance): a
      // layout that spread beyond it is not sought.
      if (model.IsRigid(i) && model.IsRigid(j))
        within_reach &= d[i * n + j] + kFollowedLayoutSlack * model.tolerance_mm <= max_model_reach_mm_;
    }
  // Only a layout whose distances left the taught ones by more than half the tolerance: nearer,
  // the search at the taught distances finds it.
  double farthest_mm = 0.0;
  const std::vector<double>& taught = model_distances_[model_index];
  for (size_t k = 0; k < n * n; ++k)
    if (model.IsRigid(k / n) && model.IsRigid(k % n)) farthest_mm = std::max(farthest_mm, std::abs(d[k] - taught[k]));
  const bool keep = within_reach && farthest_mm > 0.5 * model.tolerance_mm;
  has_followed_layout_[model_index] = keep;
  if (keep) followed_layout_[model_index].assign(layout.begin(), layout.end());
  tracks_[model_index].kept_followed_layout = keep;
}

double ModelRecognizer::LooseMiss(const RigidModel& model, std::span<const Vec3d> points, const Rigid3& world_from_model,
                                  std::span<const Vec3d> loose_layout) {
  // Right after Evaluate: the points its last pass took carry the current stamp.
  const std::span<const Vec3d> loose_places = loose_layout.empty() ? std::span<const Vec3d>(model.markers_mm) : loose_layout;
  double miss = 0.0;
  int loose = 0;
  for (size_t m = 0; m < model.markers_mm.size(); ++m) {
    if (model.IsRigid(m)) continue;
    ++loose;
    const double slack = model.marker_slack_mm[m];
    const Vec3d place = world_from_model * loose_places[m];
    double nearest = slack;
    grid_.Near(place, slack * kQueryPad + kQueryPadMm, &near_);
    for (const int32_t q : near_) {
      const auto p = static_cast<size_t>(q);
      if (used_[p] || taken_stamp_[p] == stamp_) continue;
      nearest = std::min(nearest, glm::length(points[p] - place));
    }
    miss += nearest / slack;
  }
  return loose > 0 ? miss / loose : 0.0;
}

bool ModelRecognizer::TwoMarkerPose(const RigidModel& model, std::span<const Vec3d> points,
                                    const std::vector<Vec3d>& layout, Hypothesis* h) {
  const size_t n = model.markers_mm.size();
  assignment_.assign(n, -1);
  // Each rigid marker's nearest free point within the tracking radius of its predicted place.
  for (size_t m = 0; m < n; ++m) {
    if (model.IsRigid(m))
      assignment_[m] = NearestFreePoint(points, h->world_from_model * layout[m], options_.track_radius_mm);
  }
  // The pair whose points are as far apart as the model's markers (within its tolerance), the
  // closest to the prediction if several are.
  int best_i = -1, best_j = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    if (assignment_[i] < 0) continue;
    for (size_t j = i + 1; j < n; ++j) {
      if (assignment_[j] < 0 || assignment_[j] == assignment_[i]) continue;
      const Vec3d& qi = points[static_cast<size_t>(assignment_[i])];
      const Vec3d& qj = points[static_cast<size_t>(assignment_[j])];
      const double model_length = glm::length(layout[i] - layout[j]);
      if (std::abs(glm::length(qi - qj) - model_length) > model.tolerance_mm) continue;
      const double cost = glm::length(qi - h->world_from_model * layout[i]) +
                          glm::length(qj - h->world_from_model * layout[j]);
      if (cost < best_cost) {
        best_cost = cost;
        best_i = static_cast<int>(i);
        best_j = static_cast<int>(j);
      }
    }
  }
  if (best_i < 0) return false;
  const auto i = static_cast<size_t>(best_i), j = static_cast<size_t>(best_j);
  const Vec3d qi = points[static_cast<size_t>(assignment_[i])], qj = points[static_cast<size_t>(assignment_[j])];
  const Vec3d pi = h->world_from_model * layout[i], pj = h->world_from_model * layout[j];
  // The smallest turn taking the predicted pair's direction onto the seen one, about the
  // predicted pair's midpoint, then the midpoints brought together.
  const Vec3d from = glm::normalize(pj - pi), to = glm::normalize(qj - qi);
  const Vec3d axis = glm::cross(from, to);
  const double sin_angle = glm::length(axis), cos_angle = glm::dot(from, to);
  const Mat3d turn =
      sin_angle > 1e-12 ? Rigid3::RotationFromAxisAngle(axis / sin_angle * std::atan2(sin_angle, cos_angle)) : Mat3d(1.0);
  const Vec3d predicted_mid = 0.5 * (pi + pj), seen_mid = 0.5 * (qi + qj);
  h->world_from_model.rotation = turn * h->world_from_model.rotation;
  h->world_from_model.translation = seen_mid + turn * (h->world_from_model.translation - predicted_mid);
  h->rms_mm = 0.5 * std::abs(glm::length(qi - qj) - glm::length(layout[i] - layout[j]));
  h->matched = 2;
  for (size_t m = 0; m < n; ++m)
    if (m != i && m != j) assignment_[m] = -1;
  return true;
}

int ModelRecognizer::AddDriftedMarkers(size_t model_index, std::span<const Vec3d> points,
                                       const std::vector<Vec3d>& layout, std::span<const Vec3d> loose_layout,
                                       const Rigid3& world_from_model, std::span<const int> layout_frames_ago) {
  const RigidModel& model = models_[model_index];
  if (!FollowsSkin(model)) return 0;  // a rigid body: its markers are where taught
  // Twice the allowance: a pose from the other markers alone puts a drifted marker up to about
  // twice as far off as the fit over all of them (which AnchorToTaughtLayout then checks).
  // A layout seen a frame or two ago holds the marker nearer: skin does not slide a tolerance a
  // frame (FollowLayout's own rule). Without this bound a crouched hockey player's chest, its
  // sternum hidden for one frame, took the pelvis' ASIS 37 mm from it for the sternum.
  int added = 0;
  for (size_t m = 0; m < model.markers_mm.size(); ++m) {
    if (!model.IsRigid(m) || assignment_[m] >= 0) continue;
    double radius = 2.0 * model.skin_drift_mm;
    if (m < layout_frames_ago.size() && layout_frames_ago[m] < kNeverSeen)
      radius = std::min(radius, model.tolerance_mm * (1.0 + static_cast<double>(layout_frames_ago[m])));
    const Vec3d predicted = world_from_model * layout[m];
    int32_t nearest = -1, second = -1;
    double nearest_mm = radius, second_mm = radius;
    grid_.Near(predicted, radius * kQueryPad + kQueryPadMm, &near_);
    for (const int32_t q : near_) {
      const auto p = static_cast<size_t>(q);
      if (used_[p] || std::find(assignment_.begin(), assignment_.end(), static_cast<int32_t>(p)) != assignment_.end())
        continue;
      // Where another model's track predicts one of its markers, the point is that marker (a
      // crouched actor's sternum marker hidden beside the pelvis' ASIS), not this one drifted.
      if (predicted_owner_[p] != kNoOwner && predicted_owner_[p] != static_cast<int32_t>(model_index)) continue;
      const double d = glm::length(points[p] - predicted);
      if (d >= second_mm) continue;
      // A point at one of the model's loose markers' places is that marker (T2 beside C7), not
      // the drifted one.
      bool at_loose_place = false;
      for (size_t k = 0; k < model.markers_mm.size() && !at_loose_place; ++k)
        at_loose_place = !model.IsRigid(k) && glm::length(points[p] - world_from_model * loose_layout[k]) < d;
      if (at_loose_place) continue;
      if (d < nearest_mm) {
        second = nearest;
        second_mm = nearest_mm;
        nearest = static_cast<int32_t>(p);
        nearest_mm = d;
      } else if (d < second_mm) {
        second = static_cast<int32_t>(p);
        second_mm = d;
      }
    }
    if (nearest >= 0 && second < 0) {  // two candidates: neither is taken
      assignment_[m] = nearest;
      ++added;
    }
  }
  return added;
}

bool ModelRecognizer::AnchorToTaughtLayout(const RigidModel& model, std::span<const Vec3d> points,
                                           std::span<const int32_t> assignment, Track* track, Hypothesis* h) {
  if (!FollowsSkin(model)) return false;  // a rigid body: the taught layout is the layout
  const size_t n = model.markers_mm.size();
  fit_source_.clear();
  fit_target_.clear();
  for (size_t m = 0; m < n; ++m) {
    if (!model.IsRigid(m) || assignment[m] < 0) continue;
    fit_source_.push_back(model.markers_mm[m]);
    fit_target_.push_back(points[static_cast<size_t>(assignment[m])]);
  }
  const auto fit = FitSourceToTarget();
  if (!fit) return false;
  const Rigid3 model_from_world = fit->target_from_source.Inverse();
  for (size_t k = 0; k < fit_source_.size(); ++k) {
    if (glm::length(model_from_world * fit_target_[k] - fit_source_[k]) > model.skin_drift_mm) return false;
  }
  h->world_from_model = fit->target_from_source;
  h->rms_mm = fit->rms_error_mm;
  track->seen_local = model.markers_mm;
  for (size_t m = 0; m < n; ++m) {
    if (model.IsRigid(m) && assignment[m] >= 0)
      track->seen_local[m] = model_from_world * points[static_cast<size_t>(assignment[m])];
  }
  track->has_seen_local = true;
  for (size_t m = 0; m < n; ++m) {
    if (model.IsRigid(m)) track->seen_local_frames_ago[m] = 0;
  }
  track->layout_followed = false;
  return true;
}

void ModelRecognizer::FollowLayout(const RigidModel& model, std::span<const Vec3d> points,
                                   std::span<const int32_t> assignment, const Rigid3& world_from_model, Track* track) {
  const Rigid3 model_from_world = world_from_model.Inverse();
  for (size_t m = 0; m < model.markers_mm.size(); ++m) {
    if (model.IsRigid(m) && assignment[m] >= 0) {
      track->seen_local[m] = model_from_world * points[static_cast<size_t>(assignment[m])];
      track->seen_local_frames_ago[m] = 0;
    }
  }
}

Rigid3 ModelRecognizer::PredictedPose(const Track& track) {
  // A pose from two markers leaves the turn about their axis to the prediction: a rate through
  // it would spin the model about that axis frame after frame (from one frame whose third
  // marker was a stray point, the hidden ASIS 20 mm further off each frame). It stays put.
  if (track.has_before && track.frames_since == 0 && track.two_marker_frames == 0) {  // seen in the previous frame
    const Rigid3 step = track.last * track.before.Inverse();  // world motion over one frame
    return step * track.last;
  }
  return track.last;
}

void ModelRecognizer::MarkPredictedOwners(std::span<const Vec3d> points) {
  predicted_owner_.assign(points.size(), kNoOwner);
  if (!options_.track) return;
  for (size_t model_index = 0; model_index < models_.size(); ++model_index) {
    const Track& track = tracks_[model_index];
    // A track seen in the last frame, or coasting for a few frames: a pelvis missed for a frame
    // with two markers hidden still owns its ASIS' place (a crouched hockey player's chest, its
    // sternum hidden, took that ASIS 33-37 mm from it for the sternum).
    if (!track.has_last || track.frames_since > options_.coast_frames) continue;
    const RigidModel& model = models_[model_index];
    Rigid3 predicted = PredictedPose(track);
    if (track.frames_since > 0 && track.has_before) {
      const Rigid3 step = track.last * track.before.Inverse();
      for (int f = 0; f <= track.frames_since; ++f) predicted = step * predicted;
    }
    const std::vector<Vec3d>& layout = track.has_seen_local ? track.seen_local : model.markers_mm;
    const double tol2 = model.tolerance_mm * model.tolerance_mm;
    for (size_t m = 0; m < model.markers_mm.size(); ++m) {
      if (!model.IsRigid(m)) continue;
      const Vec3d place = predicted * layout[m];
      grid_.Near(place, model.tolerance_mm * kQueryPad + kQueryPadMm, &near_);
      for (const int32_t q : near_) {
        const auto p = static_cast<size_t>(q);
        const Vec3d d = points[p] - place;
        if (glm::dot(d, d) > tol2) continue;
        const int32_t owner = predicted_owner_[p];
        predicted_owner_[p] = owner == kNoOwner || owner == static_cast<int32_t>(model_index) ? static_cast<int32_t>(model_index)
                                                                                              : kSeveralOwners;
      }
    }
  }
}

void ModelRecognizer::Recognize(std::span<const Vec3d> points, std::vector<ModelMatch>* matches) {
  matches->resize(models_.size());
  used_.assign(points.size(), false);
  taken_stamp_.resize(points.size());
  std::fill(taken_stamp_.begin(), taken_stamp_.end(), 0u);
  stamp_ = 0;
  grid_.Build(points, kGridCellMm);
  near_.reserve(points.size());  // a query's answer: at most every point (no allocation once warm)
  MarkPredictedOwners(points);
  // Each point's neighbours within the largest model's reach, with their distances: once per
  // frame and shared by every model, but only when a model needs the full search (tracked models
  // usually do not). A pair of points farther apart than that matches no pair of markers.
  const size_t np = points.size();
  bool have_distances = false;
  auto compute_distances = [&] {
    if (have_distances) return;
    const double reach = max_model_reach_mm_ * kQueryPad + kQueryPadMm;
    reach_grid_.Build(points, std::max(reach, 1.0));
    neighbour_start_.assign(np + 1, 0);
    neighbour_.clear();
    neighbour_mm_.clear();
    // At most every pair: reserved so that a frame of closer points does not allocate.
    neighbour_.reserve(np * np);
    run_.reserve(np);
    b_candidates_.reserve(np);
    c_candidates_.reserve(np);
    neighbour_mm_.reserve(np * np);
    for (size_t a = 0; a < np; ++a) {
      run_.clear();
      reach_grid_.ForEachNear(points[a], reach, [&](int32_t b, double) {
        run_.emplace_back(glm::length(points[a] - points[static_cast<size_t>(b)]), b);
      });
      std::sort(run_.begin(), run_.end());
      for (const auto& [mm, b] : run_) {
        neighbour_.push_back(b);
        neighbour_mm_.push_back(mm);
      }
      neighbour_start_[a + 1] = static_cast<uint32_t>(neighbour_.size());
    }
    have_distances = true;
  };
  // a's neighbours within tol of distance_mm (a little wider: the callers test exactly), as a
  // range of its distance-sorted list.
  auto neighbours_at = [&](size_t a, double distance_mm, double tol_mm) {
    const auto begin = neighbour_mm_.begin() + neighbour_start_[a], end = neighbour_mm_.begin() + neighbour_start_[a + 1];
    const double pad = 1e-9 * (distance_mm + tol_mm) + 1e-9;
    const auto lo = std::lower_bound(begin, end, distance_mm - tol_mm - pad);
    const auto hi = std::upper_bound(lo, end, distance_mm + tol_mm + pad);
    return std::pair<uint32_t, uint32_t>(static_cast<uint32_t>(lo - neighbour_mm_.begin()),
                                         static_cast<uint32_t>(hi - neighbour_mm_.begin()));
  };
  auto distance = [&](size_t a, size_t b) { return glm::length(points[a] - points[b]); };
  for (size_t model_index : search_order_) {
    const RigidModel& model = models_[model_index];
    // The distances the full search looks for: the taught layout's, then the followed one's.
    const std::vector<double>* search_distances = &model_distances_[model_index];
    const size_t n = model.markers_mm.size();
    const double tol = model.tolerance_mm;
    ModelMatch& match = (*matches)[model_index];
    // Reset field by field: the vectors keep their capacity (no allocation per frame).
    match.found = false;
    match.predicted = match.layout_followed = false;
    match.world_from_model = Rigid3{};
    match.position_mm = Vec3d(0.0);
    match.rms_mm = 0.0;
    match.num_matched = 0;
    match.point_of_marker.assign(n, -1);
    match.marker_in_world.clear();
    Hypothesis best;
    best_assignment_.clear();
    // Tracking: the pose predicted from the last two poses (constant velocity) is tried first.
    Track& track = tracks_[model_index];
    for (int& age : track.seen_local_frames_ago) {
      if (age < kNeverSeen) ++age;
    }
    const bool tracking = options_.track && track.has_last && track.frames_since < options_.max_track_gap_frames + 1;
    const Rigid3 predicted = tracking ? PredictedPose(track) : track.last;
    auto near_prediction = [&](const Rigid3& pose) {
      return RotationAngleDeg(glm::transpose(predicted.rotation) * pose.rotation) <= options_.track_max_rotation_deg &&
             glm::length(pose.translation - predicted.translation) <= options_.track_radius_mm;
    };
    // While the track is fresh, a pose far from the prediction needs more evidence than the bare
    // minimum: 3 markers that happen to match (two of the model's and a stray point) are not enough.
    const bool fresh = tracking && track.frames_since <= options_.coast_frames;
    const int reacquire_markers = std::min(static_cast<int>(model.NumRigid()), 4);
    const int num_rigid = static_cast<int>(model.NumRigid());
    const std::vector<Vec3d>& tracked_layout = track.has_seen_local ? track.seen_local : model.markers_mm;
    // A three-marker model's three points fit any pose they give, a stray one among them included:
    // a ghost in a hidden ASIS' place bent a pelvis by 11 mm rms (3 mm the frame before) and the
    // legs were lost for 15 frames. Against the shape its markers showed in the last frames (which
    // the skin changes by a few mm at most) such a fit shows: beyond a quarter of the tolerance, the three
    // points (assignment_) are not the tracked model's markers; two of them and the prediction pose
    // it. So are three points posing a model of four or more (the others hidden): no fourth shows
    // a stray one among them. They are held to the places the model's markers showed when last seen
    // (its followed layout), a quarter of the tolerance for every frame since: a ghost in a hidden
    // RPSI's place, beside the seen LASI and LPSI, posed a walking adult's pelvis at 5.4 mm rms
    // (2.3 mm the frame before) and put the right leg on the heel and a ghost.
    auto bent = [&](const Hypothesis& x) {
      if (x.matched != 3 || !tracking) return false;
      const bool three_marker_model = num_rigid == 3;
      // (Not a layout that follows clothing: it slides 6-7 mm a frame, hockey pants.)
      if (three_marker_model ? track.shape_frames_ago > options_.coast_frames
                             : !track.has_seen_local || track.layout_followed || track.frames_since > options_.coast_frames)
        return false;
      fit_source_.clear();
      fit_target_.clear();
      int age = 1;
      for (size_t m = 0; m < n; ++m) {
        if (!model.IsRigid(m) || assignment_[m] < 0) continue;
        fit_source_.push_back(three_marker_model ? track.shape_local[m] : track.seen_local[m]);
        fit_target_.push_back(points[static_cast<size_t>(assignment_[m])]);
        if (!three_marker_model) age = std::max(age, track.seen_local_frames_ago[m]);
      }
      if (!three_marker_model && age >= kNeverSeen) return false;
      const auto fit = FitSourceToTarget();
      // A quarter of the tolerance: a pelvis' three markers on bone change their shape by at most
      // 0.4 mm rms a frame and 2.1 mm over six (six children's walks); a ghost in a hidden ASIS'
      // place bent it by 4.5-5.1 mm and was taken at half the tolerance (6 mm).
      return !fit || fit->rms_error_mm > 0.25 * tol * static_cast<double>(three_marker_model ? 1 : age);
    };
    // The layout the model's markers showed k frames ago holds its points now within the skin's
    // change since then, a few mm a frame: fitted to it at more than half a tolerance per frame, a
    // point is another model's (a crouched hockey player's chest with C7, CLAV and STRN hidden,
    // turned 8 degrees about its two back markers to take the pelvis' ASIS 37 mm from the
    // sternum for it, at 9 mm rms; its true markers fit the layout at 1 mm).
    // (The age is that of the oldest place among the markers the pose matched.)
    auto strained = [&](const Hypothesis& x) {
      if (!track.has_seen_local) return false;
      int age = 0;
      for (size_t m = 0; m < n; ++m) {
        if (model.IsRigid(m) && assignment_[m] >= 0) age = std::max(age, track.seen_local_frames_ago[m]);
      }
      return age < kNeverSeen && x.rms_mm > 0.5 * tol * static_cast<double>(age);
    };
    // Identity from the last frame: a model seen there, in the layout it showed, predicts each of
    // its markers within a few mm. A pose from the full search that gives a marker the point where
    // the track puts another of the model's markers has slid along a row of them (a chest with
    // T10, CLAV and STRN hidden fitted C7 to T2's point and T10 to T12's, one vertebra down, at
    // 6 mm rms against the true pose's 16): not this model's markers.
    // The model's anchor (SetReach), found earlier in this frame: no pose beyond its reach.
    const Reach& reach = reach_[model_index];
    const ModelMatch* anchor = nullptr;
    if (reach.anchor >= 0 && search_rank_[static_cast<size_t>(reach.anchor)] < search_rank_[model_index] &&
        (*matches)[static_cast<size_t>(reach.anchor)].found)
      anchor = &(*matches)[static_cast<size_t>(reach.anchor)];
    // And its joint's parent (SetJointReach), in a model found earlier in this frame.
    const JointReach& joint_reach = joint_reach_[model_index];
    const ModelMatch* joint_anchor = nullptr;
    if (joint_reach.anchor >= 0 && search_rank_[static_cast<size_t>(joint_reach.anchor)] < search_rank_[model_index] &&
        (*matches)[static_cast<size_t>(joint_reach.anchor)].found)
      joint_anchor = &(*matches)[static_cast<size_t>(joint_reach.anchor)];
    const Vec3d parent_joint =
        joint_anchor != nullptr ? joint_anchor->world_from_model * joint_reach.point_in_anchor_mm : Vec3d(0.0);
    auto beyond_reach = [&](const Hypothesis& x) {
      if (joint_anchor != nullptr &&
          std::abs(glm::length(x.world_from_model * joint_reach.point_in_model_mm - parent_joint) - joint_reach.distance_mm) >
              joint_reach.tolerance_mm)
        return true;
      return anchor != nullptr &&
             (glm::length(x.world_from_model.translation - anchor->world_from_model.translation) > reach.reach_mm ||
              (reach.max_turn_deg < 180.0 &&
               RotationAngleDeg(glm::transpose(anchor->world_from_model.rotation) * x.world_from_model.rotation) >
                   reach.max_turn_deg));
    };
    // A skin model never seen whole (a rigid marker worn elsewhere than in the static, never
    // matched) has no seen layout, and the taught one may be 40 mm off its markers (a child's
    // chest): the points its markers had in the last frame, carried by the predicted step, tell
    // the identities then. Without it the chest with STRN hidden, then seen again, slid down the
    // spine where its RBAK, 18 mm nearer T10 than in the static, fitted better.
    const bool identity_known = tracking && track.frames_since == 0 && (track.has_seen_local || FollowsSkin(model));
    const Rigid3 last_to_predicted = identity_known && !track.has_seen_local ? predicted * track.last.Inverse() : Rigid3{};
    auto contradicts_last_points = [&] {
      for (size_t m = 0; m < n; ++m) {
        if (!model.IsRigid(m) || assignment_[m] < 0 || !track.had_point[m]) continue;
        const Vec3d& q = points[static_cast<size_t>(assignment_[m])];
        const Vec3d own = q - last_to_predicted * track.last_point_mm[m];
        const double own2 = glm::dot(own, own);
        for (size_t k = 0; k < n; ++k) {
          if (k == m || !track.had_point[k]) continue;
          const Vec3d other = q - last_to_predicted * track.last_point_mm[k];
          if (glm::dot(other, other) < own2) return true;
        }
      }
      return false;
    };
    bool slid = false;  // the full search found a pose that slid (contradicts_track)
    auto contradicts_track = [&] {
      if (!identity_known) return false;
      if (!track.has_seen_local) return contradicts_last_points();
      for (size_t m = 0; m < n; ++m) {
        if (!model.IsRigid(m) || assignment_[m] < 0) continue;
        const Vec3d& q = points[static_cast<size_t>(assignment_[m])];
        const Vec3d own = q - predicted * tracked_layout[m];
        const double own2 = glm::dot(own, own);
        for (size_t k = 0; k < n; ++k) {
          if (k == m) continue;
          const Vec3d other = q - predicted * (model.IsRigid(k) ? tracked_layout[k] : track.loose_local[k]);
          if (glm::dot(other, other) < own2) return true;
        }
      }
      return false;
    };
    if (tracking) {
      // After a frame the model coasted through (no identities from it), the prediction is recentred
      // on the points first (RecentredOnNearestPoints).
      const bool after_coasting = track.frames_since >= 1;
      Hypothesis h{after_coasting ? RecentredOnNearestPoints(model, points, predicted, tracked_layout, options_.track_radius_mm)
                                  : predicted,
                   0.0, 0, true};
      // A wrong point near a hidden marker can drag the refit pose: it must stay near the prediction,
      // and three points must keep the seen layout's shape (two of them and the prediction pose it below).
      if (Evaluate(model, points, &h, options_.track_radius_mm, 3, &tracked_layout, track.loose_local) &&
          near_prediction(h.world_from_model) && !bent(h) && !beyond_reach(h) && !strained(h)) {
        h.loose_miss = LooseMiss(model, points, h.world_from_model, track.loose_local);  // where the track saw them
        best = h;
        best_assignment_ = assignment_;
        // Every marker: the pose from the taught layout. A marker the skin has carried beyond
        // the tolerance of where the layout puts it (a child's chest bending) still belongs to
        // the model when its point is the only one near and the taught fit holds it.
        Hypothesis full = h;
        if (full.matched < num_rigid)
          full.matched += AddDriftedMarkers(model_index, points, tracked_layout, track.loose_local, full.world_from_model,
                                            track.has_seen_local ? std::span<const int>(track.seen_local_frames_ago)
                                                                 : std::span<const int>());
        // Markers on clothing that slides (hockey pants: an ASIS 130 mm closer to its PSIS after
        // a turn, over 150 frames) leave the skin's drift from the taught layout far behind. A
        // track seen in the last frame whose every marker lies within the tolerance of where it
        // was follows them: the layout moves with them, one frame at a time. So does a layout
        // after a gap of a few frames (the pelvis with two or three of its markers hidden): the
        // whole layout found again where the prediction puts it, whether or not it had left the
        // skin's drift before the gap (the pants slid on while the pelvis was missed). A marker
        // that slid beyond the tolerance while hidden is followed when it is the only point
        // within the drift allowance of its place (AddDriftedMarkers above).
        const bool follow_clothing =
            full.matched == num_rigid && FollowsSkin(model) && track.has_seen_local &&
            track.frames_since <= options_.coast_frames;
        if (full.matched == num_rigid && AnchorToTaughtLayout(model, points, assignment_, &track, &full)) {
          best = full;
          best_assignment_ = assignment_;
          LearnLayout(model_index, track.seen_local);
          has_followed_layout_[model_index] = 0;  // back within the taught layout's drift
        } else if (follow_clothing) {
          FollowLayout(model, points, assignment_, h.world_from_model, &track);  // the pose stays h's
          KeepFollowedLayout(model_index, track.seen_local);
          best = full;
          best_assignment_ = assignment_;
          track.layout_followed = true;
        } else if (h.matched == num_rigid && FollowsSkin(model)) {
          best = Hypothesis{};  // beyond the drift the taught layout allows: not this model's points
          best_assignment_.clear();
        } else if (FollowsSkin(model) && track.has_seen_local && h.matched >= 3 && h.matched < num_rigid &&
                   track.frames_since <= options_.coast_frames) {
          // A marker hidden: the markers seen, which pose the model, move their places on; the
          // hidden one keeps its place and its age. Otherwise the layout would stand still while one
          // marker after another hides (the wrist shot at 80 Hz: one pelvis marker hidden in each
          // of four frames while RASI slid 6-7 mm a frame on the pants, 25 mm off its place when
          // all four were seen again: never taken again).
          FollowLayout(model, points, best_assignment_, h.world_from_model, &track);
        }
      }
    }
    // A three-marker model with one marker hidden (a pelvis of LASI, RASI, SACR): its two other
    // markers where the prediction puts them say the model is there, posed by those two and the
    // prediction's turn about their axis, for a few frames. Without this the full search takes
    // the first stray triangle that fits (a model of 4 or more has the reacquire rule below). So
    // is a model whose layout is followed (clothing that slides) with two markers seen: the full
    // search, on the taught layout, would not find it again.
    bool two_marker_track = false;
    auto pose_from_two_markers = [&] {
      if (track.two_marker_frames >= options_.max_track_gap_frames) return;
      Hypothesis h{predicted, 0.0, 0, true};
      if (TwoMarkerPose(model, points, tracked_layout, &h) && near_prediction(h.world_from_model)) {
        best = h;
        best_assignment_ = assignment_;
        two_marker_track = true;
      }
    };
    if (tracking && best.matched < 3 && (model.NumRigid() == 3 || track.layout_followed)) pose_from_two_markers();
    // Every marker matched: no hypothesis can beat it on count, stop searching. A tracked pose
    // whose unmatched markers have no point anywhere near their predicted places explains the
    // frame as well (those markers are hidden): no search either.
    bool explained = false;
    if (best.tracked && best.matched >= 2 && best.matched >= num_rigid - 2) {
      explained = true;
      const double near2 = 9.0 * tol * tol;  // 3 x tolerance
      for (size_t m = 0; m < n && explained; ++m) {
        if (!model.IsRigid(m) || best_assignment_[m] >= 0) continue;
        const Vec3d predicted_marker = best.world_from_model * tracked_layout[m];
        grid_.Near(predicted_marker, 3.0 * tol * kQueryPad + kQueryPadMm, &near_);
        for (size_t q = 0; q < near_.size() && explained; ++q) {
          const auto p = static_cast<size_t>(near_[q]);
          const Vec3d d = points[p] - predicted_marker;
          if (!used_[p] && glm::dot(d, d) <= near2) explained = false;
        }
      }
    }
    // A full match of a three-marker model is any triangle of the right shape, and stray ones
    // abound (an elbow, a wrist and a hip): every candidate is weighed, not the first taken.
    // A tracked pose that matches every rigid marker but leaves half its loose markers without a
    // point near their places may be the model turned about (a chest found front to back with C7
    // hidden, RSHO's point taken for C7, and tracked so, C7's point then taken for RSHO): the full
    // search runs, and a pose of as many markers that explains the frame clearly better (cost
    // below) replaces it. Its identities are not trusted (contradicts_track): they are the
    // doubtful pose's. (With rigid markers hidden, a loose one hidden too is no doubt: the turned
    // pose then matches more markers than the true one.)
    const bool doubtful_track = best.tracked && best.matched == num_rigid && model.NumRigid() < n &&
                                best.loose_miss >= kDoubtfulLooseMiss;
    auto complete = [&] {
      return !(doubtful_track && best.tracked) &&
             (explained || (best.matched == num_rigid && (best.tracked || num_rigid > 3)));
    };
    // Among hypotheses matching as many markers: the lower residual, and for a model with
    // plausible orientations (a torso) the more upright one, each against its limit.
    const double max_tilt_rad = model.max_tilt_deg * std::numbers::pi / 180.0;
    auto cost = [&](const Hypothesis& x) {
      double c = x.rms_mm / tol + x.loose_miss;
      if (model.max_tilt_deg < 180.0) {
        c += std::acos(std::clamp(glm::dot(x.world_from_model.rotation[1], up_), -1.0, 1.0)) / max_tilt_rad;
      }
      return c;
    };
    if (complete()) {
      ++tracked_hits_;
    } else {
      compute_distances();
    }
    // The distance tolerance of the full search (wider at the followed distances, see below).
    double search_tol = tol;
    // A triple (i, j, k) -> (a, b, c) is supported when some fourth marker finds a point at its
    // three distances: most true triples are, most chance matches are not. Supported triples are
    // tried first (pass 0), the rest only when no hypothesis matched every marker (pass 1).
    auto supported = [&](size_t i, size_t j, size_t k, size_t a, size_t b, size_t c) {
      for (size_t l = 0; l < n; ++l) {
        if (l == i || l == j || l == k || !model.IsRigid(l)) continue;
        const std::vector<double>& distances = *search_distances;
        const double dil = distances[i * n + l], djl = distances[j * n + l], dkl = distances[k * n + l];
        const auto [first, last] = neighbours_at(a, dil, search_tol);
        for (uint32_t e = first; e < last; ++e) {
          const auto d = static_cast<size_t>(neighbour_[e]);
          if (d == a || d == b || d == c || used_[d]) continue;
          if (std::abs(neighbour_mm_[e] - dil) <= search_tol && std::abs(distance(b, d) - djl) <= search_tol &&
              std::abs(distance(c, d) - dkl) <= search_tol)
            return true;
        }
      }
      return false;
    };
    const int passes = num_rigid >= 4 ? 2 : 1;
    // Nothing found at the taught distances (nor tracked): those of the layout the model last
    // followed (clothing that slid beyond the tolerance), where its poses must match every rigid marker.
    const int sources = has_followed_layout_[model_index] && num_rigid >= 4 ? 2 : 1;
    for (int source = 0; source < sources && !complete() && (source == 0 || best.matched < 3); ++source) {
      const bool followed_source = source == 1;
      search_distances = followed_source ? &followed_distances_[model_index] : &model_distances_[model_index];
      search_tol = followed_source ? kFollowedLayoutSlack * tol : tol;
      const std::vector<double>& distances = *search_distances;
      // Every rigid marker is needed there, so a triple no fourth marker supports is none.
      for (int pass = 0; pass < (followed_source ? 1 : passes) && !complete(); ++pass) {
        for (size_t i = 0; i < n && !complete(); ++i) {
          if (!model.IsRigid(i)) continue;
          for (size_t j = i + 1; j < n && !complete(); ++j) {
            if (!model.IsRigid(j)) continue;
            const double dij = distances[i * n + j];
            for (size_t a = 0; a < np && !complete(); ++a) {
              if (used_[a]) continue;
              // b and c match a marker's distance from a: among a's neighbours at that distance,
              // in index order (as a scan of every point).
              auto at_distance = [&](double distance_mm, std::vector<int32_t>* out) {
                out->clear();
                const auto [first, last] = neighbours_at(a, distance_mm, search_tol);
                for (uint32_t e = first; e < last; ++e)
                  if (std::abs(neighbour_mm_[e] - distance_mm) <= search_tol) out->push_back(neighbour_[e]);
                std::sort(out->begin(), out->end());
              };
              at_distance(dij, &b_candidates_);
              for (size_t eb = 0; eb < b_candidates_.size() && !complete(); ++eb) {
                const auto b = static_cast<size_t>(b_candidates_[eb]);
                if (b == a || used_[b]) continue;
                for (size_t k = 0; k < n && !complete(); ++k) {
                  if (k == i || k == j || !model.IsRigid(k)) continue;
                  const double dik = distances[i * n + k], djk = distances[j * n + k];
                  at_distance(dik, &c_candidates_);
                  for (size_t ec = 0; ec < c_candidates_.size() && !complete(); ++ec) {
                    const auto c = static_cast<size_t>(c_candidates_[ec]);
                    if (c == a || c == b || used_[c]) continue;
                    if (std::abs(distance(b, c) - djk) > search_tol) continue;
                    if (passes == 2 && supported(i, j, k, a, b, c) != (pass == 0)) continue;
                    // In the taught layout, and in the one the subject showed last (learned_layout_);
                    // at the followed distances, in the followed layout.
                    const int layouts = followed_source ? 1 : (has_learned_layout_[model_index] ? 2 : 1);
                    for (int choice = 0; choice < layouts; ++choice) {
                      const std::vector<Vec3d>& layout = followed_source ? followed_layout_[model_index]
                                                         : choice == 0   ? model.markers_mm
                                                                         : learned_layout_[model_index];
                      // The first pose from the triad of the three pairs (cheaper than a fit; Evaluate
                      // refits over every matched marker anyway).
                      const auto pose = TriadPose(layout[i], layout[j], layout[k], points[a], points[b],
                                                  points[c]);
                      if (!pose) continue;
                      Hypothesis h{*pose, 0.0, 3, false};
                      h.in_followed_layout = followed_source;
                      // A tracked best wins ties: only more markers can beat it (Evaluate gives up sooner).
                      if (!Evaluate(model, points, &h, search_tol,
                                    std::max(followed_source ? num_rigid : 3,
                                             best.matched + (best.tracked && !doubtful_track ? 1 : 0)),
                                    &layout))
                        continue;
                      // A three-marker model has no fourth marker to confirm a far pose: it coasts. Unless
                      // its joint's parent, found in this frame, confirms it (beyond_reach below): a
                      // runner's shank plate, its track 45-165 mm behind the accelerating shank after a
                      // frame or two with a marker hidden, coasted on with all three seen, its ankle
                      // 12-175 mm off.
                      if (fresh && (h.matched < reacquire_markers || num_rigid < 4) &&
                          !near_prediction(h.world_from_model) && joint_anchor == nullptr)
                        continue;
                      // Two of the model's markers are where it was: a few points elsewhere are not it.
                      if (two_marker_track && h.matched < 4 && !near_prediction(h.world_from_model)) continue;
                      if (bent(h) || beyond_reach(h)) continue;
                      if (!doubtful_track && contradicts_track()) {
                        slid = true;
                        continue;
                      }
                      h.loose_miss = LooseMiss(model, points, h.world_from_model);
                      // Three rigid markers of four or more, posed afresh (no track near), with no
                      // point near any of the model's loose markers: three points at the right
                      // distances are all it has, and among a full body's markers such triples
                      // happen by chance (a take's first frame, a chest with C7, STRN and RBAK
                      // hidden posed on the cap's two markers and the clavicle: the head then had
                      // no markers, the pelvis was sought within the wrong chest's reach, and the
                      // history of that skeleton refused the true joints for six frames).
                      if (h.matched == 3 && num_rigid >= 4 && static_cast<int>(n) > num_rigid &&
                          h.loose_miss >= 1.0 && !(tracking && near_prediction(h.world_from_model)))
                        continue;
                      if (h.matched > best.matched ||
                          (h.matched == best.matched && !best.tracked && cost(h) < cost(best)) ||
                          (h.matched == best.matched && best.tracked && doubtful_track &&
                           h.loose_miss < best.loose_miss && cost(h) + kClearlyBetterCost < cost(best))) {
                        best = h;
                        best_assignment_ = assignment_;
                      }
                    }
                  }
                }
              }
            }
          }
        }
      }
    }
    // The full search found only poses that slid along the markers of a model seen in the last
    // frame: two of its markers where the prediction puts them pose it, as for the models above.
    // Coasting on the prediction alone put a child's chest, and with it the shoulders, 15-40 mm
    // off within a frame. (Not whenever nothing was found: in a hockey stance, the sternum beside
    // the ASIS, two points near their predicted places are as often the other model's.)
    if (best.matched < 3 && slid && !two_marker_track) pose_from_two_markers();
    ++track.frames_since;
    if (track.shape_frames_ago < kNeverSeen) ++track.shape_frames_ago;
    if (best.matched < 2 || (best.matched == 2 && !two_marker_track)) {
      // Not seen: coast on the prediction for a few frames, then forget the track.
      if (options_.track && track.has_last && track.frames_since <= options_.coast_frames) {
        Rigid3 coasted = track.last;
        if (track.has_before) {
          const Rigid3 step = track.last * track.before.Inverse();
          for (int f = 0; f < track.frames_since; ++f) coasted = step * coasted;
        }
        Publish(model, points, coasted, false, &track, &match);
      }
      std::fill(track.had_point.begin(), track.had_point.end(), 0);
      if (track.frames_since > options_.max_track_gap_frames) ResetTrack(model_index);
      continue;
    }
    if (!best.tracked && best.in_followed_layout) {
      // Found afresh in the layout the clothing last slid to: the track follows it on from there.
      track.seen_local.assign(followed_layout_[model_index].begin(), followed_layout_[model_index].end());
      std::fill(track.seen_local_frames_ago.begin(), track.seen_local_frames_ago.end(), 0);
      track.has_seen_local = track.layout_followed = true;
      assignment_ = best_assignment_;
      FollowLayout(model, points, assignment_, best.world_from_model, &track);
      KeepFollowedLayout(model_index, track.seen_local);
    } else if (!best.tracked) {
      // Found afresh: the layout starts from what this frame shows, markers the skin has carried
      // beyond the tolerance included (the next frames' tracking then finds them where they are).
      track.has_seen_local = track.layout_followed = false;
      assignment_ = best_assignment_;
      Hypothesis full = best;
      full.matched += AddDriftedMarkers(model_index, points, model.markers_mm, track.loose_local, best.world_from_model);
      if (full.matched == num_rigid && AnchorToTaughtLayout(model, points, assignment_, &track, &full)) {
        best = full;
        best_assignment_ = assignment_;
        LearnLayout(model_index, track.seen_local);
      }
    }
    // The pose one frame ago, for the constant-velocity prediction: the last one, or after frames
    // it coasted through, the pose that far back on the way from the last seen one to this one
    // (a child's pelvis seen again for one frame, then hidden again, stood still: its hips 13 mm
    // off, and the knee measured against them then drifted 26 mm once the pelvis was seen).
    // A doubtful track replaced: the turn from its pose to this one is no step of the model's
    // motion, and the constant-velocity prediction from the two would turn the model about again.
    const int frames_since_seen = track.frames_since;  // 1: seen in the last frame
    track.has_before = track.has_last && frames_since_seen <= options_.coast_frames + 1 &&
                       !(doubtful_track && !best.tracked && !near_prediction(best.world_from_model));
    track.before = track.has_before && frames_since_seen > 1
                       ? InterpolatePose(track.last, best.world_from_model, 1.0 - 1.0 / frames_since_seen)
                       : track.last;
    track.last = best.world_from_model;
    track.has_last = true;
    track.frames_since = 0;
    track.two_marker_frames = best.matched < 3 ? track.two_marker_frames + 1 : 0;
    match.rms_mm = best.rms_mm;
    match.point_of_marker = best_assignment_;
    for (int32_t p : best_assignment_)
      if (p >= 0) used_[static_cast<size_t>(p)] = true;
    Publish(model, points, best.world_from_model, true, &track, &match);
    match.num_matched += best.matched;
    if (num_rigid == 3 && best.matched == 3) {  // the shape its three markers show now (bent() above)
      const Rigid3 model_from_world = best.world_from_model.Inverse();
      for (size_t m = 0; m < n; ++m)
        if (model.IsRigid(m)) track.shape_local[m] = model_from_world * points[static_cast<size_t>(best_assignment_[m])];
      track.shape_frames_ago = 0;
    }
    match.layout_followed = track.layout_followed;
  }
}

void ModelRecognizer::Publish(const RigidModel& model, std::span<const Vec3d> points, const Rigid3& world_from_model,
                              bool found, Track* track, ModelMatch* match) {
  const size_t n = model.markers_mm.size();
  std::vector<Vec3d>& loose_local = track->loose_local;
  match->found = found;
  match->predicted = !found;
  match->world_from_model = world_from_model;
  match->num_matched = 0;
  if (!found) match->point_of_marker.assign(n, -1);
  // How the model's points moved since the last frame: the mean step of its rigid markers matched
  // in both. A deformed model's frame shifts with the markers it is fitted to (a child's chest
  // fitted to three of its markers, then to all five: 15 mm), its points do not.
  Vec3d step(0.0);
  int stepped = 0;
  for (size_t m = 0; m < n && found; ++m) {
    const int32_t p = match->point_of_marker[m];
    if (!model.IsRigid(m) || p < 0 || !track->had_point[m]) continue;
    step += points[static_cast<size_t>(p)] - track->last_point_mm[m];
    ++stepped;
  }
  if (stepped > 0) step /= static_cast<double>(stepped);
  // Loose markers: the nearest free point to where the marker was last seen, within its slack of
  // the taught position (so it cannot wander off) and, once seen, within the model's tolerance per
  // frame since of where it was (a ghost 50 mm from a hidden shoulder marker is not it, and would
  // leave the marker's last place there for the frames after): where it was on the model, or, seen
  // in the last frame, where its point moved with the model's points.
  for (size_t m = 0; m < n; ++m) {
    if (model.IsRigid(m)) continue;
    int& unseen = track->loose_unseen_frames[m];
    if (unseen < kNeverSeen) ++unseen;
    if (!found) continue;
    const Vec3d last_seen = world_from_model * loose_local[m];
    const bool moved_known = stepped > 0 && track->had_point[m];
    const Vec3d moved_point = track->last_point_mm[m] + step;
    const Vec3d taught = world_from_model * model.markers_mm[m];
    const double slack = model.marker_slack_mm[m];
    const double gate = unseen < kNeverSeen ? model.tolerance_mm * unseen : slack;
    double nearest = gate;
    grid_.Near(taught, slack * kQueryPad + kQueryPadMm, &near_);
    for (const int32_t q : near_) {
      const auto p = static_cast<size_t>(q);
      if (used_[p] || glm::length(points[p] - taught) > slack) continue;
      double d = glm::length(points[p] - last_seen);
      if (moved_known) d = std::min(d, glm::length(points[p] - moved_point));
      if (d <= nearest) {
        nearest = d;
        match->point_of_marker[m] = static_cast<int32_t>(p);
      }
    }
    if (match->point_of_marker[m] >= 0) {
      const Vec3d& seen = points[static_cast<size_t>(match->point_of_marker[m])];
      used_[static_cast<size_t>(match->point_of_marker[m])] = true;
      loose_local[m] = world_from_model.Inverse() * seen;
      unseen = 0;
      ++match->num_matched;
    }
  }
  for (size_t m = 0; m < n; ++m) {
    const int32_t p = match->point_of_marker[m];
    track->had_point[m] = p >= 0;
    if (p >= 0) track->last_point_mm[m] = points[static_cast<size_t>(p)];
  }
  match->marker_in_world.clear();
  Vec3d centroid(0.0);
  for (size_t m = 0; m < n; ++m) {
    // A loose marker that found its point is where that point is.
    const int32_t p = match->point_of_marker[m];
    const Vec3d theoretical = world_from_model * model.markers_mm[m];
    // A loose marker: where it is, or (hidden) where it was last seen on the model.
    const Vec3d loose = p >= 0 ? points[static_cast<size_t>(p)] : world_from_model * loose_local[m];
    match->marker_in_world.push_back(model.IsRigid(m) ? theoretical : loose);
    centroid += theoretical;  // the pose's, loose markers included
  }
  match->position_mm = model.position_marker >= 0
                           ? world_from_model * model.markers_mm[static_cast<size_t>(model.position_marker)]
                           : centroid / static_cast<double>(n);
}

}  // namespace irmocap
