#include "irmocap/calibrate/wand_simulation.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "irmocap/util/check.h"

namespace irmocap {

void WandSimulationOptions::Check() const {
  IRMOCAP_THROW_CHECK(num_frames > 0) << "num_frames must be > 0, got " << num_frames;
  IRMOCAP_THROW_CHECK(wand_length_mm >= 0.0) << "wand_length_mm must be >= 0, got " << wand_length_mm;
  IRMOCAP_THROW_CHECK(noise_px >= 0.0) << "noise_px must be >= 0, got " << noise_px;
  IRMOCAP_THROW_CHECK(drop_probability >= 0.0 && drop_probability < 1.0)
      << "drop_probability must be in [0, 1), got " << drop_probability;
  IRMOCAP_THROW_CHECK(volume_half_size_mm.x > 0 && volume_half_size_mm.y > 0 && volume_half_size_mm.z > 0)
      << "volume_half_size_mm must be positive";
  const double* r = restricted_region;
  IRMOCAP_THROW_CHECK(r[0] >= 0 && r[1] >= 0 && r[2] <= 1 && r[3] <= 1 && r[0] < r[2] && r[1] < r[3])
      << "restricted_region must be x0 < x1, y0 < y1 inside [0, 1]";
}

std::vector<std::vector<Vec3d>> SimulateWandMotion(const WandSimulationOptions& options) {
  options.Check();
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  // Centre: per axis a triangle wave (uniform over the box, so the wand reaches its corners as
  // often as its middle) with a random frequency and phase, smoothed by a small sine.
  double freq[3], phase[3], wobble_freq[3], wobble_phase[3];
  for (int axis = 0; axis < 3; ++axis) {
    freq[axis] = 2.3 + 2.9 * uniform(rng) + 1.7 * axis;  // cycles per session, different per axis
    phase[axis] = 2.0 * std::numbers::pi * uniform(rng);
    wobble_freq[axis] = 7.0 + 5.0 * uniform(rng);
    wobble_phase[axis] = 2.0 * std::numbers::pi * uniform(rng);
  }
  // Direction: spherical angles that drift through all orientations.
  const double azimuth_cycles = 2.0 + 2.0 * uniform(rng), azimuth_phase = 2.0 * std::numbers::pi * uniform(rng);
  const double elevation_cycles = 1.5 + 1.5 * uniform(rng), elevation_phase = 2.0 * std::numbers::pi * uniform(rng);
  std::vector<std::vector<Vec3d>> markers(options.num_frames);
  const double half = options.wand_length_mm / 2.0;
  for (int f = 0; f < options.num_frames; ++f) {
    const double s = static_cast<double>(f) / options.num_frames;  // 0..1 over the session
    Vec3d center = options.volume_center_mm;
    for (int axis = 0; axis < 3; ++axis) {
      const double triangle =
          (2.0 / std::numbers::pi) * std::asin(std::sin(2.0 * std::numbers::pi * freq[axis] * s + phase[axis]));
      const double wobble = std::sin(2.0 * std::numbers::pi * wobble_freq[axis] * s + wobble_phase[axis]);
      center[axis] += options.volume_half_size_mm[axis] * (0.9 * triangle + 0.1 * wobble);
    }
    if (options.wand_length_mm <= 0.0) {
      markers[f] = {center};
      continue;
    }
    const double azimuth = 2.0 * std::numbers::pi * azimuth_cycles * s + azimuth_phase;
    const double elevation = 1.2 * std::sin(2.0 * std::numbers::pi * elevation_cycles * s + elevation_phase);
    const Vec3d direction(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                          std::sin(elevation));
    markers[f] = {center - half * direction, center + half * direction};
  }
  return markers;
}

WandRecording ObserveMarkers(const Rig& rig, const std::vector<std::vector<Vec3d>>& markers_in_world,
                             const WandSimulationOptions& options) {
  options.Check();
  WandRecording recording;
  recording.wand_length_mm = options.wand_length_mm;
  for (const Camera& camera : rig.cameras()) {
    recording.camera_names.push_back(camera.name);
    recording.intrinsics.push_back(camera.model);
    recording.intrinsics_sources.push_back(camera.intrinsics_source);
  }
  // A separate stream from the motion's, so noise changes do not change the path.
  std::mt19937_64 rng(options.seed * 0x9E3779B97F4A7C15ull + 17);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  recording.frames.resize(markers_in_world.size());
  for (size_t f = 0; f < markers_in_world.size(); ++f) {
    WandFrame& frame = recording.frames[f];
    frame.frame_index = f;
    frame.blobs_px.resize(rig.size());
    for (size_t c = 0; c < rig.size(); ++c) {
      const Camera& camera = rig[c];
      for (const Vec3d& marker : markers_in_world[f]) {
        // Draw every random number whether or not the marker is seen: visibility does not shift
        // the noise of later samples.
        const double nx = noise(rng), ny = noise(rng), drop = uniform(rng);
        if (!std::isfinite(marker.x) || camera.DepthOf(marker) <= 0.0) continue;
        const Vec2d pixel = camera.ProjectWorld(marker);
        if (!camera.model.InImage(pixel, 2.0)) continue;
        if (drop < options.drop_probability) continue;
        if (static_cast<int>(c) == options.restricted_camera) {
          const double* r = options.restricted_region;
          const double u = (pixel.x + 0.5) / camera.model.width, v = (pixel.y + 0.5) / camera.model.height;
          if (u < r[0] || u >= r[2] || v < r[1] || v >= r[3]) continue;
        }
        frame.blobs_px[c].push_back(pixel + options.noise_px * Vec2d(nx, ny));
      }
      // The detector reports blobs in image order, not by wand end.
      if (frame.blobs_px[c].size() == 2 && uniform(rng) < 0.5) std::swap(frame.blobs_px[c][0], frame.blobs_px[c][1]);
    }
  }
  return recording;
}

SimulatedWandSession SimulateWandSession(const Rig& rig, const WandSimulationOptions& options) {
  SimulatedWandSession session;
  session.markers_in_world = SimulateWandMotion(options);
  session.recording = ObserveMarkers(rig, session.markers_in_world, options);
  return session;
}

}  // namespace irmocap
