#include "irmocap/calibrate/reference_frame.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "irmocap/calibrate/static_markers.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

double AngleDeg(const Vec3d& a, const Vec3d& b) {
  const double c = glm::dot(glm::normalize(a), glm::normalize(b));
  return std::acos(std::clamp(c, -1.0, 1.0)) * kDegPerRad;
}

// world_from_reference with origin `origin` and axes from x (exact) and a y hint.
Rigid3 FrameFromAxes(const Vec3d& origin, const Vec3d& x_axis, const Vec3d& z_axis) {
  const Vec3d x = glm::normalize(x_axis);
  const Vec3d z = glm::normalize(z_axis - glm::dot(z_axis, x) * x);
  const Vec3d y = glm::cross(z, x);
  Rigid3 old_from_reference;
  old_from_reference.rotation = Mat3d(x, y, z);  // columns
  old_from_reference.translation = origin;
  return old_from_reference;
}

}  // namespace

void LFrameSpec::Check() const {
  IRMOCAP_THROW_CHECK(x_leg_mm > 0 && y_leg_mm > 0) << "L-frame legs must be > 0 mm";
  IRMOCAP_THROW_CHECK(leg_tolerance_mm > 0) << "leg_tolerance_mm must be > 0";
  IRMOCAP_THROW_CHECK(std::abs(x_leg_mm - y_leg_mm) > 2.0 * leg_tolerance_mm)
      << "the L-frame legs (" << x_leg_mm << " and " << y_leg_mm << " mm) must differ by more than twice "
      << "leg_tolerance_mm (" << leg_tolerance_mm << ") so that X and Y can be told apart";
  IRMOCAP_THROW_CHECK(max_angle_error_deg > 0) << "max_angle_error_deg must be > 0";
}

std::vector<Vec3d> LFrameMarkers(const LFrameSpec& spec, const Rigid3& world_from_lframe) {
  spec.Check();
  const double h = spec.marker_height_mm;
  return {world_from_lframe * Vec3d(0.0, 0.0, h), world_from_lframe * Vec3d(spec.x_leg_mm, 0.0, h),
          world_from_lframe * Vec3d(0.0, spec.y_leg_mm, h)};
}

ReferenceFrameResult ReferenceFromLFrame(const std::vector<Vec3d>& markers, const LFrameSpec& spec,
                                         bool estimate_scale) {
  spec.Check();
  ReferenceFrameResult result;
  if (markers.size() != 3) {
    result.reasons.push_back(StrCat("the L-frame needs exactly 3 markers; ", markers.size(),
                                    " were seen: remove other markers from the volume and make sure every "
                                    "camera sees all three"));
    return result;
  }
  // The corner is the marker whose two legs are closest to a right angle.
  int corner = -1;
  double best_error = 1e9;
  for (int i = 0; i < 3; ++i) {
    const Vec3d a = markers[(i + 1) % 3] - markers[i], b = markers[(i + 2) % 3] - markers[i];
    const double error = std::abs(AngleDeg(a, b) - 90.0);
    if (error < best_error) {
      best_error = error;
      corner = i;
    }
  }
  const Vec3d origin = markers[corner];
  Vec3d end_x = markers[(corner + 1) % 3], end_y = markers[(corner + 2) % 3];
  // The longer leg is X when the spec's X leg is the longer one.
  const bool first_is_longer = glm::length(end_x - origin) > glm::length(end_y - origin);
  if (first_is_longer != (spec.x_leg_mm > spec.y_leg_mm)) std::swap(end_x, end_y);
  result.x_leg_mm = glm::length(end_x - origin);
  result.y_leg_mm = glm::length(end_y - origin);
  result.corner_angle_deg = AngleDeg(end_x - origin, end_y - origin);
  if (estimate_scale) {
    result.scale = (spec.x_leg_mm + spec.y_leg_mm) / (result.x_leg_mm + result.y_leg_mm);
  }
  const double x_leg = result.x_leg_mm * result.scale, y_leg = result.y_leg_mm * result.scale;
  if (best_error > spec.max_angle_error_deg) {
    result.reasons.push_back(StrCat("the L-frame's corner measures ", result.corner_angle_deg,
                                    " deg, not 90: check that the three markers are the L-frame's and that "
                                    "it lies flat and unbent"));
  }
  if (std::abs(x_leg - spec.x_leg_mm) > spec.leg_tolerance_mm ||
      std::abs(y_leg - spec.y_leg_mm) > spec.leg_tolerance_mm) {
    result.reasons.push_back(StrCat("the L-frame's legs measure ", x_leg, " and ", y_leg, " mm but the spec says ",
                                    spec.x_leg_mm, " and ", spec.y_leg_mm,
                                    " mm: check the L-frame dimensions (x_leg_mm, y_leg_mm) or recalibrate"));
  }
  if (!result.reasons.empty()) return result;
  // Z = X x Y: up when the frame lies face up. The origin is on the floor under the corner.
  const Vec3d x_axis = end_x - origin, y_axis = end_y - origin;
  const Vec3d z_axis = glm::cross(x_axis, y_axis);
  const Rigid3 old_from_reference = FrameFromAxes(origin, x_axis, z_axis);
  result.world_from_rig = old_from_reference.Inverse();
  // The marker plane is marker_height above the floor: shift the origin down along Z (in the
  // scaled frame that is spec.marker_height_mm).
  result.world_from_rig.translation.z += spec.marker_height_mm / result.scale;
  result.ok = true;
  return result;
}

namespace {

// How far three points are from the L-frame's shape: angle error (deg) plus leg errors (mm), or,
// when the scale is unknown, plus the leg ratio error (scaled to be comparable).
double ShapeError(const std::array<Vec3d, 3>& p, const LFrameSpec& spec, bool scale_free) {
  double best = std::numeric_limits<double>::infinity();
  for (int corner = 0; corner < 3; ++corner) {
    const Vec3d a = p[(corner + 1) % 3] - p[corner], b = p[(corner + 2) % 3] - p[corner];
    const double angle_error = std::abs(AngleDeg(a, b) - 90.0);
    double la = glm::length(a), lb = glm::length(b);
    if ((la > lb) != (spec.x_leg_mm > spec.y_leg_mm)) std::swap(la, lb);
    const double leg_error = scale_free ? 1000.0 * std::abs(la / lb - spec.x_leg_mm / spec.y_leg_mm)
                                        : std::abs(la - spec.x_leg_mm) + std::abs(lb - spec.y_leg_mm);
    best = std::min(best, angle_error + leg_error);
  }
  return best;
}

}  // namespace

ReferenceFrameResult ReferenceFromLFrameObservations(const Rig& rig,
                                                     const std::vector<std::vector<std::vector<Vec2d>>>& blobs_px,
                                                     const LFrameSpec& spec, bool estimate_scale) {
  spec.Check();
  const StaticMarkers measured = MeasureStaticMarkers(rig, blobs_px, 3);
  std::vector<Vec3d> take_markers;
  for (const StaticCandidate& candidate : measured.candidates)
    if (candidate.confirmed) take_markers.push_back(candidate.position_mm);
  const auto upright = [&](ReferenceFrameResult result) {
    EnsureUpright(rig, take_markers, spec.marker_height_mm, result);
    return result;
  };
  if (measured.ok) return upright(ReferenceFromLFrame(measured.points_mm, spec, estimate_scale));
  const auto& c = measured.candidates;
  auto disjoint = [&](size_t i, size_t j) {
    for (const auto& v : c[i].views)
      for (const auto& w : c[j].views)
        if (v == w) return false;
    return true;
  };
  double best_error = std::numeric_limits<double>::infinity();
  std::array<Vec3d, 3> best{};
  for (size_t i = 0; i < c.size(); ++i)
    for (size_t j = i + 1; j < c.size(); ++j)
      for (size_t k = j + 1; k < c.size(); ++k) {
        if (!disjoint(i, j) || !disjoint(i, k) || !disjoint(j, k)) continue;
        const std::array<Vec3d, 3> p{c[i].position_mm, c[j].position_mm, c[k].position_mm};
        const double error = ShapeError(p, spec, estimate_scale);
        if (error < best_error) {
          best_error = error;
          best = p;
        }
      }
  if (!std::isfinite(best_error)) {
    ReferenceFrameResult result;
    result.reasons = measured.reasons;
    if (result.reasons.empty())
      result.reasons.push_back("the rig found no three separate markers of the L-frame: make sure at least two "
                               "cameras see all three markers and nothing else");
    return result;
  }
  take_markers.insert(take_markers.end(), best.begin(), best.end());
  return upright(ReferenceFromLFrame({best[0], best[1], best[2]}, spec, estimate_scale));
}

void EnsureUpright(const Rig& rig, const std::vector<Vec3d>& take_markers_in_rig, double marker_height_mm,
                   ReferenceFrameResult& result, double tolerance_mm) {
  if (!result.ok) return;
  const auto refuse = [&](std::string reason) {
    result.ok = false;
    result.reasons.insert(result.reasons.begin(), std::move(reason));
  };
  if (!(std::abs(glm::determinant(result.world_from_rig.rotation) - 1.0) < 1e-6)) {
    refuse("the reference frame is mirrored (its axes are left-handed), which would turn the whole capture into "
           "its mirror image: redo the floor step with the L-frame (Z = X x Y)");
    return;
  }
  // Heights in the new world (mm): the scale applies after the transform (TransformRig).
  const auto height = [&](const Vec3d& in_rig) { return result.scale * (result.world_from_rig * in_rig).z; };
  size_t below = 0;
  for (const Camera& camera : rig.cameras()) below += height(camera.CenterInWorld()) <= 0.0;
  if (rig.size() > 0 && below == rig.size()) {
    // Turn over about X; the marker plane goes back up to marker_height above the floor.
    Rigid3 turn;
    turn.rotation = Mat3d(Vec3d(1.0, 0.0, 0.0), Vec3d(0.0, -1.0, 0.0), Vec3d(0.0, 0.0, -1.0));  // columns
    result.world_from_rig = turn * result.world_from_rig;
    result.world_from_rig.translation.z += 2.0 * marker_height_mm / result.scale;
    result.reasons.push_back(
        "warning: every camera was below the floor the L-frame gave, i.e. the L-frame was seen from below (lying face "
        "down, or its legs given swapped: seen from above, the Y leg must be 90 degrees counter-clockwise from the X "
        "leg): the frame was turned over, so Z points up to the cameras, X along the X leg and +Y "
        "away from the Y leg; if that is not the room's frame, swap --x-leg-mm and --y-leg-mm or turn the L-frame over");
  }
  for (const Camera& camera : rig.cameras()) {
    const double h = height(camera.CenterInWorld());
    if (h <= 0.0) {
      refuse(StrCat(camera.name, " is ", -h, " mm below the floor the L-frame gives while other cameras are above it: "
                    "lay the L-frame flat on the floor of the volume, below every camera"));
      return;
    }
  }
  double lowest = 0.0;
  size_t buried = 0;
  for (const Vec3d& m : take_markers_in_rig) {
    const double h = height(m);
    if (h < -tolerance_mm) {
      ++buried;
      lowest = std::min(lowest, h);
    }
  }
  if (buried > 0) {
    refuse(StrCat(buried, " marker(s) of the take are below the floor (the lowest ", -lowest,
                  " mm): lay the L-frame on the floor and give its marker height (--marker-height-mm), or remove "
                  "markers lying under it"));
  }
}

ReferenceFrameResult ReferenceFromFourPoints(const Vec3d& origin, const Vec3d& on_x, const Vec3d& on_y,
                                             const Vec3d& above, double origin_height_mm) {
  ReferenceFrameResult result;
  const Vec3d x_axis = on_x - origin, y_hint = on_y - origin, up = above - origin;
  if (glm::length(x_axis) < 1e-6 || glm::length(y_hint) < 1e-6) {
    result.reasons.push_back("the X or Y point coincides with the origin: show the marker at distinct points");
    return result;
  }
  const double angle = AngleDeg(x_axis, y_hint);
  if (angle < 20.0 || angle > 160.0) {
    result.reasons.push_back(StrCat("the X and Y points are nearly in line with the origin (", angle,
                                    " deg apart): show Y roughly at a right angle to X"));
    return result;
  }
  Vec3d z_axis = glm::cross(x_axis, y_hint);
  const double height = glm::dot(up, glm::normalize(z_axis));
  if (std::abs(height) < 0.05 * glm::length(x_axis)) {
    result.reasons.push_back(
        "the fourth point lies almost in the X-Y plane: show it clearly above the plane (e.g. 30 cm up)");
    return result;
  }
  if (height < 0) {
    // The user's Y point is on the -Y side of the right-handed frame with Z towards `above`.
    z_axis = -z_axis;
    result.reasons.push_back("warning: Y points away from the shown Y point, to keep the frame right-handed "
                             "with Z towards the fourth point");
  }
  result.x_leg_mm = glm::length(x_axis);
  result.y_leg_mm = glm::length(y_hint);
  result.corner_angle_deg = angle;
  result.world_from_rig = FrameFromAxes(origin, x_axis, z_axis).Inverse();
  result.world_from_rig.translation.z += origin_height_mm;
  result.ok = true;
  return result;
}

Rig TransformRig(const Rig& rig, const Rigid3& new_from_old, double scale) {
  IRMOCAP_THROW_CHECK(scale > 0 && std::isfinite(scale)) << "scale must be positive, got " << scale;
  std::vector<Camera> cameras = rig.cameras();
  const Rigid3 old_from_new = new_from_old.Inverse();
  for (Camera& camera : cameras) {
    // Scaling the old world by s: cam_from_world(s x) = R x + s t for the scaled camera.
    Rigid3 scaled = camera.cam_from_world;
    scaled.translation *= scale;
    Rigid3 scaled_old_from_new = old_from_new;
    scaled_old_from_new.translation *= scale;
    camera.cam_from_world = scaled * scaled_old_from_new;
  }
  return Rig(std::move(cameras));
}

}  // namespace irmocap
