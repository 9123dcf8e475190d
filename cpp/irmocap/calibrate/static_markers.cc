#include "irmocap/calibrate/static_markers.h"

#include <cmath>
#include <limits>

#include "irmocap/reconstruct/reconstructor.h"
#include "irmocap/util/check.h"

namespace irmocap {

StaticMarkers MeasureStaticMarkers(const Rig& rig, const std::vector<std::vector<std::vector<Vec2d>>>& blobs_px,
                                   int expected, double match_radius_px) {
  IRMOCAP_THROW_CHECK(expected > 0) << "expected must be > 0";
  StaticMarkers out;
  const size_t num_cameras = rig.size();
  std::vector<std::vector<Vec2d>> mean_px(num_cameras);
  std::vector<size_t> frames_of(num_cameras, 0);
  for (size_t c = 0; c < num_cameras; ++c) {
    std::vector<Vec2d> first;
    std::vector<Vec2d> sum;
    for (const auto& frame : blobs_px) {
      IRMOCAP_THROW_CHECK(frame.size() == num_cameras)
          << "a frame has blobs for " << frame.size() << " cameras, the rig has " << num_cameras;
      const auto& blobs = frame[c];
      if (blobs.size() != static_cast<size_t>(expected)) continue;
      if (first.empty()) {
        first = blobs;
        sum.assign(blobs.size(), Vec2d(0.0));
      }
      // Match to the first frame's blobs; a blob that moved more than the radius spoils the frame.
      std::vector<Vec2d> matched(first.size());
      std::vector<bool> taken(blobs.size(), false);
      bool ok = true;
      for (size_t k = 0; k < first.size() && ok; ++k) {
        size_t best = 0;
        double best_d = std::numeric_limits<double>::infinity();
        for (size_t j = 0; j < blobs.size(); ++j) {
          const double d = glm::length(blobs[j] - first[k]);
          if (!taken[j] && d < best_d) {
            best_d = d;
            best = j;
          }
        }
        ok = best_d <= match_radius_px;
        taken[best] = true;
        matched[k] = blobs[best];
      }
      if (!ok) {
        out.reasons.push_back(StrCat(rig[c].name, ": the markers moved during the measurement; keep them still"));
        return out;
      }
      for (size_t k = 0; k < first.size(); ++k) sum[k] += matched[k];
      ++frames_of[c];
    }
    for (size_t k = 0; k < sum.size(); ++k) {
      const Vec2d mean = sum[k] / static_cast<double>(frames_of[c]);
      mean_px[c].push_back(rig[c].model.UndistortPixel(mean));
    }
  }
  size_t seeing = 0;
  for (size_t c = 0; c < num_cameras; ++c) seeing += frames_of[c] > 0;
  if (seeing < 2) {
    std::string which;
    for (size_t c = 0; c < num_cameras; ++c)
      if (frames_of[c] == 0) which += (which.empty() ? "" : ", ") + rig[c].name;
    out.reasons.push_back(StrCat("fewer than two cameras saw exactly ", expected, " markers (", which,
                                 " never did): clear other reflections from the volume and make the markers "
                                 "visible to at least two cameras"));
    return out;
  }
  Reconstructor reconstructor(rig);
  Reconstruction reconstruction;
  reconstructor.Reconstruct(mean_px, &reconstruction);
  for (const Marker3D& m : reconstruction.markers) {
    if (m.status == MarkerStatus::kConfirmed) out.points_mm.push_back(m.position);
    StaticCandidate candidate;
    candidate.position_mm = m.position;
    candidate.confirmed = m.status == MarkerStatus::kConfirmed;
    for (const MarkerView& v : reconstruction.ViewsOf(m)) candidate.views.emplace_back(v.camera, v.index);
    out.candidates.push_back(std::move(candidate));
  }
  if (out.points_mm.size() != static_cast<size_t>(expected)) {
    out.reasons.push_back(StrCat("found ", out.points_mm.size(), " markers where ", expected,
                                 " were expected (the cameras could not agree which blob is which): move the "
                                 "markers so that more cameras see them, or add a camera"));
    return out;
  }
  out.ok = true;
  return out;
}

}  // namespace irmocap
