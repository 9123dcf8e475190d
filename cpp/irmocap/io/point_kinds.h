#pragma once
// What a stored 3D point is: a marker a camera saw, or one of a model's outputs. Lab files (C3D
// from Vicon Nexus, and the TRC exported from it) store Plug-in-Gait's outputs as points beside
// the markers: joint angles, forces, moments and powers (the x, y, z of a vector, not a position),
// its segments' origin and axis points, the centre of mass. No camera saw them, so the labeller
// must not take them for markers (a Plug-in-Gait trial of 35 markers holds 193 points).
//
// A C3D lists most outputs in POINT parameters: ANGLES, FORCES, MOMENTS, POWERS, SCALARS and
// REACTIONS, and Vicon's POINT:TYPE_GROUPS names these and any further such list. The rest
// (segment points, centre of mass, joint centres) and every output in a TRC file are known by
// Plug-in-Gait's names.
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "irmocap/geometry/types.h"

namespace irmocap {

// Every kind, "marker" first: "marker", "angle", "force", "moment", "power", "scalar", "reaction"
// (the C3D lists), "segment", "centre of mass", "joint centre" (by name), "model output" (a list
// POINT:TYPE_GROUPS names beyond the standard ones).
std::span<const std::string_view> PointKinds();
inline constexpr std::string_view kMarkerKind = "marker";
inline bool IsModelOutput(std::string_view kind) { return kind != kMarkerKind; }

// The C3D POINT parameter listing the points of `kind` ("angle" -> "ANGLES") and the name
// POINT:TYPE_GROUPS pairs with it ("ANGLE"); nullopt for a kind C3D has no list for.
struct C3dKindList {
  std::string_view parameter, type_name;
};
std::optional<C3dKindList> C3dListOf(std::string_view kind);
// The kind whose list POINT:`parameter` is ("ANGLES" -> "angle"); nullopt for another parameter.
std::optional<std::string_view> KindOfC3dList(std::string_view parameter);

// The kind of `label` by Plug-in-Gait's output names, a subject prefix ("Reed:") ignored:
// "LKneeAngles", "LAbsAnkleAngle" -> angle; "LHipForce", "LNormalisedGRF" -> force; "*Moment" ->
// moment; "*Power" -> power; "CentreOfMass", "CentreOfMassFloor" -> centre of mass; a segment code
// and O, A, L or P ("LFEO", "PELA", "HEDP") -> segment; "LHJC", "RAJC" -> joint centre;
// "marker" for any other label.
std::string_view PlugInGaitPointKind(std::string_view label);

// What the names and the values tell beyond Plug-in-Gait's names, for the points `kinds` still
// calls markers (`kinds` one per label; `positions_mm` frame-major, labels.size() per frame, NaN
// where a point is missing):
// - a segment's origin and axis points stored as STEM0, STEM1, STEM2, STEM3 (the Oxford Foot
//   Model's LFOF0..LFOF3, LHDF0..3, LHLX0..3 beside the physical LHLX marker): the three axis
//   points at one distance from the origin and at right angles in every frame: "segment";
// - a value stored as a point, two of its coordinates exactly 0 in every frame it has (the
//   Oxford Foot Model's LArchHeight: 0, 0, 23 mm): "scalar". No marker a camera saw lies on a
//   coordinate plane through the whole take.
void MarkModelOutputsByShape(std::span<const std::string> labels, std::span<const Vec3d> positions_mm,
                             std::vector<std::string>* kinds);

}  // namespace irmocap
