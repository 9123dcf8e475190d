#include "irmocap/track/model_teaching.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "irmocap/geometry/rigid_fit.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

double Distance(const RigidModel& m, size_t a, size_t b) { return glm::length(m.markers_mm[a] - m.markers_mm[b]); }

std::vector<size_t> RigidMarkers(const RigidModel& m) {
  std::vector<size_t> out;
  for (size_t i = 0; i < m.markers_mm.size(); ++i)
    if (m.IsRigid(i)) out.push_back(i);
  return out;
}

// Poses of `model` that put >= 3 of its rigid markers onto rigid markers of `target` (within the
// larger tolerance). Calls found(pose, assignment) with assignment[i] = target marker or -1.
template <typename Found>
void ForEachFit(const RigidModel& model, const RigidModel& target, double tol, Found found) {
  const std::vector<size_t> a = RigidMarkers(model), b = RigidMarkers(target);
  for (size_t i : a)
    for (size_t j : a) {
      if (j <= i) continue;
      for (size_t k : a) {
        if (k <= j) continue;
        for (size_t p : b)
          for (size_t q : b) {
            if (q == p || std::abs(Distance(target, p, q) - Distance(model, i, j)) > tol) continue;
            for (size_t r : b) {
              if (r == p || r == q) continue;
              if (std::abs(Distance(target, p, r) - Distance(model, i, k)) > tol ||
                  std::abs(Distance(target, q, r) - Distance(model, j, k)) > tol)
                continue;
              const Vec3d source[3] = {model.markers_mm[i], model.markers_mm[j], model.markers_mm[k]};
              const Vec3d dest[3] = {target.markers_mm[p], target.markers_mm[q], target.markers_mm[r]};
              const auto fit = FitRigid(source, dest);
              if (!fit || fit->rms_error_mm > tol) continue;
              std::vector<int> assignment(model.markers_mm.size(), -1);
              std::vector<bool> taken(target.markers_mm.size(), false);
              for (size_t m : a) {
                const Vec3d at = fit->target_from_source * model.markers_mm[m];
                double best = tol;
                for (size_t t : b) {
                  const double d = glm::length(target.markers_mm[t] - at);
                  if (!taken[t] && d <= best) {
                    best = d;
                    assignment[m] = static_cast<int>(t);
                  }
                }
                if (assignment[m] >= 0) taken[static_cast<size_t>(assignment[m])] = true;
              }
              if (!found(fit->target_from_source, assignment)) return;
            }
          }
      }
    }
}

std::string Mapping(const RigidModel& model, const RigidModel& target, const std::vector<int>& assignment) {
  std::ostringstream out;
  bool first = true;
  for (size_t m = 0; m < assignment.size(); ++m) {
    if (assignment[m] < 0) continue;
    out << (first ? "" : ", ") << model.MarkerName(m) << "->" << target.MarkerName(static_cast<size_t>(assignment[m]));
    first = false;
  }
  return out.str();
}

// The pairs of distances that make the mapping possible ("LASI-LPSI 190.4 ~ RASI-RPSI 190.3").
std::string CollidingDistances(const RigidModel& model, const RigidModel& target, const std::vector<int>& assignment) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(1);
  int shown = 0;
  for (size_t i = 0; i < assignment.size() && shown < 4; ++i)
    for (size_t j = i + 1; j < assignment.size() && shown < 4; ++j) {
      if (assignment[i] < 0 || assignment[j] < 0) continue;
      const auto ti = static_cast<size_t>(assignment[i]), tj = static_cast<size_t>(assignment[j]);
      if (&model == &target && ((ti == i && tj == j) || (ti == j && tj == i))) continue;  // the same pair
      out << (shown ? "; " : "") << model.MarkerName(i) << "-" << model.MarkerName(j) << " " << Distance(model, i, j)
          << " ~ " << target.MarkerName(ti) << "-" << target.MarkerName(tj) << " " << Distance(target, ti, tj);
      ++shown;
    }
  return out.str();
}

}  // namespace

Rigid3 FrameFromMarkers(const Vec3d& origin, const Vec3d& x_toward, const Vec3d& xy_plane) {
  const Vec3d x_axis = x_toward - origin;
  const Vec3d in_plane = xy_plane - origin;
  const double lx = glm::length(x_axis);
  IRMOCAP_THROW_CHECK(lx > 1e-6) << "FrameFromMarkers: the X marker coincides with the origin";
  const Vec3d x = x_axis / lx;
  Vec3d y = in_plane - x * glm::dot(in_plane, x);
  const double ly = glm::length(y);
  IRMOCAP_THROW_CHECK(ly > 1e-3 * std::max(1.0, glm::length(in_plane)))
      << "FrameFromMarkers: the three points are (nearly) collinear; choose a plane marker off the X axis";
  y /= ly;
  return Rigid3{Mat3d(x, y, glm::cross(x, y)), origin};
}

RigidModel TeachModel(std::string name, std::span<const Vec3d> markers_in_world, const Rigid3& world_from_model,
                      std::vector<std::string> marker_names, const TeachOptions& options) {
  RigidModel model;
  model.name = std::move(name);
  const Rigid3 model_from_world = world_from_model.Inverse();
  for (const Vec3d& p : markers_in_world) model.markers_mm.push_back(model_from_world * p);
  model.marker_names = std::move(marker_names);
  model.tolerance_mm = options.tolerance_mm;
  model.position_marker = options.position_marker;
  model.max_tilt_deg = options.max_tilt_deg;
  model.marker_slack_mm = options.marker_slack_mm;
  model.skin_drift_mm = options.skin_drift_mm;
  model.Check();
  return model;
}

void AddMarker(RigidModel* model, const Rigid3& world_from_model, const Vec3d& marker_in_world,
               const std::string& marker_name, double slack_mm) {
  IRMOCAP_THROW_CHECK(model->marker_names.empty() || !marker_name.empty())
      << "AddMarker: model '" << model->name << "' names its markers; give the new one a name";
  RigidModel grown = *model;
  grown.markers_mm.push_back(world_from_model.Inverse() * marker_in_world);
  if (!grown.marker_names.empty() || (!marker_name.empty() && model->markers_mm.empty())) {
    grown.marker_names.push_back(marker_name);
  }
  if (!grown.marker_slack_mm.empty() || slack_mm > 0.0) {
    grown.marker_slack_mm.resize(model->markers_mm.size(), 0.0);
    grown.marker_slack_mm.push_back(slack_mm);
  }
  grown.Check();  // a duplicate name or a bad value leaves the model as it was
  *model = std::move(grown);
}

std::vector<std::string> CheckDistinct(const RigidModel& model, std::span<const RigidModel> others) {
  model.Check();
  std::vector<std::string> problems;
  const int rigid = static_cast<int>(model.NumRigid());
  std::ostringstream out;
  out << std::fixed << std::setprecision(0);
  // Symmetry: the model onto itself, turned.
  bool reported = false;
  ForEachFit(model, model, model.tolerance_mm, [&](const Rigid3& pose, const std::vector<int>& assignment) {
    const double angle = RotationAngleDeg(pose.rotation);
    int matched = 0;
    bool identity = true;
    for (size_t m = 0; m < assignment.size(); ++m) {
      if (assignment[m] < 0) continue;
      ++matched;
      identity &= assignment[m] == static_cast<int>(m);
    }
    if (identity || angle < 1.0) return true;
    // All markers, or (for 5 and more) all but one: with 4 markers, "all but one" would be any
    // isosceles triangle among them, which tracking handles.
    if (matched < rigid && (rigid < 5 || matched < rigid - 1)) return true;
    std::ostringstream message;
    message << std::fixed << std::setprecision(0) << "model '" << model.name << "' is "
            << (matched == rigid ? "symmetric" : "nearly symmetric") << ": turned by " << angle << " degrees, "
            << (matched == rigid ? "all" : "all but one of") << " its markers fit within " << model.tolerance_mm
            << " mm (" << Mapping(model, model, assignment) << "; " << CollidingDistances(model, model, assignment)
            << "). It may be found turned" << (matched == rigid ? "" : " when a marker is hidden")
            << ": move a marker a few mm to break the symmetry, or limit its orientation (max_tilt_deg)";
    problems.push_back(message.str());
    reported = true;
    return false;  // one message is enough
  });
  (void)reported;
  // Similarity with the other models.
  for (const RigidModel& other : others) {
    if (&other == &model) continue;
    const double tol = std::max(model.tolerance_mm, other.tolerance_mm);
    ForEachFit(model, other, tol, [&](const Rigid3&, const std::vector<int>& assignment) {
      const int matched = static_cast<int>(std::count_if(assignment.begin(), assignment.end(), [](int a) { return a >= 0; }));
      std::ostringstream message;
      message << std::fixed << std::setprecision(1) << "model '" << model.name << "' "
              << (matched == rigid ? "fits entirely inside" : "shares " + std::to_string(matched) + " markers with")
              << " model '" << other.name << "' within " << tol << " mm (" << Mapping(model, other, assignment) << "; "
              << CollidingDistances(model, other, assignment) << "): "
              << (matched == rigid ? "the other model's markers would be recognized as this one"
                                   : "with markers hidden one may be taken for the other")
              << "; models must differ by several mm in their distances";
      problems.push_back(message.str());
      return false;
    });
  }
  return problems;
}

}  // namespace irmocap
