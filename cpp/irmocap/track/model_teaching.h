#pragma once
// Teaching rigid models (SYSTEM.md §3): capture >= 3 marker positions, give the model its local
// frame, add markers one at a time, and check that it can be told apart from itself turned
// (symmetry) and from the other models (similarity) before it is used.
#include <span>
#include <string>
#include <vector>

#include "irmocap/geometry/rigid3.h"
#include "irmocap/track/rigid_model.h"

namespace irmocap {

// The frame with its origin at `origin`, +X towards `x_toward`, and `xy_plane` in the XY plane on
// the +Y side; Z = X x Y. Throws std::invalid_argument when the three points are (nearly) collinear.
// For a body model (H-Anim: X left, Y up, Z forward): origin = the central back marker,
// x_toward = a marker on the actor's left, xy_plane = origin + world up.
Rigid3 FrameFromMarkers(const Vec3d& origin_mm, const Vec3d& x_toward_mm, const Vec3d& xy_plane_mm);

struct TeachOptions {
  double tolerance_mm = 4.0;
  int position_marker = -1;         // -1: the centroid
  double max_tilt_deg = 180.0;      // see RigidModel
  std::vector<double> marker_slack_mm;  // see RigidModel (empty: all rigid)
  double skin_drift_mm = 0.0;           // see RigidModel (0: a rigid body)
};

// A model from markers seen in the world while the model's frame was `world_from_model`
// (e.g. FrameFromMarkers of three of them). Checks the result (RigidModel::Check).
RigidModel TeachModel(std::string name, std::span<const Vec3d> markers_in_world, const Rigid3& world_from_model,
                      std::vector<std::string> marker_names = {}, const TeachOptions& options = {});

// One more marker, seen at `marker_in_world` while the model is at `world_from_model` (from its
// recognition in the same frame). Names: give one if the model's markers have names.
void AddMarker(RigidModel* model, const Rigid3& world_from_model, const Vec3d& marker_in_world,
               const std::string& marker_name = "", double slack_mm = 0.0);

// Problems that make recognition ambiguous, in words (empty: none):
// - the model matches itself turned (all markers, or all but one: "nearly symmetric"), naming
//   the marker mapping and the distances that collide;
// - three or more of its markers fit another model's markers (a hidden marker away from being
//   taken for the other), or it fits entirely inside another model.
// Recognition stays possible (tracking and max_tilt_deg resolve many cases), so these are
// warnings; the messages say what to change.
std::vector<std::string> CheckDistinct(const RigidModel& model, std::span<const RigidModel> others = {});

}  // namespace irmocap
