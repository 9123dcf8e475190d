#pragma once
// Rigs in the thesis' layout for the simulator, tests and benchmarks (SYSTEM.md §1).
#include <array>
#include <cstdint>
#include <vector>

#include "irmocap/camera/rig.h"

namespace irmocap {

struct ThesisRigOptions {
  double focal_px = 620.0;
  double baseline_mm = 1600.0;   // two cameras: distance between them
  double distance_mm = 3500.0;   // cameras stand this far in front of the target (along +X)
  double height_mm = 1300.0;
  Vec3d target_mm{0.0, 0.0, 1000.0};  // every camera looks at it
  int width = 640;
  int height = 480;
  std::array<double, 5> distortion{};
};

// `num_cameras` cameras in front of the volume (world Z up), facing -X towards the target.
// Two cameras give the thesis' pair: nearly parallel, side by side, the actor facing them.
// More cameras spread over a 3 m wide arc at two heights (1.0 m and 1.8 m by default).
Rig ThesisRig(int num_cameras, const ThesisRigOptions& options = {});

// `count` markers uniformly in a cube of half size `half_size_mm` around `center_mm` (the
// thesis volume's centre by default): a reproducible random scene for tests and benchmarks.
std::vector<Vec3d> RandomMarkersInVolume(int count, uint64_t seed, double half_size_mm = 700.0,
                                         const Vec3d& center_mm = Vec3d(0.0, 0.0, 1000.0));

}  // namespace irmocap
