#pragma once
// models.toml (ARCHITECTURE.md): the rigid models of a session.
//   format = "irmocap.models/1"
//   [[model]]
//   name = "head"
//   tolerance_mm = 5.0
//   position = "centroid"        # or the name (or index) of the marker that is the model's position
//   max_tilt_deg = 90.0          # optional, default 180 (any orientation)
//   skin_drift_mm = 36.0         # optional, default 0 (a rigid body): markers on skin (RigidModel)
//   [[model.marker]]
//   name = "LFHD"                # optional (all or none)
//   position_mm = [x, y, z]      # in the model's frame
//   slack_mm = 0.0               # optional: > 0 = a loose marker
#include <filesystem>
#include <vector>

#include "irmocap/track/rigid_model.h"

namespace irmocap {

// Throws FileError naming the file, the model and the key; unknown keys warn.
std::vector<RigidModel> LoadModels(const std::filesystem::path& path);
// Atomic (temporary file + rename). Throws std::invalid_argument for an invalid model.
void SaveModels(const std::filesystem::path& path, const std::vector<RigidModel>& models);
std::string ModelsToToml(const std::vector<RigidModel>& models);

}  // namespace irmocap
