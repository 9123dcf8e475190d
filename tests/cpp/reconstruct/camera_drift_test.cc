#include "irmocap/reconstruct/camera_drift.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "alloc_counter.h"
#include "irmocap/camera/ring_rig.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

constexpr double kFps = 100.0;
constexpr double kPi = 3.14159265358979323846;

// `camera` with its centre moved by `shift_mm` (world) and turned by `turn_deg` about `axis`
// (world): what a bump does to it.
Camera Moved(Camera camera, const Vec3d& shift_mm, double turn_deg, const Vec3d& axis) {
  const Vec3d centre = camera.CenterInWorld() + shift_mm;
  const Mat3d turn = Rigid3::RotationFromAxisAngle(glm::normalize(axis) * (turn_deg * kPi / 180.0));
  camera.cam_from_world.rotation = camera.cam_from_world.rotation * glm::transpose(turn);
  camera.cam_from_world.translation = -(camera.cam_from_world.rotation * centre);
  return camera;
}

struct TakeResult {
  std::vector<DriftFinding> findings;
  std::vector<double> finding_s;
  RigDriftStatus status;
};

// A take of `seconds` at 100 fps: 30 markers wandering in the volume, observed (ideal pixels,
// Gaussian noise) by `seen_by`'s cameras, reconstructed and watched with `rig`'s. From
// `move_at_s` on, camera `moved` of the observing rig is `moved_camera`.
// `camera_noise_px` (optional, one per camera): that camera's noise instead of noise_px.
TakeResult RunTake(const Rig& rig, double seconds, double noise_px, int moved = -1, double move_at_s = 0.0,
                   const Camera* moved_camera = nullptr, uint64_t seed = 3,
                   const std::vector<double>& camera_noise_px = {}, bool hide_one_view = false,
                   int moved2 = -1, const Camera* moved2_camera = nullptr) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::normal_distribution<double> unit(0.0, 1.0);
  Rig seen_by = rig;
  Reconstructor reconstructor(rig);
  CameraDriftMonitor monitor(rig);
  std::vector<Vec3d> markers = testing::RandomMarkers(30, seed, 700.0);
  std::vector<Vec3d> velocity(markers.size(), Vec3d(0.0));
  std::vector<std::vector<Vec2d>> points(rig.size());
  Reconstruction reconstruction;
  TakeResult result;
  const int frames = static_cast<int>(seconds * kFps);
  for (int f = 0; f < frames; ++f) {
    const double t_s = f / kFps;
    if (moved >= 0 && t_s >= move_at_s) seen_by[static_cast<size_t>(moved)] = *moved_camera;
    if (moved2 >= 0 && t_s >= move_at_s) seen_by[static_cast<size_t>(moved2)] = *moved2_camera;
    for (size_t m = 0; m < markers.size(); ++m) {  // a smooth random walk inside the volume
      velocity[m] = 0.95 * velocity[m] + 40.0 * Vec3d(noise(rng), noise(rng), noise(rng)) / noise_px;
      markers[m] += velocity[m] / kFps;
      for (int a = 0; a < 3; ++a) {
        const double centre = a == 2 ? 1000.0 : 0.0;
        if (std::abs(markers[m][a] - centre) > 700.0) velocity[m][a] = -velocity[m][a];
      }
    }
    for (size_t c = 0; c < rig.size(); ++c) {
      points[c].clear();
      for (size_t m = 0; m < markers.size(); ++m) {
        // hide_one_view: each marker hidden from one camera (the body in the way), a new one every 0.5 s
        if (hide_one_view && (m * 7 + static_cast<size_t>(f / 50)) % rig.size() == c) continue;
        const Vec3d& x = markers[m];
        const Vec3d q = seen_by[c].cam_from_world * x;
        const CameraModel& k = seen_by[c].model;
        const Vec2d p(k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy);
        const double sigma = c < camera_noise_px.size() ? camera_noise_px[c] : noise_px;
        if (k.InImage(p)) points[c].push_back(p + sigma * Vec2d(unit(rng), unit(rng)));
      }
    }
    reconstructor.Reconstruct(points, &reconstruction);
    const auto t_ns = static_cast<int64_t>(std::llround(t_s * 1e9));
    const DriftFinding finding = monitor.AddFrame(t_ns, reconstruction, points);
    if (finding) {
      result.findings.push_back(finding);
      result.finding_s.push_back(t_s);
    }
  }
  result.status = monitor.status();
  return result;
}

Rig Ring(int n) { return RingRig(n); }

TEST(CameraDrift, ASteadyRigNamesNobody) {
  for (int n : {3, 4, 8}) {
    for (double noise_px : {0.05, 0.2}) {
      if (n == 8 && noise_px > 0.1) continue;  // (time)
      const TakeResult take = RunTake(Ring(n), 8.0, noise_px);
      EXPECT_TRUE(take.findings.empty()) << n << " cameras, noise " << noise_px << " px: camera "
                                         << (take.findings.empty() ? -1 : take.findings[0].camera) << " named";
      for (size_t c = 0; c < take.status.cameras.size(); ++c) {
        EXPECT_EQ(take.status.cameras[c].state, DriftState::kSteady) << n << " cameras, camera " << c;
        EXPECT_GT(take.status.cameras[c].samples, 1000u);
      }
    }
  }
}

struct Bump {
  const char* what;
  Vec3d shift_mm;
  double turn_deg;
  Vec3d axis;
};

TEST(CameraDrift, ACameraMoved1or2mmOrTurned0_05or0_1DegreesIsNamedWithin5sAndNoOther) {
  const Bump bumps[] = {
      {"2 mm sideways", Vec3d(0.0, 2.0, 0.0), 0.0, Vec3d(0, 0, 1)},
      {"2 mm up", Vec3d(0.0, 0.0, 2.0), 0.0, Vec3d(0, 0, 1)},
      {"2 mm towards the volume", Vec3d(-2.0, 0.0, 0.0), 0.0, Vec3d(0, 0, 1)},
      {"0.1 deg about the vertical", Vec3d(0.0), 0.1, Vec3d(0, 0, 1)},
      {"0.1 deg about the horizontal", Vec3d(0.0), 0.1, Vec3d(0, 1, 0)},
      {"0.1 deg roll", Vec3d(0.0), 0.1, Vec3d(1, 0, 0)},
      // the threshold: more than 1 mm or 0.05 degree is named
      {"1 mm towards the volume", Vec3d(-1.0, 0.0, 0.0), 0.0, Vec3d(0, 0, 1)},
      {"1 mm sideways", Vec3d(0.0, 1.0, 0.0), 0.0, Vec3d(0, 0, 1)},
      {"0.05 deg roll", Vec3d(0.0), 0.05, Vec3d(1, 0, 0)},
      {"0.05 deg about the vertical", Vec3d(0.0), 0.05, Vec3d(0, 0, 1)},
  };
  for (int n : {3, 4, 8}) {
    const Rig rig = Ring(n);
    for (const Bump& bump : bumps) {
      if (n == 8 && bump.turn_deg == 0.0) continue;  // (time: 8 cameras, the turns only)
      // Camera 0 of the ring sits on +X looking towards -X: "towards the volume" is along its axis.
      const int moved = 0;
      Camera bumped = Moved(rig[moved], bump.shift_mm, bump.turn_deg, bump.axis);
      const double move_at_s = 3.0;
      const TakeResult take = RunTake(rig, 6.0, 0.05, moved, move_at_s, &bumped);
      ASSERT_FALSE(take.findings.empty()) << n << " cameras, " << bump.what << ": nobody named";
      EXPECT_EQ(take.findings.size(), 1u) << n << " cameras, " << bump.what << ": another camera named too";
      EXPECT_EQ(take.findings[0].camera, moved) << n << " cameras, " << bump.what;
      EXPECT_GT(take.finding_s[0], move_at_s) << n << " cameras, " << bump.what;
      EXPECT_LE(take.finding_s[0], move_at_s + 5.0) << n << " cameras, " << bump.what;
      EXPECT_EQ(take.status.cameras[moved].state, DriftState::kDrifted);
      std::printf("%d cameras, %-30s named after %.2f s\n", n, bump.what, take.finding_s[0] - move_at_s);
    }
  }
}

TEST(CameraDrift, TheMovedCameraIsNamedNotTheOnesItPulls) {
  // Four cameras, the moved one with a blurrier image (0.25 px of noise, the others 0.02), every
  // second take each marker hidden from one camera (three views): the points the moved camera
  // helps triangulate shift the others' leave-one-out residuals by a part of its own change, and
  // with their sharper images that part is the more significant (naming the most significant
  // camera names a wrong one here). What names the moved one is that the cameras left when it is
  // left out still agree with each other.
  const Rig rig = Ring(4);
  for (int moved = 0; moved < 4; ++moved) {
    const Camera bumped = Moved(rig[moved], Vec3d(0.0), 0.1, Vec3d(0.3, 0.2, 1.0));
    std::vector<double> noise(4, 0.02);
    noise[static_cast<size_t>(moved)] = 0.25;
    const TakeResult take = RunTake(rig, 5.0, 0.05, moved, 3.0, &bumped, 5, noise, moved % 2 == 1);
    ASSERT_FALSE(take.findings.empty()) << "camera " << moved;
    EXPECT_EQ(take.findings[0].camera, moved);
    EXPECT_EQ(take.findings.size(), 1u) << "camera " << moved;
  }
}

TEST(CameraDrift, TwoCamerasMovedAtOnceAreNamedOrTheRigInconsistentButNoOtherCamera) {
  for (int n : {4, 8}) {
    const Rig rig = Ring(n);
    const Camera first = Moved(rig[0], Vec3d(0.0), 0.1, Vec3d(0.3, 0.2, 1.0));
    const Camera second = Moved(rig[2], Vec3d(0.0), 0.1, Vec3d(0.0, 1.0, 0.2));
    const TakeResult take = RunTake(rig, 6.0, 0.05, 0, 3.0, &first, 3, {}, false, 2, &second);
    ASSERT_FALSE(take.findings.empty()) << n << " cameras";
    for (const DriftFinding& finding : take.findings) {
      EXPECT_TRUE(finding.rig_inconsistent || finding.camera == 0 || finding.camera == 2)
          << n << " cameras: camera " << finding.camera << " named";
    }
    std::printf("%d cameras, two moved: %s\n", n,
                take.status.inconsistent ? "rig inconsistent"
                                         : (take.findings.size() == 2 ? "both named" : "one named"));
  }
}

TEST(CameraDrift, WithTwoCamerasTheRigIsInconsistentButNoCameraIsNamed) {
  const Rig rig = Ring(2);
  const Camera bumped = Moved(rig[1], Vec3d(0.0), 0.1, Vec3d(0, 1, 0));
  const TakeResult steady = RunTake(rig, 8.0, 0.05);
  EXPECT_TRUE(steady.findings.empty());
  EXPECT_TRUE(steady.status.pair_only);
  const TakeResult take = RunTake(rig, 8.0, 0.05, 1, 3.0, &bumped);
  ASSERT_EQ(take.findings.size(), 1u);
  EXPECT_TRUE(take.findings[0].rig_inconsistent);
  EXPECT_EQ(take.findings[0].camera, -1);
  EXPECT_GT(take.finding_s[0], 3.0);
  EXPECT_LE(take.finding_s[0], 8.0);
  EXPECT_TRUE(take.status.inconsistent);
  for (const CameraDriftStatus& camera : take.status.cameras) EXPECT_NE(camera.state, DriftState::kDrifted);
}

TEST(CameraDrift, NoAllocationPerFrameAfterWarmUp) {
  const Rig rig = Ring(4);
  Reconstructor reconstructor(rig);
  CameraDriftMonitor monitor(rig);
  std::vector<std::vector<Vec2d>> points(rig.size());
  const std::vector<Vec3d> markers = testing::RandomMarkers(30, 77, 700.0);
  Reconstruction reconstruction;
  long allocations = 0;
  for (int f = 0; f < 900; ++f) {
    for (size_t c = 0; c < rig.size(); ++c) {
      points[c].clear();
      for (const Vec3d& x : markers) points[c].push_back(rig[c].ProjectWorld(x) + Vec2d(0.01 * (f % 7), 0.0));
    }
    reconstructor.Reconstruct(points, &reconstruction);
    const long before = testing::g_allocations.load();
    monitor.AddFrame(static_cast<int64_t>(f) * 10'000'000, reconstruction, points);
    if (f >= 100) allocations += testing::g_allocations.load() - before;  // blocks close, baseline, window
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(monitor.status().cameras[0].state, DriftState::kSteady);
}

TEST(CameraDrift, ResetLearnsTheBaselineAgain) {
  const Rig rig = Ring(4);
  CameraDriftMonitor monitor(rig);
  Reconstruction empty;
  std::vector<std::vector<Vec2d>> points(rig.size());
  monitor.AddFrame(0, empty, points);
  monitor.Reset();
  for (const CameraDriftStatus& c : monitor.status().cameras) EXPECT_EQ(c.state, DriftState::kUntested);
  EXPECT_THROW(CameraDriftMonitor(Ring(2), CameraDriftOptions{.block_s = 0.0}), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
