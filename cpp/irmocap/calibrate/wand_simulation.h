#pragma once
// Simulated calibration sessions with a known rig: a wand (or a single marker) waved through
// the volume, and an L-frame lying on the floor. Tests and benchmarks calibrate from these and
// compare with the truth. Deterministic for a given seed.
#include <cstdint>
#include <vector>

#include "irmocap/calibrate/reference_frame.h"
#include "irmocap/calibrate/wand_recording.h"
#include "irmocap/camera/rig.h"

namespace irmocap {

struct WandSimulationOptions {
  int num_frames = 300;
  double wand_length_mm = 500.0;  // 0 = a single marker
  Vec3d volume_center_mm{0.0, 0.0, 1000.0};
  Vec3d volume_half_size_mm{700.0, 700.0, 700.0};  // the wand centre stays inside this box
  double noise_px = 0.1;            // Gaussian centroid noise per axis
  double drop_probability = 0.0;    // each marker in each camera and frame, independently
  // Camera `restricted_camera` (-1: none) sees markers only inside the image rectangle
  // [x0, x1) x [y0, y1) given as fractions of its width and height: a camera that sees little.
  int restricted_camera = -1;
  double restricted_region[4] = {0.0, 0.0, 1.0, 1.0};  // x0, y0, x1, y1
  uint64_t seed = 1;
  void Check() const;
};

struct SimulatedWandSession {
  WandRecording recording;                          // what the cameras saw (blob order shuffled)
  std::vector<std::vector<Vec3d>> markers_in_world;  // [frame][wand end], the truth
};

// The wand's 3D motion only: [frame][end] (one end for a single marker). The centre follows a
// smooth random path through the box; the wand turns smoothly through all directions.
std::vector<std::vector<Vec3d>> SimulateWandMotion(const WandSimulationOptions& options);

// Projects `markers_in_world` into every camera of `rig` with its distortion, adds noise, drops
// markers and applies the restricted region. A marker behind a camera or outside its image is
// not seen. Camera names and intrinsics are copied from the rig.
WandRecording ObserveMarkers(const Rig& rig, const std::vector<std::vector<Vec3d>>& markers_in_world,
                             const WandSimulationOptions& options);

SimulatedWandSession SimulateWandSession(const Rig& rig, const WandSimulationOptions& options);

}  // namespace irmocap
