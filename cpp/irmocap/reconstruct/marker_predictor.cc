#include "irmocap/reconstruct/marker_predictor.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace irmocap {

void MarkerPredictorOptions::Check() const {
  if (!(gate_mm > 0.0)) throw std::invalid_argument("MarkerPredictorOptions.gate_mm must be positive");
  if (max_missed_frames < 0 || max_missed_frames > 100)
    throw std::invalid_argument("MarkerPredictorOptions.max_missed_frames must be in 0..100");
  if (!(max_gap_s > 0.0)) throw std::invalid_argument("MarkerPredictorOptions.max_gap_s must be positive");
}

MarkerPredictor::MarkerPredictor(MarkerPredictorOptions options) : options_(options) {
  options_.Check();
  tracks_.reserve(256);
}

void MarkerPredictor::Reset() {
  tracks_.clear();
  has_frame_ = false;
}

Vec3d MarkerPredictor::PredictTrack(const Track& track, int64_t t_ns) const {
  const double dt_s = static_cast<double>(t_ns - track.last_t_ns) * 1e-9;
  return track.position + track.velocity * dt_s;
}

void MarkerPredictor::Update(const Reconstruction& reconstruction, int64_t t_ns) {
  if (has_frame_ && (t_ns <= last_t_ns_ || static_cast<double>(t_ns - last_t_ns_) * 1e-9 > options_.max_gap_s)) {
    tracks_.clear();  // the stream jumped or stalled: the history says nothing about this frame
  }
  has_frame_ = true;
  last_t_ns_ = t_ns;
  const auto& markers = reconstruction.markers;
  // Every track-marker pair within the gate, nearest first: each track takes its nearest free
  // marker (greedy; markers are tens of mm apart, the gate's step a few).
  predicted_.clear();
  for (const Track& track : tracks_) predicted_.push_back(PredictTrack(track, t_ns));
  candidates_.clear();
  const double gate_sq = options_.gate_mm * options_.gate_mm;
  auto followed = [](const Marker3D& m) {
    return m.status == MarkerStatus::kConfirmed || m.status == MarkerStatus::kPredicted;
  };
  for (size_t m = 0; m < markers.size(); ++m) {
    if (!followed(markers[m])) continue;
    for (size_t t = 0; t < tracks_.size(); ++t) {
      const Vec3d d = markers[m].position - predicted_[t];
      const double distance_sq = glm::dot(d, d);
      if (distance_sq <= gate_sq) candidates_.push_back({distance_sq, static_cast<int32_t>(t), static_cast<int32_t>(m)});
    }
  }
  std::sort(candidates_.begin(), candidates_.end(),
            [](const Candidate& a, const Candidate& b) { return a.distance_sq < b.distance_sq; });
  marker_of_track_.assign(tracks_.size(), -1);
  marker_taken_.assign(markers.size(), 0);
  for (const Candidate& c : candidates_) {
    if (marker_of_track_[static_cast<size_t>(c.track)] >= 0 || marker_taken_[static_cast<size_t>(c.marker)]) continue;
    marker_of_track_[static_cast<size_t>(c.track)] = c.marker;
    marker_taken_[static_cast<size_t>(c.marker)] = 1;
  }
  size_t kept = 0;
  for (size_t t = 0; t < tracks_.size(); ++t) {
    Track track = tracks_[t];
    const int32_t m = marker_of_track_[t];
    if (m >= 0) {
      const Vec3d position = markers[static_cast<size_t>(m)].position;
      const double dt_s = static_cast<double>(t_ns - track.last_t_ns) * 1e-9;
      if (dt_s > 0.0) {
        const Vec3d velocity = (position - track.position) / dt_s;
        track.step_change_mm = track.seen >= 2 ? glm::length(velocity - track.velocity) * dt_s : 1e9;
        track.velocity = velocity;
      }
      track.position = position;
      track.last_t_ns = t_ns;
      ++track.seen;
      track.missed = 0;
      track.continued = markers[static_cast<size_t>(m)].status == MarkerStatus::kPredicted ? track.continued + 1 : 0;
    } else if (++track.missed > options_.max_missed_frames) {
      continue;  // dropped
    }
    tracks_[kept++] = track;
  }
  tracks_.resize(kept);
  for (size_t m = 0; m < markers.size(); ++m) {
    if (markers[m].status != MarkerStatus::kConfirmed || marker_taken_[m]) continue;  // (a continued one has its track)
    Track track;
    track.position = markers[m].position;
    track.last_t_ns = t_ns;
    track.seen = 1;
    tracks_.push_back(track);
  }
}

void MarkerPredictor::Predict(int64_t t_ns, std::vector<TrackPrediction>* tracks) const {
  tracks->clear();
  for (const Track& track : tracks_)
    if (track.seen >= 2) tracks->push_back({PredictTrack(track, t_ns), track.continued, track.step_change_mm});
}

void MarkerPredictor::PredictInImage(int64_t t_ns, const Camera& camera, std::vector<Vec2d>* pixels) const {
  pixels->clear();
  if (has_frame_ && (t_ns <= last_t_ns_ || static_cast<double>(t_ns - last_t_ns_) * 1e-9 > options_.max_gap_s)) return;
  for (const Track& track : tracks_) {
    if (track.seen < 2) continue;
    const Vec3d p = PredictTrack(track, t_ns);
    if (camera.DepthOf(p) <= 0.0) continue;
    const Vec2d px = camera.ProjectWorld(p);
    if (camera.model.InImage(px, 0.0)) pixels->push_back(px);
  }
}

}  // namespace irmocap
