#pragma once
// The ring of wand_ring_test (and bench/wand_ring_bench.cc): 12 inward-looking cameras, each
// seeing the wand only while it is waved in front of it, so a camera shares the wand only with its
// neighbours. Header only, no test framework.
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "irmocap/calibrate/wand_simulation.h"
#include "irmocap/camera/rig.h"

namespace irmocap::testing {

constexpr int kRingCameras = 12;
constexpr double kRingStepRad = 2.0 * std::numbers::pi / kRingCameras;

// Cameras 3 m out and 2.2 m up, each looking at the wand's path (1.3 m from the centre, 1 m up)
// straight in front of it; VGA with barrel distortion.
inline Rig Ring(double focal_px) {
  std::vector<Camera> cameras;
  for (int i = 0; i < kRingCameras; ++i) {
    const double a = i * kRingStepRad;
    Camera c;
    c.name = "ring" + std::to_string(i);
    c.model = CameraModel{640, 480, focal_px * (1.0 + 0.01 * std::sin(1.7 * i)), 0.0, 319.5 + 4.0 * std::sin(i),
                          239.5 + 3.0 * std::cos(i), {-0.18, 0.05, 0.0, 0.0, 0.0}};
    c.model.fy = c.model.fx;
    c.cam_from_world = Rigid3::LookAt(Vec3d(3000.0 * std::cos(a), 3000.0 * std::sin(a), 2200.0),
                                      Vec3d(1300.0 * std::cos(a), 1300.0 * std::sin(a), 1000.0), Vec3d(0, 0, 1));
    cameras.push_back(c);
  }
  return Rig(std::move(cameras));
}

// The wand walked twice round the path, waved through a 0.9 x 0.9 x 1.1 m box that travels with
// it; a camera sees it only while its centre is less than `sectors` camera steps (30 degrees)
// away round the ring: just under 1, at most the two cameras either side of it see a frame; just
// under 1.5, at most three neighbours. `noise_seed` draws the centroid noise (the path is seed 11's).
inline SimulatedWandSession RingWave(const Rig& truth, int frames, double sectors, uint64_t noise_seed = 11) {
  WandSimulationOptions options;
  options.num_frames = frames;
  options.volume_center_mm = Vec3d(0.0);
  options.volume_half_size_mm = Vec3d(450.0, 450.0, 550.0);
  options.seed = 11;
  SimulatedWandSession session;
  session.markers_in_world = SimulateWandMotion(options);
  std::vector<double> angle(frames);
  for (int f = 0; f < frames; ++f) {
    angle[f] = 2.0 * 2.0 * std::numbers::pi * f / frames;
    const Vec3d on_path(1300.0 * std::cos(angle[f]), 1300.0 * std::sin(angle[f]), 1000.0);
    for (Vec3d& end : session.markers_in_world[f]) end += on_path;
  }
  options.seed = noise_seed;
  session.recording = ObserveMarkers(truth, session.markers_in_world, options);
  for (int f = 0; f < frames; ++f) {
    for (int c = 0; c < kRingCameras; ++c) {
      const double d = std::remainder(angle[f] - c * kRingStepRad, 2.0 * std::numbers::pi);
      if (std::abs(d) >= sectors * kRingStepRad) session.recording.frames[f].blobs_px[c].clear();
    }
  }
  return session;
}

// The recording with the lens' nominal values instead of the truth's: every focal length 10 %
// off (alternately long and short), the principal point at the image centre, no distortion.
inline WandRecording WithNominalIntrinsics(WandRecording recording) {
  for (size_t c = 0; c < recording.intrinsics.size(); ++c) {
    CameraModel& m = recording.intrinsics[c];
    m.fx = m.fy = m.fx * (c % 2 == 0 ? 1.10 : 0.90);
    m.cx = 319.5;
    m.cy = 239.5;
    m.distortion = {};
  }
  return recording;
}

}  // namespace irmocap::testing
