#pragma once
// A studio rig for the simulator: cameras on a ring around the capture volume, mounted high and
// looking down at its centre, the way professional systems are set up. Used by the calibration
// tests and benchmarks, where the cameras' views must converge for the volume to be measured
// from several directions (the thesis' near-parallel pair, thesis_rig.h, sees depth poorly).
#include "irmocap/camera/rig.h"

namespace irmocap {

struct RingRigOptions {
  double radius_mm = 2500.0;           // horizontal distance of each camera from the target
  double height_mm = 2200.0;           // mounting height
  Vec3d target_mm{0.0, 0.0, 1000.0};   // every camera looks at it
  // Angle between neighbouring cameras; 0 = spread evenly around the full circle
  // (two cameras: 90 degrees apart).
  double step_deg = 0.0;
  double focal_px = 620.0;
  int width = 640;
  int height = 480;
  std::array<double, 5> distortion{};
};

Rig RingRig(int num_cameras, const RingRigOptions& options = {});

}  // namespace irmocap
