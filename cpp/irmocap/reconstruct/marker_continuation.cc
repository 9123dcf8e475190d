#include "irmocap/reconstruct/marker_continuation.h"

#include <stdexcept>

namespace irmocap {

void MarkerContinuationOptions::Check() const {
  if (!(radius_px > 0.0)) throw std::invalid_argument("MarkerContinuationOptions.radius_px must be positive");
  if (!(max_ray_offset_mm > 0.0)) throw std::invalid_argument("MarkerContinuationOptions.max_ray_offset_mm must be positive");
  if (!(max_step_change_mm > 0.0)) throw std::invalid_argument("MarkerContinuationOptions.max_step_change_mm must be positive");
  if (!(present_mm > 0.0)) throw std::invalid_argument("MarkerContinuationOptions.present_mm must be positive");
  if (max_frames < 0 || max_frames > 100) throw std::invalid_argument("MarkerContinuationOptions.max_frames must be in 0..100");
}

MarkerContinuation::MarkerContinuation(MarkerContinuationOptions options) : options_(options) { options_.Check(); }

void MarkerContinuation::Continue(const Rig& rig, std::span<const std::vector<Vec2d>> points_px,
                                  std::span<const std::vector<uint32_t>> index_of,
                                  const std::vector<TrackPrediction>& predictions, Reconstruction* out) {
  if (predictions.empty() || options_.max_frames == 0) return;
  const size_t cameras = std::min(rig.size(), points_px.size());
  used_.resize(cameras);
  for (size_t c = 0; c < cameras; ++c) {
    uint32_t size = 0;
    if (c < index_of.size())
      for (uint32_t i : index_of[c]) size = std::max(size, i + 1);
    used_[c].assign(std::max<size_t>(size, points_px[c].size()), 0);
  }
  for (const MarkerView& view : out->views)
    if (view.camera < cameras && view.index < used_[view.camera].size()) used_[view.camera][view.index] = 1;
  const double radius_sq = options_.radius_px * options_.radius_px;
  const size_t markers_before = out->markers.size();

  for (const TrackPrediction& track : predictions) {
    if (track.continued_frames >= options_.max_frames || track.last_step_change_mm > options_.max_step_change_mm) continue;
    bool present = false;
    for (size_t m = 0; m < markers_before && !present; ++m)
      present = glm::length(out->markers[m].position - track.position_mm) < options_.present_mm;
    if (present) continue;
    // The cameras with an unused 2D point at the prediction.
    int seeing = 0, ambiguous = 0;
    size_t camera = 0, point = 0;
    for (size_t c = 0; c < cameras; ++c) {
      const Camera& cam = rig[c];
      const Vec3d in_cam = cam.cam_from_world * track.position_mm;
      if (in_cam.z <= 0.0) continue;
      const Vec2d predicted = cam.model.IdealPixelFromNormalized(Vec2d(in_cam.x / in_cam.z, in_cam.y / in_cam.z));
      int here = 0;
      for (size_t k = 0; k < points_px[c].size(); ++k) {
        const uint32_t index = c < index_of.size() && k < index_of[c].size() ? index_of[c][k] : static_cast<uint32_t>(k);
        if (used_[c][index]) continue;
        const Vec2d d = points_px[c][k] - predicted;
        if (glm::dot(d, d) > radius_sq) continue;
        ++here;
        point = k;
      }
      if (here == 0) continue;
      ++seeing;
      ambiguous += here > 1;
      camera = c;
    }
    if (seeing != 1 || ambiguous != 0) continue;
    // The point of the seeing camera's ray nearest to the prediction.
    const Camera& cam = rig[camera];
    const CameraModel& m = cam.model;
    const Vec2d& px = points_px[camera][point];
    const Rigid3 world_from_cam = cam.cam_from_world.Inverse();
    const Vec3d origin = world_from_cam.translation;
    const Vec3d direction = glm::normalize(world_from_cam.rotation * Vec3d((px.x - m.cx) / m.fx, (px.y - m.cy) / m.fy, 1.0));
    const double along = glm::dot(track.position_mm - origin, direction);
    if (along <= 0.0) continue;
    const Vec3d on_ray = origin + direction * along;
    if (glm::length(on_ray - track.position_mm) > options_.max_ray_offset_mm) continue;
    const uint32_t index = camera < index_of.size() && point < index_of[camera].size() ? index_of[camera][point]
                                                                                        : static_cast<uint32_t>(point);
    Marker3D marker;
    marker.position = on_ray;
    marker.status = MarkerStatus::kPredicted;
    marker.first_view = static_cast<uint32_t>(out->views.size());
    marker.num_views = 1;
    out->views.push_back(MarkerView{static_cast<uint16_t>(camera), index, 0.0});
    out->markers.push_back(marker);
    used_[camera][index] = 1;
  }
}

}  // namespace irmocap
