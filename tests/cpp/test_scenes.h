#pragma once
// Shared fixtures for the C++ tests: rigs in the thesis layout and random marker scenes.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/geometry/rigid3.h"
#include "irmocap/camera/thesis_rig.h"
#include "test_temp.h"

namespace irmocap::testing {

// The thesis layout (irmocap::ThesisRig): n = 2 gives the nearly parallel pair, baseline 1.6 m.
inline Rig ThesisRig(int n, double focal_px = 620.0, double baseline_mm = 1600.0) {
  ThesisRigOptions options;
  options.focal_px = focal_px;
  options.baseline_mm = baseline_mm;
  return irmocap::ThesisRig(n, options);
}

// `count` markers uniformly in a box around the volume centre (mm).
inline std::vector<Vec3d> RandomMarkers(int count, uint64_t seed, double half_size_mm = 700.0) {
  return RandomMarkersInVolume(count, seed, half_size_mm);
}

inline std::filesystem::path TempFolder(const std::string& name) {
  return FreshTestFolder(name);
}

}  // namespace irmocap::testing
