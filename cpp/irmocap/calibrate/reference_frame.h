#pragma once
// The reference coordinate system (SYSTEM.md §3): after the wand calibration the rig lives in
// the frame of one of its cameras; these put it into the room's frame (mm, Z up).
//  - an L-frame: three markers at a right angle lying in the volume; X along the X leg,
//    Y along the Y leg, Z = X x Y (up when the frame lies face up), the origin at the corner;
//  - four points shown with a single marker: origin, a point on +X, a point on the +Y side,
//    and a point above the X-Y plane (Z points towards it).
#include <string>
#include <vector>

#include "irmocap/camera/rig.h"

namespace irmocap {

// A right-angle L-frame: the origin marker, one at the end of the X leg, one at the end of the
// Y leg. Marker centres sit `marker_height_mm` above the floor the frame lies on; the world
// origin is on the floor under the corner marker.
struct LFrameSpec {
  double x_leg_mm = 500.0;
  double y_leg_mm = 300.0;  // must differ from the X leg, so the legs are told apart
  double marker_height_mm = 0.0;
  double leg_tolerance_mm = 10.0;  // measured legs may differ from these by this much
  double max_angle_error_deg = 3.0;  // the measured corner may differ from 90 deg by this much
  void Check() const;  // throws std::invalid_argument
};

// The three marker centres of an L-frame placed with `world_from_lframe` (origin, X end, Y end).
std::vector<Vec3d> LFrameMarkers(const LFrameSpec& spec, const Rigid3& world_from_lframe = {});

struct ReferenceFrameResult {
  bool ok = false;
  Rigid3 world_from_rig;  // maps the rig's current world frame into the room frame
  double scale = 1.0;     // multiply rig lengths by this (only from an L-frame with scale estimation)
  std::vector<std::string> reasons;  // why it failed, or warnings
  // What was measured (rig units): X leg, Y leg, corner angle.
  double x_leg_mm = 0.0, y_leg_mm = 0.0, corner_angle_deg = 0.0;
};

// From the three L-frame marker centres in any order (rig units). With `estimate_scale` (a
// single-marker calibration, whose scale is unknown) the legs set the scale; otherwise they are
// checked against the spec and a mismatch is an error that names both lengths.
ReferenceFrameResult ReferenceFromLFrame(const std::vector<Vec3d>& markers, const LFrameSpec& spec,
                                         bool estimate_scale = false);

// The L-frame measured by the rig over many frames of a still L-frame: blobs_px[frame][camera]
// (distorted centroids, three per camera). Where the cameras cannot tell its markers from ghosts,
// the three candidates that use distinct blobs and best fit the L-frame's shape are taken.
// The result is made upright (EnsureUpright) with the take's confirmed markers.
ReferenceFrameResult ReferenceFromLFrameObservations(const Rig& rig,
                                                     const std::vector<std::vector<std::vector<Vec2d>>>& blobs_px,
                                                     const LFrameSpec& spec, bool estimate_scale = false);

// From the four single-marker points (origin, on +X, on the +Y side, above the plane).
// The Y axis is made exactly orthogonal to X; Z points towards `above`.
ReferenceFrameResult ReferenceFromFourPoints(const Vec3d& origin, const Vec3d& on_x, const Vec3d& on_y,
                                             const Vec3d& above, double origin_height_mm = 0.0);

// Never a mirrored or buried world: after a reference frame the world is right-handed, every
// camera is above the floor (z > 0) and the take's markers (rig frame) are not below it by more
// than `tolerance_mm`. A frame with every camera below the floor (an L-frame seen from below: it
// lies face down, or its legs were given swapped, so the L is the mirror image of the spec's) is
// turned over, 180 degrees about X: X stays along the X leg, Z points up to the cameras, +Y points
// away from the Y leg; a warning in `reasons` says so. What cannot be fixed is refused (ok =
// false, the reason first in `reasons`): a reflection, cameras on both sides of the floor,
// markers under it. `marker_height_mm` is the spec's (the origin stays that far below the marker plane).
void EnsureUpright(const Rig& rig, const std::vector<Vec3d>& take_markers_in_rig, double marker_height_mm,
                   ReferenceFrameResult& result, double tolerance_mm = 20.0);

// The rig moved into the reference frame: every camera's cam_from_world re-expressed, and the
// scale applied to the translations.
Rig TransformRig(const Rig& rig, const Rigid3& new_from_old, double scale = 1.0);

}  // namespace irmocap
