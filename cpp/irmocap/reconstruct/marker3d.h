#pragma once
#include <cstdint>

#include "irmocap/geometry/types.h"

namespace irmocap {

enum class MarkerStatus : uint8_t {
  // The only interpretation geometry allows: seen in >= 3 consistent views, or its 2D points
  // fit no other candidate (or every rival fits clearly worse). A marker, unless a 2D point is
  // itself spurious.
  kConfirmed = 0,
  // A ghost candidate (SYSTEM.md §2.4): its 2D points also fit other candidates and geometry
  // cannot tell which is real. Model recognition decides. Rivals share `group`.
  kAmbiguous = 1,
  // One camera lost the marker (merged, hidden) while another still sees it: continued along that
  // camera's viewing ray from where the previous frames predicted it (MarkerPredictor), for at
  // most a few frames (issue 15, item 2). Its depth is the prediction's.
  kPredicted = 2,
};

// Which 2D point of which camera supports a 3D marker.
struct MarkerView {
  uint16_t camera = 0;
  uint32_t index = 0;          // index into that camera's 2D marker list
  double residual_px = 0.0;    // reprojection error in this view (ideal pixels)
};

struct Marker3D {
  Vec3d position{0.0};             // world, mm
  double reprojection_error_px = 0.0;  // RMS over the supporting views
  uint32_t first_view = 0;         // views: Reconstruction::views[first_view, first_view + num_views)
  uint16_t num_views = 0;
  MarkerStatus status = MarkerStatus::kConfirmed;
  int32_t group = -1;              // ambiguity group (kAmbiguous only), else -1
};

}  // namespace irmocap
