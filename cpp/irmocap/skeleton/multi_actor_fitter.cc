#include "irmocap/skeleton/multi_actor_fitter.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "irmocap/track/model_teaching.h"

namespace irmocap {

MultiActorFitter::MultiActorFitter(std::vector<ActorSpec> actors, ModelRecognizerOptions recognizer) {
  if (actors.empty()) throw std::invalid_argument("MultiActorFitter: no actor; give at least one");
  for (size_t a = 0; a < actors.size(); ++a) {
    if (actors[a].name.empty()) throw std::invalid_argument("MultiActorFitter: actor " + std::to_string(a) + " has no name; name every actor");
    for (size_t b = 0; b < a; ++b)
      if (actors[b].name == actors[a].name)
        throw std::invalid_argument("MultiActorFitter: two actors are called '" + actors[a].name + "'; give each its own name");
  }
  // Across actors: a model that fits another actor's model could be taken for it.
  for (size_t a = 0; a < actors.size(); ++a) {
    std::vector<RigidModel> others;
    for (size_t b = 0; b < actors.size(); ++b)
      if (b != a) others.insert(others.end(), actors[b].models.begin(), actors[b].models.end());
    for (const RigidModel& model : actors[a].models) {
      const std::vector<std::string> alone = CheckDistinct(model);  // its own symmetry: not an actor's concern here
      for (const std::string& problem : CheckDistinct(model, others))
        if (std::find(alone.begin(), alone.end(), problem) == alone.end())
          problems_.push_back("actor '" + actors[a].name + "', model '" + model.name + "': " + problem);
    }
  }
  names_.reserve(actors.size());
  fitters_.reserve(actors.size());
  for (ActorSpec& actor : actors) {
    try {
      fitters_.emplace_back(std::move(actor.models), std::move(actor.config), recognizer);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("actor '" + actor.name + "': " + e.what());
    }
    names_.push_back(std::move(actor.name));
  }
  fits_.resize(fitters_.size());
  matches_.resize(fitters_.size());
  rank_.resize(fitters_.size());
  offered_counts_.resize(fitters_.size());
  reaches_.reserve(4 * fitters_.size());  // at most one per limb
  order_.resize(fitters_.size());
  for (size_t a = 0; a < order_.size(); ++a) order_[a] = a;
}

int MultiActorFitter::ActorIndex(const std::string& name) const {
  for (size_t a = 0; a < names_.size(); ++a)
    if (names_[a] == name) return static_cast<int>(a);
  return -1;
}

void MultiActorFitter::Reset() {
  for (SkeletonFitter& fitter : fitters_) fitter.Reset();
  last_taken_.clear();
  last_taken_owner_.clear();
  history_.clear();
  for (size_t a = 0; a < fits_.size(); ++a) {
    fits_[a] = SkeletonFit{};
    matches_[a].clear();
  }
}

void MultiActorFitter::ChooseOrder() {
  for (size_t a = 0; a < fitters_.size(); ++a) {
    int rank = -1;  // not fitted last frame: after every actor that was
    if (fits_[a].status == FitStatus::kFitted) {
      rank = 0;
      for (const ModelMatch& match : matches_[a])
        if (match.found)
          for (const int32_t point : match.point_of_marker) rank += point >= 0;
    }
    rank_[a] = rank;
    order_[a] = a;
  }
  // Insertion sort (a handful of actors; stable, no allocation).
  for (size_t i = 1; i < order_.size(); ++i) {
    const size_t actor = order_[i];
    size_t j = i;
    for (; j > 0 && rank_[order_[j - 1]] < rank_[actor]; --j) order_[j] = order_[j - 1];
    order_[j] = actor;
  }
}

void MultiActorFitter::Take(size_t actor, int32_t point) {
  if (point >= 0) owner_[static_cast<size_t>(point)] = static_cast<int32_t>(actor);
}

void MultiActorFitter::PredictBodies(bool consecutive) {
  const size_t actors = fitters_.size();
  whole_cloud_.assign(actors, 1);
  reaches_.clear();
  if (!consecutive) return;
  constexpr Joint kShoulders[2] = {Joint::kLShoulder, Joint::kRShoulder}, kHips[2] = {Joint::kLHip, Joint::kRHip};
  constexpr Joint kArms[2][2] = {{Joint::kLElbow, Joint::kLWrist}, {Joint::kRElbow, Joint::kRWrist}};
  constexpr Joint kLegs[2][3] = {{Joint::kLKnee, Joint::kLAnkle, Joint::kLMetatarsal},
                                 {Joint::kRKnee, Joint::kRAnkle, Joint::kRMetatarsal}};
  for (size_t a = 0; a < actors; ++a) {
    const SkeletonFit& fit = fits_[a];
    if (fit.status != FitStatus::kFitted) continue;
    bool posed = true;
    for (const ModelMatch& match : matches_[a]) posed &= match.HasPose();
    if (!posed) continue;  // a model's markers could be anywhere near the body: every point
    whole_cloud_[a] = 0;
    auto followed = [&](Joint j) {
      const auto index = static_cast<size_t>(j);
      return fit.point_of_joint[index] >= 0 || fit.predicted[index];
    };
    const MocapConfig& config = fitters_[a].config();
    for (size_t side = 0; side < 2; ++side) {
      const LimbDistances& d = side == 0 ? config.left : config.right;
      // A limb's reach: its segments, a quarter longer (skin markers, learned leg ranges), 200 mm
      // for a hip joint centre off the hip marker, and a frame's motion.
      auto add_reach = [&](Joint from, double segments_mm) {
        const auto centre = fit.skeleton.Get(from);
        if (!centre) {
          whole_cloud_[a] = 1;
          return;
        }
        const double r = 1.25 * segments_mm + 200.0 + kNearBodyMm;
        reaches_.push_back(Reach{*centre, r * r, a});
      };
      if (!followed(kArms[side][0]) || !followed(kArms[side][1]))
        add_reach(kShoulders[side], d.shoulder_elbow_mm + d.elbow_wrist_mm + d.wrist_band_mm);
      if (!followed(kLegs[side][0]) || !followed(kLegs[side][1]) || !followed(kLegs[side][2]))
        add_reach(kHips[side], d.hip_knee_mm + d.knee_ankle_mm + d.ankle_foot_mm);
    }
  }
}

namespace {
// The bucket of the cell of side `cell_mm` at integer coordinates (x, y, z), among `buckets` (a
// power of two).
size_t CellBucket(int64_t x, int64_t y, int64_t z, size_t buckets) {
  const uint64_t h = static_cast<uint64_t>(x) * 73856093ULL ^ static_cast<uint64_t>(y) * 19349663ULL ^
                     static_cast<uint64_t>(z) * 83492791ULL;
  return static_cast<size_t>((h ^ (h >> 29)) & (buckets - 1));
}
std::array<int64_t, 3> CellOf(const Vec3d& p, double cell_mm) {
  return {CloudGrid::FloorToInt(p.x / cell_mm), CloudGrid::FloorToInt(p.y / cell_mm), CloudGrid::FloorToInt(p.z / cell_mm)};
}
}  // namespace

void MultiActorFitter::Reserve(std::span<const Vec3d> points) {
  const size_t actors = fitters_.size();
  reserved_.assign(points.size(), -1);
  near_body_.assign(points.size() * actors, 0);
  if (last_taken_.empty()) return;
  // Near each body: the cells around its last markers, and the reaches of its lost limbs.
  body_cells_.assign(kBodyCells * actors, 0);
  for (size_t t = 0; t < last_taken_.size(); ++t) {
    const auto c = CellOf(last_taken_[t], kNearBodyMm);
    const auto actor = static_cast<size_t>(last_taken_owner_[t]);
    for (int64_t dx = -1; dx <= 1; ++dx)
      for (int64_t dy = -1; dy <= 1; ++dy)
        for (int64_t dz = -1; dz <= 1; ++dz)
          body_cells_[CellBucket(c[0] + dx, c[1] + dy, c[2] + dz, kBodyCells) * actors + actor] = 1;
  }
  for (size_t i = 0; i < points.size(); ++i) {
    const auto c = CellOf(points[i], kNearBodyMm);
    const uint8_t* cell = &body_cells_[CellBucket(c[0], c[1], c[2], kBodyCells) * actors];
    std::copy(cell, cell + actors, &near_body_[i * actors]);
  }
  for (const Reach& reach : reaches_)
    for (size_t i = 0; i < points.size(); ++i) {
      const Vec3d d = points[i] - reach.centre_mm;
      if (glm::dot(d, d) <= reach.radius2_mm2) near_body_[i * actors + reach.actor] = 1;
    }
  // The nearest last-frame marker within kReserveRadiusMm (ties: the first, as a scan in order),
  // where it can matter: a point offered to one actor at most (near one body only, and no actor
  // offered the whole cloud) goes to that actor whoever reserves it. A point within
  // kReserveRadiusMm of an actor's last marker is near that actor's body.
  const bool any_whole = std::find(whole_cloud_.begin(), whole_cloud_.end(), uint8_t{1}) != whole_cloud_.end();
  last_taken_grid_.Build(last_taken_, 2.0 * kReserveRadiusMm);
  for (size_t i = 0; i < points.size(); ++i) {
    if (!any_whole) {
      const uint8_t* near_body = &near_body_[i * actors];
      if (std::count(near_body, near_body + actors, uint8_t{1}) <= 1) continue;
    }
    double best_mm2 = kReserveRadiusMm * kReserveRadiusMm;
    int32_t best = -1;
    last_taken_grid_.ForEachNear(points[i], kReserveRadiusMm, [&](int32_t t, double d2) {
      if (d2 < best_mm2 || (d2 == best_mm2 && best >= 0 && t < best)) {
        best_mm2 = d2;
        best = t;
      }
    });
    if (best >= 0) reserved_[i] = last_taken_owner_[static_cast<size_t>(best)];
  }
}

void MultiActorFitter::RememberTaken(std::span<const Vec3d> points) {
  last_taken_.clear();
  last_taken_owner_.clear();
  auto remember = [&](const Vec3d& position, size_t actor) {
    last_taken_.push_back(position);
    last_taken_owner_.push_back(static_cast<int32_t>(actor));
  };
  covered_.assign(points.size(), 0);
  if (history_.size() != fits_.size()) history_.resize(fits_.size());
  for (size_t actor = 0; actor < fits_.size(); ++actor) {
    MarkerHistory& h = history_[actor];
    size_t identities = kNumJoints;
    for (const ModelMatch& match : matches_[actor]) identities += match.point_of_marker.size();
    if (h.last.size() != identities) {  // first frame (or the models changed): no history yet
      h.last.assign(identities, Vec3d(0.0));
      h.before.assign(identities, Vec3d(0.0));
      h.has_last.assign(identities, 0);
      h.has_before.assign(identities, 0);
    }
    std::swap(h.last, h.before);
    std::swap(h.has_last, h.has_before);
    std::fill(h.has_last.begin(), h.has_last.end(), uint8_t{0});
    auto set = [&](size_t identity, int32_t point, const Vec3d& position) {
      if (point >= 0) covered_[static_cast<size_t>(point)] = 1;
      h.last[identity] = position;
      h.has_last[identity] = 1;
    };
    // Taken markers, and where its hidden ones are thought to be: a marker hidden for a frame or
    // two is still the actor's when it shows again beside another actor's.
    const SkeletonFit& fit = fits_[actor];
    for (size_t j = 0; j < kNumJoints; ++j) {
      const int32_t p = fit.point_of_joint[j];
      if (p >= 0 && owner_[static_cast<size_t>(p)] == static_cast<int32_t>(actor)) {
        set(j, p, points[static_cast<size_t>(p)]);
      } else if (fit.status == FitStatus::kFitted && fit.predicted[j] && p < 0) {
        if (const auto position = fit.skeleton.Get(static_cast<Joint>(j))) set(j, -1, *position);
      }
    }
    size_t identity = kNumJoints;
    for (const ModelMatch& match : matches_[actor]) {
      for (size_t m = 0; m < match.point_of_marker.size(); ++m, ++identity) {
        const int32_t p = match.point_of_marker[m];
        if (p >= 0 && owner_[static_cast<size_t>(p)] == static_cast<int32_t>(actor)) {
          set(identity, p, points[static_cast<size_t>(p)]);
        } else if (fit.status == FitStatus::kFitted && match.HasPose() && p < 0 && m < match.marker_in_world.size()) {
          set(identity, -1, match.marker_in_world[m]);
        }
      }
    }
    for (size_t k = 0; k < identities; ++k)
      if (h.has_last[k]) remember(h.has_before[k] ? 2.0 * h.last[k] - h.before[k] : h.last[k], actor);
  }
  // Taken points without an identity here (a wrist band's other marker): where they were.
  for (size_t i = 0; i < points.size(); ++i)
    if (owner_[i] >= 0 && !covered_[i]) remember(points[i], static_cast<size_t>(owner_[i]));
}

void MultiActorFitter::Fit(std::span<const Vec3d> points, uint64_t frame_index) {
  const bool consecutive = frame_index > last_frame_ && frame_index <= last_frame_ + 1;
  if (!consecutive) {
    last_taken_.clear();  // not the next frame: the last frame's points say nothing about this one
    last_taken_owner_.clear();
    history_.clear();
  }
  last_frame_ = frame_index;
  ChooseOrder();
  owner_.assign(points.size(), -1);
  PredictBodies(predict_bodies_ && consecutive && !last_taken_.empty());
  Reserve(points);
  const size_t actors = fitters_.size();
  for (const size_t actor : order_) {
    offered_.clear();
    point_of_offered_.clear();
    const bool whole = whole_cloud_[actor] != 0;
    for (size_t i = 0; i < points.size(); ++i) {
      if (owner_[i] >= 0 || (reserved_[i] >= 0 && reserved_[i] != static_cast<int32_t>(actor))) continue;
      if (!whole && !near_body_[i * actors + actor]) continue;  // far from where the actor was
      offered_.push_back(points[i]);
      point_of_offered_.push_back(static_cast<int32_t>(i));
    }
    offered_counts_[actor] = offered_.size();
    SkeletonFitter& fitter = fitters_[actor];
    fitter.Fit(offered_, frame_index);
    auto to_caller = [&](int32_t offered) { return offered >= 0 ? point_of_offered_[static_cast<size_t>(offered)] : -1; };

    SkeletonFit& fit = fits_[actor];
    fit = fitter.last();
    for (int32_t& p : fit.point_of_joint) p = to_caller(p);
    for (int32_t& p : fit.wrist_band_partner) p = to_caller(p);
    std::vector<ModelMatch>& matches = matches_[actor];
    matches = fitter.matches();
    for (ModelMatch& match : matches)
      for (int32_t& p : match.point_of_marker) p = to_caller(p);

    // What this actor took is not offered to the next.
    for (const ModelMatch& match : matches)
      for (const int32_t p : match.point_of_marker) Take(actor, p);
    for (const int32_t p : fit.point_of_joint) Take(actor, p);
    for (const int32_t p : fit.wrist_band_partner) Take(actor, p);
  }
  RememberTaken(points);
}

}  // namespace irmocap
