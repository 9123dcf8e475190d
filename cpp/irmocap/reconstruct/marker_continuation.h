#pragma once
// A marker one camera loses for a few frames (its blob merged with a limb's edge or a neighbour,
// or hidden) while another camera still sees it: continued along the seeing camera's viewing ray,
// at the point nearest to where the previous frames predicted it (issue 15, item 2). Only where
// exactly one camera has an unused 2D point at the prediction (two would have been paired by the
// reconstruction, or rejected by it for a reason), and for at most `max_frames` in a row; the
// marker is reported with MarkerStatus::kPredicted.
#include <cstdint>
#include <span>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/reconstruct/marker_predictor.h"
#include "irmocap/reconstruct/reconstructor.h"

namespace irmocap {

struct MarkerContinuationOptions {
  double radius_px = 1.5;          // a 2D point this close to the projected prediction is the marker's
  double max_ray_offset_mm = 10.0; // the ray must pass this close to the prediction
  double present_mm = 15.0;        // a 3D marker this close to the prediction: the marker is there
  int max_frames = 2;              // continued at most this many frames in a row
  double max_step_change_mm = 1.5; // only tracks whose last step kept to constant velocity this well
  void Check() const;              // throws std::invalid_argument naming the field
};

class MarkerContinuation {
 public:
  explicit MarkerContinuation(MarkerContinuationOptions options = {});

  // points_px[c] / index_of[c]: what the reconstruction was given (ideal pixels of the usable 2D
  // markers and their indices in the detector's list). Appends the continued markers to *out.
  void Continue(const Rig& rig, std::span<const std::vector<Vec2d>> points_px,
                std::span<const std::vector<uint32_t>> index_of, const std::vector<TrackPrediction>& predictions,
                Reconstruction* out);

 private:
  MarkerContinuationOptions options_;
  std::vector<std::vector<uint8_t>> used_;  // per camera, per detector index: a view of a 3D marker
};

}  // namespace irmocap
