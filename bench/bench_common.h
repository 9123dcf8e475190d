#pragma once
// Shared helpers of the irmocap benchmarks: timing statistics, rigs, marker scenes.
// Plain C++ (no benchmark framework): std::chrono::steady_clock, warm-up, many repetitions.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/geometry/rigid3.h"
#include "irmocap/camera/thesis_rig.h"

namespace irmocap::bench {

inline int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct Summary {
  double median = 0.0, p90 = 0.0, min = 0.0, mean = 0.0;
  size_t n = 0;
};

// Quantiles by the nearest-rank rule on a copy of `samples`.
inline Summary Summarize(std::vector<double> samples) {
  Summary s;
  if (samples.empty()) return s;
  std::sort(samples.begin(), samples.end());
  auto rank = [&](double q) {
    const size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(samples.size())));
    return samples[std::min(samples.size() - 1, k == 0 ? 0 : k - 1)];
  };
  s.n = samples.size();
  s.median = rank(0.5);
  s.p90 = rank(0.9);
  s.min = samples.front();
  double sum = 0.0;
  for (double v : samples) sum += v;
  s.mean = sum / static_cast<double>(samples.size());
  return s;
}

// Prevents the optimiser from discarding a result.
template <class T>
inline void DoNotOptimize(const T& value) {
  asm volatile("" : : "r,m"(value) : "memory");
}

// Times `fn()` (one call = one sample) after `warmup` untimed calls, for at least
// `min_reps` calls and at least `min_seconds`; returns the per-call samples in microseconds.
template <class Fn>
std::vector<double> TimeCalls(Fn&& fn, int warmup, int min_reps, double min_seconds, int max_reps = 1000000) {
  for (int i = 0; i < warmup; ++i) fn();
  std::vector<double> us;
  us.reserve(static_cast<size_t>(min_reps));
  const int64_t start = NowNs();
  for (int i = 0; i < max_reps; ++i) {
    const int64_t t0 = NowNs();
    fn();
    const int64_t t1 = NowNs();
    us.push_back(static_cast<double>(t1 - t0) * 1e-3);
    if (i + 1 >= min_reps && static_cast<double>(t1 - start) * 1e-9 >= min_seconds) break;
  }
  return us;
}

// "--quick" on the command line: fewer repetitions (smoke runs).
inline bool HasFlag(int argc, char** argv, const char* flag) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], flag) == 0) return true;
  return false;
}
inline const char* FlagValue(int argc, char** argv, const char* flag, const char* fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], flag) == 0) return argv[i + 1];
  return fallback;
}

// One camera `distance_mm` in front of the volume centre (0, 0, 1000) mm, looking at it (Z up).
inline Camera BenchCamera(const std::string& name, int width, int height, double focal_px, double distance_mm) {
  Camera camera;
  camera.name = name;
  camera.model = CameraModel{width, height, focal_px, focal_px, 0.5 * (width - 1), 0.5 * (height - 1), {}};
  camera.cam_from_world = Rigid3::LookAt(Vec3d(distance_mm, 0.0, 1000.0), Vec3d(0.0, 0.0, 1000.0), Vec3d(0, 0, 1));
  return camera;
}

// The thesis layout (irmocap::ThesisRig), VGA unless told.
inline Rig ArcRig(int n, double focal_px = 620.0, int width = 640, int height = 480) {
  ThesisRigOptions options;
  options.focal_px = focal_px;
  options.width = width;
  options.height = height;
  return ThesisRig(n, options);
}

// `count` markers uniformly in a box around the volume centre (mm).
inline std::vector<Vec3d> RandomMarkers(int count, uint64_t seed, double half_size_mm = 700.0) {
  return RandomMarkersInVolume(count, seed, half_size_mm);
}

// `count` markers that one camera sees well separated: pixel positions uniform in the image
// (`margin_px` from the border), at least `min_distance_px` apart (centre to centre, dart
// throwing), depth uniform in [depth_min, depth_max] mm; back-projected into the world.
inline std::vector<Vec3d> SeparatedMarkers(const Camera& camera, int count, uint64_t seed, double min_distance_px,
                                           double margin_px = 8.0, double depth_min_mm = 3000.0,
                                           double depth_max_mm = 4000.0) {
  std::mt19937_64 rng(seed);
  const CameraModel& m = camera.model;
  std::uniform_real_distribution<double> ux(margin_px, m.width - 1 - margin_px), uy(margin_px, m.height - 1 - margin_px);
  std::uniform_real_distribution<double> ud(depth_min_mm, depth_max_mm);
  std::vector<Vec2d> pixels;
  std::vector<Vec3d> markers;
  const Rigid3 world_from_cam = camera.cam_from_world.Inverse();
  for (int attempt = 0; attempt < 200000 && static_cast<int>(markers.size()) < count; ++attempt) {
    const Vec2d p(ux(rng), uy(rng));
    bool ok = true;
    for (const Vec2d& q : pixels)
      if (glm::length(p - q) < min_distance_px) {
        ok = false;
        break;
      }
    if (!ok) continue;
    const double depth = ud(rng);
    pixels.push_back(p);
    const Vec3d in_cam((p.x - m.cx) / m.fx * depth, (p.y - m.cy) / m.fy * depth, depth);
    markers.push_back(world_from_cam * in_cam);
  }
  if (static_cast<int>(markers.size()) < count) {
    std::fprintf(stderr, "SeparatedMarkers: only %zu of %d markers fit\n", markers.size(), count);
  }
  return markers;
}

}  // namespace irmocap::bench
