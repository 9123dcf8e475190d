#pragma once
// A rigid model (SYSTEM.md §2.5): a constellation of >= 3 markers with known positions in the
// model's own frame, recognized in a frame's unlabeled 3D points by its inter-marker distances.
#include <string>
#include <vector>

#include "irmocap/geometry/rigid3.h"

namespace irmocap {

struct RigidModel {
  std::string name;
  std::vector<Vec3d> markers_mm;  // in the model's local frame
  double tolerance_mm = 4.0;      // a measured distance matches within this
  int position_marker = -1;       // the model's position: -1 = centroid of its markers, else this marker
  std::vector<std::string> marker_names;  // optional: empty, or one unique name per marker

  // Throws std::invalid_argument: fewer than 3 markers, non-finite values, collinear markers,
  // a bad tolerance or position marker.
  void Check() const;
  // Index of the marker called `marker_name`, or -1.
  int MarkerIndex(const std::string& marker_name) const;
  // Its name, or "#<index>" when the model's markers have no names.
  std::string MarkerName(size_t index) const;
};

// One model in one frame.
struct ModelMatch {
  bool found = false;
  Rigid3 world_from_model;
  Vec3d position_mm{0.0};              // world: centroid or the position marker
  double rms_mm = 0.0;                 // least-squares residual over the matched markers
  int num_matched = 0;
  std::vector<int32_t> point_of_marker;  // per model marker: index into the frame's points, -1 = hidden
  std::vector<Vec3d> marker_in_world;    // where every model marker is (hidden ones: theoretical)
};

}  // namespace irmocap
