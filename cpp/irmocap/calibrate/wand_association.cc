#include "irmocap/calibrate/wand_association.h"

#include <cmath>
#include <limits>

#include "irmocap/reconstruct/triangulate.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

constexpr int kMaxExhaustiveCameras = 10;  // 2^(k-1) pairings are tried

// RMS reprojection error (ideal pixels) of the wand ends triangulated from `cameras_in_frame`
// when camera cameras_in_frame[i] pairs its blob 0 with end (swap bit i ? 1 : 0).
double PairingRms(const std::vector<Camera>& cameras, const std::vector<size_t>& cameras_in_frame,
                  const std::vector<std::array<Vec2d, 2>>& ideal_px, uint32_t swaps, int ends,
                  std::vector<Observation>& scratch) {
  double sum = 0.0;
  int count = 0;
  for (int end = 0; end < ends; ++end) {
    scratch.clear();
    for (size_t i = 0; i < cameras_in_frame.size(); ++i) {
      const int blob = ((swaps >> i) & 1u) ? 1 - end : end;
      scratch.push_back(Observation{&cameras[cameras_in_frame[i]], ideal_px[i][blob]});
    }
    const TriangulationResult t = Triangulate(scratch, 2);
    if (!t.ok) return std::numeric_limits<double>::infinity();
    sum += t.rms_error_px * t.rms_error_px * static_cast<double>(scratch.size());
    count += static_cast<int>(scratch.size());
  }
  return std::sqrt(sum / count);
}

}  // namespace

WandAssociation AssociateWandFrames(const std::vector<Camera>& cameras, const std::vector<bool>& posed,
                                    const WandRecording& recording, const WandAssociationOptions& options) {
  IRMOCAP_THROW_CHECK(cameras.size() == recording.num_cameras() && posed.size() == cameras.size())
      << "AssociateWandFrames: " << cameras.size() << " cameras and " << posed.size() << " pose flags for a "
      << recording.num_cameras() << "-camera recording";
  const int ends = recording.markers_per_frame();
  WandAssociation association;
  std::vector<size_t> in_frame;
  std::vector<std::array<Vec2d, 2>> ideal_px;
  std::vector<Observation> scratch;
  for (size_t f = 0; f < recording.frames.size(); ++f) {
    in_frame.clear();
    ideal_px.clear();
    for (size_t c = 0; c < cameras.size(); ++c) {
      if (!posed[c] || !recording.Usable(f, c)) continue;
      in_frame.push_back(c);
      std::array<Vec2d, 2> ideal{};
      for (int k = 0; k < ends; ++k) ideal[k] = cameras[c].model.UndistortPixel(recording.frames[f].blobs_px[c][k]);
      ideal_px.push_back(ideal);
      if (in_frame.size() == kMaxExhaustiveCameras) break;
    }
    bool decided = false;
    while (in_frame.size() >= 2 && !decided) {
      // Camera in_frame[0] defines which end is "0"; try every pairing of the others.
      const uint32_t num_pairings = ends == 2 ? 1u << (in_frame.size() - 1) : 1u;
      double best = std::numeric_limits<double>::infinity(), second = best;
      uint32_t best_swaps = 0;
      for (uint32_t pairing = 0; pairing < num_pairings; ++pairing) {
        const uint32_t swaps = pairing << 1;  // camera 0 never swaps
        const double rms = PairingRms(cameras, in_frame, ideal_px, swaps, ends, scratch);
        if (rms < best) {
          second = best;
          best = rms;
          best_swaps = swaps;
        } else if (rms < second) {
          second = rms;
        }
      }
      if (num_pairings > 1 && !(second > options.min_ambiguity_ratio * best &&
                                second - best > options.min_ambiguity_gap_px)) {
        ++association.ambiguous_frames;
        break;
      }
      if (best <= options.max_rms_px) {
        AssociatedFrame out;
        out.frame = f;
        for (int end = 0; end < ends; ++end) out.markers[end].blob_of_camera.assign(cameras.size(), -1);
        for (size_t i = 0; i < in_frame.size(); ++i) {
          const bool swap = (best_swaps >> i) & 1u;
          for (int end = 0; end < ends; ++end)
            out.markers[end].blob_of_camera[in_frame[i]] = static_cast<int8_t>(swap ? 1 - end : end);
        }
        association.frames.push_back(std::move(out));
        decided = true;
        break;
      }
      if (in_frame.size() == 2) {
        ++association.poor_frames;
        break;
      }
      // Drop the camera that fits worst under the best pairing and try again.
      size_t worst = 0;
      double worst_error = -1.0;
      for (size_t i = 0; i < in_frame.size(); ++i) {
        double error = 0.0;
        for (int end = 0; end < ends; ++end) {
          scratch.clear();
          for (size_t j = 0; j < in_frame.size(); ++j) {
            if (j == i) continue;
            const int blob = ((best_swaps >> j) & 1u) ? 1 - end : end;
            scratch.push_back(Observation{&cameras[in_frame[j]], ideal_px[j][blob]});
          }
          const TriangulationResult t = Triangulate(scratch, 2);
          const int blob = ((best_swaps >> i) & 1u) ? 1 - end : end;
          error += t.ok ? ReprojectionError(cameras[in_frame[i]], t.point, ideal_px[i][blob])
                        : std::numeric_limits<double>::infinity();
        }
        if (error > worst_error) {
          worst_error = error;
          worst = i;
        }
      }
      in_frame.erase(in_frame.begin() + static_cast<ptrdiff_t>(worst));
      ideal_px.erase(ideal_px.begin() + static_cast<ptrdiff_t>(worst));
    }
  }
  return association;
}

}  // namespace irmocap
