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
  // Plausible orientations only: the model's local Y axis within this angle of world +Z (a cap
  // or a vest is never upside down). 180 = any orientation. Resolves the flip of (nearly)
  // symmetric layouts, e.g. four pelvis markers.
  double max_tilt_deg = 180.0;
  // Per marker (empty: every marker rigid): 0 = rigid, > 0 = a loose marker (skin over a moving
  // bone, e.g. an acromion marker on a chest model). Loose markers take no part in recognizing
  // or posing the model; afterwards each takes the nearest free point within its slack of its
  // theoretical position (else it is hidden and keeps the theoretical one). >= 3 rigid markers.
  std::vector<double> marker_slack_mm;
  // Skin under the markers (a torso model from a labelled static; 0 = a rigid body): how far a
  // rigid marker may drift from its taught place over a take while the model is tracked. The
  // tracker learns the drifted layout and keeps such markers (models of >= 4 rigid markers: three
  // cannot tell a drifted marker from a wrong point); a hard body (a cap, a tool) has 0. Beyond
  // this allowance the layout still follows markers that every frame's tracked pose matches within
  // the tolerance of where they were (clothing that slides); a marker off by more in one frame
  // than the tolerance, beyond the allowance, is not the model's.
  double skin_drift_mm = 0.0;

  bool IsRigid(size_t marker) const { return marker_slack_mm.empty() || marker_slack_mm[marker] == 0.0; }
  size_t NumRigid() const;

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
  // Not found in this frame, but seen a few frames ago: the pose is the tracker's prediction
  // (constant velocity) and every marker is theoretical. Users decide whether to trust it.
  bool predicted = false;
  bool HasPose() const { return found || predicted; }
  Rigid3 world_from_model;
  Vec3d position_mm{0.0};              // world: centroid or the position marker
  double rms_mm = 0.0;                 // least-squares residual over the matched markers
  int num_matched = 0;                 // rigid and loose markers that found a point
  std::vector<int32_t> point_of_marker;  // per model marker: index into the frame's points, -1 = hidden
  std::vector<Vec3d> marker_in_world;    // where every model marker is (hidden ones: theoretical)
  // The tracker follows the markers beyond the skin's drift from the taught layout (clothing that
  // slides, RigidModel::skin_drift_mm): what hangs on the model (hip joint centres) moves with it.
  bool layout_followed = false;
};

}  // namespace irmocap
