#include "irmocap/skeleton/multi_actor_fitter.h"

#include <algorithm>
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

void MultiActorFitter::Reserve(std::span<const Vec3d> points) {
  reserved_.assign(points.size(), -1);
  for (size_t i = 0; i < points.size(); ++i) {
    double best_mm2 = kReserveRadiusMm * kReserveRadiusMm;
    for (size_t t = 0; t < last_taken_.size(); ++t) {
      const Vec3d d = points[i] - last_taken_[t];
      const double d2 = glm::dot(d, d);
      if (d2 < best_mm2) {
        best_mm2 = d2;
        reserved_[i] = last_taken_owner_[t];
      }
    }
  }
}

void MultiActorFitter::RememberTaken(std::span<const Vec3d> points) {
  last_taken_.clear();
  last_taken_owner_.clear();
  auto remember = [&](const Vec3d& position, size_t actor) {
    last_taken_.push_back(position);
    last_taken_owner_.push_back(static_cast<int32_t>(actor));
  };
  for (size_t i = 0; i < points.size(); ++i)
    if (owner_[i] >= 0) remember(points[i], static_cast<size_t>(owner_[i]));
  // Where an actor's hidden markers are thought to be: a marker hidden for a frame or two is still
  // the actor's when it shows again beside another actor's.
  for (size_t actor = 0; actor < fits_.size(); ++actor) {
    const SkeletonFit& fit = fits_[actor];
    if (fit.status != FitStatus::kFitted) continue;
    for (size_t j = 0; j < kNumJoints; ++j)
      if (fit.predicted[j] && fit.point_of_joint[j] < 0)
        if (const auto position = fit.skeleton.Get(static_cast<Joint>(j))) remember(*position, actor);
    for (const ModelMatch& match : matches_[actor])
      if (match.HasPose())
        for (size_t m = 0; m < match.point_of_marker.size(); ++m)
          if (match.point_of_marker[m] < 0 && m < match.marker_in_world.size()) remember(match.marker_in_world[m], actor);
  }
}

void MultiActorFitter::Fit(std::span<const Vec3d> points, uint64_t frame_index) {
  if (frame_index <= last_frame_ || frame_index > last_frame_ + 1) {
    last_taken_.clear();  // not the next frame: the last frame's points say nothing about this one
    last_taken_owner_.clear();
  }
  last_frame_ = frame_index;
  ChooseOrder();
  owner_.assign(points.size(), -1);
  Reserve(points);
  for (const size_t actor : order_) {
    offered_.clear();
    point_of_offered_.clear();
    for (size_t i = 0; i < points.size(); ++i) {
      if (owner_[i] >= 0 || (reserved_[i] >= 0 && reserved_[i] != static_cast<int32_t>(actor))) continue;
      offered_.push_back(points[i]);
      point_of_offered_.push_back(static_cast<int32_t>(i));
    }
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
