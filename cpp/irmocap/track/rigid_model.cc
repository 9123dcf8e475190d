#include "irmocap/track/rigid_model.h"

#include <cmath>

#include "irmocap/util/check.h"

namespace irmocap {

void RigidModel::Check() const {
  IRMOCAP_THROW_CHECK(markers_mm.size() >= 3)
      << "model '" << name << "' has " << markers_mm.size() << " markers; a rigid model needs at least 3";
  for (const Vec3d& m : markers_mm) {
    IRMOCAP_THROW_CHECK(std::isfinite(m.x) && std::isfinite(m.y) && std::isfinite(m.z))
        << "model '" << name << "': marker positions must be finite";
  }
  IRMOCAP_THROW_CHECK(tolerance_mm > 0.0 && std::isfinite(tolerance_mm))
      << "model '" << name << "': tolerance_mm must be positive";
  IRMOCAP_THROW_CHECK(position_marker >= -1 && position_marker < static_cast<int>(markers_mm.size()))
      << "model '" << name << "': position_marker " << position_marker << " is not one of its "
      << markers_mm.size() << " markers (or -1 for the centroid)";
  IRMOCAP_THROW_CHECK(max_tilt_deg > 0.0 && max_tilt_deg <= 180.0)
      << "model '" << name << "': max_tilt_deg must be in (0, 180] (180 = any orientation)";
  if (!marker_names.empty()) {
    IRMOCAP_THROW_CHECK(marker_names.size() == markers_mm.size())
        << "model '" << name << "' has " << markers_mm.size() << " markers but " << marker_names.size()
        << " marker names; give every marker a name or none";
    for (size_t i = 0; i < marker_names.size(); ++i) {
      IRMOCAP_THROW_CHECK(!marker_names[i].empty()) << "model '" << name << "': marker " << i << " has an empty name";
      for (size_t j = 0; j < i; ++j) {
        IRMOCAP_THROW_CHECK(marker_names[i] != marker_names[j])
            << "model '" << name << "': two markers are called '" << marker_names[i] << "'";
      }
    }
  }
  IRMOCAP_THROW_CHECK(skin_drift_mm >= 0.0 && std::isfinite(skin_drift_mm))
      << "model '" << name << "': skin_drift_mm must be 0 (a rigid body) or a positive distance in mm";
  if (!marker_slack_mm.empty()) {
    IRMOCAP_THROW_CHECK(marker_slack_mm.size() == markers_mm.size())
        << "model '" << name << "': marker_slack_mm has " << marker_slack_mm.size() << " values for "
        << markers_mm.size() << " markers";
    for (double slack : marker_slack_mm) {
      IRMOCAP_THROW_CHECK(slack >= 0.0 && std::isfinite(slack))
          << "model '" << name << "': a marker slack must be 0 (rigid) or a positive radius in mm";
    }
  }
  IRMOCAP_THROW_CHECK(NumRigid() >= 3) << "model '" << name << "' has " << NumRigid()
                                      << " rigid markers; recognition needs at least 3 (loose markers do not count)";
  // Not collinear (rigid markers): some marker lies off the line through two others.
  double best = 0.0;
  for (size_t i = 0; i < markers_mm.size(); ++i)
    for (size_t j = i + 1; j < markers_mm.size(); ++j)
      for (size_t k = j + 1; k < markers_mm.size(); ++k)
        if (IsRigid(i) && IsRigid(j) && IsRigid(k))
        best = std::max(best, glm::length(glm::cross(markers_mm[j] - markers_mm[i], markers_mm[k] - markers_mm[i])));
  IRMOCAP_THROW_CHECK(best > tolerance_mm * tolerance_mm)
      << "model '" << name << "': its markers are (nearly) collinear, so its rotation cannot be found";
}

size_t RigidModel::NumRigid() const {
  size_t rigid = 0;
  for (size_t i = 0; i < markers_mm.size(); ++i) rigid += IsRigid(i);
  return rigid;
}

int RigidModel::MarkerIndex(const std::string& marker_name) const {
  for (size_t i = 0; i < marker_names.size(); ++i)
    if (marker_names[i] == marker_name) return static_cast<int>(i);
  return -1;
}

std::string RigidModel::MarkerName(size_t index) const {
  return index < marker_names.size() ? marker_names[index] : "#" + std::to_string(index);
}

}  // namespace irmocap
