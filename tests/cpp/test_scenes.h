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

namespace irmocap::testing {

// `n` VGA cameras on an arc 3.5 m in front of a volume centred at (0, 0, 1000) mm (Z up),
// all looking at its centre; n = 2 gives the thesis' nearly parallel pair (baseline 1.6 m).
inline Rig ThesisRig(int n, double focal_px = 620.0, double baseline_mm = 1600.0) {
  std::vector<Camera> cameras;
  const Vec3d target(0.0, 0.0, 1000.0);
  for (int i = 0; i < n; ++i) {
    const double spread = n == 1 ? 0.0 : (static_cast<double>(i) / (n - 1) - 0.5);
    const double y = spread * (n <= 2 ? baseline_mm : 3000.0);
    const double z = 1300.0 + (n > 2 ? 500.0 * ((i % 2) ? 1.0 : -0.6) : 0.0);
    const double x = 3500.0 - (n > 2 ? std::abs(spread) * 1200.0 : 0.0);
    Camera camera;
    camera.name = "cam" + std::to_string(i);
    camera.model = CameraModel{640, 480, focal_px, focal_px, 319.5, 239.5, {}};
    camera.cam_from_world = Rigid3::LookAt(Vec3d(x, y, z), target, Vec3d(0, 0, 1));
    cameras.push_back(camera);
  }
  return Rig(std::move(cameras));
}

// `count` markers uniformly in a box around the volume centre (mm).
inline std::vector<Vec3d> RandomMarkers(int count, uint64_t seed, double half_size_mm = 700.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-half_size_mm, half_size_mm);
  std::vector<Vec3d> markers;
  for (int i = 0; i < count; ++i) markers.push_back(Vec3d(u(rng), u(rng), 1000.0 + u(rng)));
  return markers;
}

inline std::filesystem::path TempFolder(const std::string& name) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("irmocap_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(path);
  std::filesystem::create_directories(path);
  return path;
}

}  // namespace irmocap::testing
