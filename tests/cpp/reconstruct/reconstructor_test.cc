#include "irmocap/reconstruct/reconstructor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "alloc_counter.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

// Ideal pixels of `markers` in every camera, with Gaussian noise, in shuffled order.
std::vector<std::vector<Vec2d>> Observe(const Rig& rig, const std::vector<Vec3d>& markers, double noise_px,
                                        uint64_t seed, std::vector<std::vector<int>>* truth = nullptr) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<std::vector<Vec2d>> points(rig.size());
  if (truth) truth->assign(rig.size(), {});
  for (size_t c = 0; c < rig.size(); ++c) {
    std::vector<int> order(markers.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), rng);
    for (int m : order) {
      const Vec2d p = rig[c].ProjectWorld(markers[static_cast<size_t>(m)]);
      if (!rig[c].model.InImage(p)) continue;
      points[c].push_back(p + Vec2d(noise(rng), noise(rng)));
      if (truth) (*truth)[c].push_back(m);
    }
  }
  return points;
}

double NearestDistance(const std::vector<Vec3d>& markers, const Vec3d& p) {
  double best = 1e30;
  for (const Vec3d& m : markers) best = std::min(best, glm::length(m - p));
  return best;
}

TEST(Triangulate, ExactWithPerfectObservationsForAnyNumberOfViews) {
  for (int n : {2, 3, 4, 8}) {
    const Rig rig = testing::ThesisRig(n);
    const Vec3d x(120.0, -340.0, 1450.0);
    std::vector<Observation> observations;
    for (const Camera& camera : rig.cameras()) observations.push_back({&camera, camera.ProjectWorld(x)});
    const TriangulationResult t = Triangulate(observations);
    ASSERT_TRUE(t.ok);
    EXPECT_LT(glm::length(t.point - x), 1e-6) << n << " views";
    EXPECT_LT(t.rms_error_px, 1e-6);
  }
}

TEST(Triangulate, AViewWithALargeStatedUncertaintyWeighsLess) {
  // Four views; one is off by 0.6 px (a split marker whose centre is poorly known). Stated as
  // such, it moves the point much less than as an ordinary view.
  const Rig rig = testing::ThesisRig(4);
  const Vec3d x(120.0, -340.0, 1450.0);
  std::vector<Observation> observations;
  for (const Camera& camera : rig.cameras()) observations.push_back({&camera, camera.ProjectWorld(x)});
  observations[1].undistorted_px += Vec2d(0.6, 0.0);
  const double plain_mm = glm::length(Triangulate(observations).point - x);
  observations[1].uncertainty_px = 0.5;
  const double weighed_mm = glm::length(Triangulate(observations).point - x);
  EXPECT_LT(weighed_mm, 0.1 * plain_mm) << plain_mm << " mm unweighed";
}

TEST(Reconstructor, StatedUncertaintyWidensTheEpipolarTolerance) {
  // A marker seen by two cameras, one view 2 px off its epipolar line: beyond the tolerance
  // (1.5 px) as an ordinary point, kept when the point says its centre is uncertain (0.3 px).
  const Rig rig = testing::ThesisRig(2);
  const Vec3d x(60.0, 80.0, 1600.0);
  std::vector<std::vector<Vec2d>> points = {{rig[0].ProjectWorld(x)}, {rig[1].ProjectWorld(x) + Vec2d(0.0, 2.0)}};
  Reconstructor reconstructor(rig);
  Reconstruction out;
  reconstructor.Reconstruct(points, &out);
  EXPECT_TRUE(out.markers.empty());
  const std::vector<std::vector<double>> uncertainty = {{0.0}, {0.3}};
  reconstructor.Reconstruct(points, &out, {}, {}, uncertainty);
  ASSERT_EQ(out.markers.size(), 1u);
  EXPECT_LT(glm::length(out.markers[0].position - x), 20.0);
  const std::vector<std::vector<double>> wrong_length = {{0.0}, {}};
  EXPECT_THROW(reconstructor.Reconstruct(points, &out, {}, {}, wrong_length), std::invalid_argument);
}

TEST(Reconstructor, StatedUncertaintyWidensTheEpipolarToleranceAmongPointsWithout) {
  // The same among 69 markers with no stated uncertainty, seen by three cameras: the marker with the
  // uncertain view (2 px off, 0.3 px) is seen by cameras 0 and 1 only, its view the 67th of that
  // camera's points (the second 64-point word of the pairing's masks). The uncertain view in camera
  // 1 (the second camera of the pair, among points whose limits are worked out once) and in camera 0
  // (the first): found in both; as an ordinary point in neither.
  const Rig rig = testing::ThesisRig(3);
  const Vec3d x(60.0, 80.0, 1600.0);
  const auto others = testing::RandomMarkers(69, 77);
  for (size_t uncertain_camera : {size_t{1}, size_t{0}}) {
    std::vector<std::vector<Vec2d>> points = Observe(rig, others, 0.0, 5);
    ASSERT_GT(points[1].size(), 66u);
    ASSERT_GT(points[0].size(), 66u);
    std::vector<std::vector<double>> uncertainty(3);
    for (size_t c = 0; c < 3; ++c) uncertainty[c].assign(points[c].size(), 0.0);
    for (size_t c = 0; c < 2; ++c) {
      const Vec2d view = rig[c].ProjectWorld(x) + (c == uncertain_camera ? Vec2d(0.0, 2.0) : Vec2d(0.0, 0.0));
      points[c].insert(points[c].begin() + 66, view);
      uncertainty[c].insert(uncertainty[c].begin() + 66, c == uncertain_camera ? 0.3 : 0.0);
    }
    auto found = [&](const Reconstruction& out) {
      for (const Marker3D& m : out.markers)
        if (glm::length(m.position - x) < 20.0) return true;
      return false;
    };
    Reconstructor reconstructor(rig);
    Reconstruction out;
    reconstructor.Reconstruct(points, &out);
    EXPECT_FALSE(found(out)) << "uncertain view in camera " << uncertain_camera;
    reconstructor.Reconstruct(points, &out, {}, {}, uncertainty);
    EXPECT_TRUE(found(out)) << "uncertain view in camera " << uncertain_camera;
    EXPECT_GE(out.markers.size(), 60u);
  }
}

TEST(Reconstructor, ReconstructsEveryMarkerWithNoisyCentroids) {
  for (int n : {2, 3, 4, 8}) {
    const Rig rig = testing::ThesisRig(n);
    Reconstructor reconstructor(rig);
    double sum_sq = 0.0;
    int count = 0, found = 0, total = 0;
    for (uint64_t f = 0; f < 10; ++f) {
      const auto markers = testing::RandomMarkers(25, 500 + f);
      const auto points = Observe(rig, markers, 0.02, f);  // per axis: 0.028 px RMS, the detector's budget
      Reconstruction out;
      reconstructor.Reconstruct(points, &out);
      for (const Vec3d& m : markers) {
        ++total;
        double best = 1e30;
        for (const Marker3D& r : out.markers) best = std::min(best, glm::length(r.position - m));
        if (best < 5.0) {
          ++found;
          sum_sq += best * best;
          ++count;
        }
      }
      for (const Marker3D& r : out.markers) {
        if (r.status == MarkerStatus::kConfirmed) {
          EXPECT_LT(NearestDistance(markers, r.position), 5.0) << n << " cameras: a confirmed ghost";
        }
      }
    }
    EXPECT_EQ(found, total) << n << " cameras";
    std::printf("%d cameras: RMS %.3f mm\n", n, std::sqrt(sum_sq / count));
    EXPECT_LT(std::sqrt(sum_sq / count), n == 2 ? 0.5 : 0.3) << n << " cameras";
  }
}

// Two cameras side by side (baseline along world Y), parallel: epipolar lines are image rows; and a
// third above them.
std::vector<Camera> SideBySideAndTop() {
  Camera left{"left", CameraModel{640, 480, 600, 600, 319.5, 239.5, {}},
              Rigid3::LookAt(Vec3d(3000, -500, 1000), Vec3d(0, -500, 1000), Vec3d(0, 0, 1))};
  Camera right = left;
  right.name = "right";
  right.cam_from_world = Rigid3::LookAt(Vec3d(3000, 500, 1000), Vec3d(0, 500, 1000), Vec3d(0, 0, 1));
  Camera top = left;
  top.name = "top";
  top.cam_from_world = Rigid3::LookAt(Vec3d(2500, 0, 2800), Vec3d(0, 0, 1000), Vec3d(0, 0, 1));
  return {left, right, top};
}

TEST(Reconstructor, TwoPointsOnOneEpipolarLineGiveFourAmbiguousCandidates) {
  const std::vector<Camera> cameras = SideBySideAndTop();
  const Rig rig({cameras[0], cameras[1]});
  // Same height (Z) and same depth: both on one epipolar line in both views.
  const std::vector<Vec3d> markers{Vec3d(0, -200, 1200), Vec3d(0, 150, 1200)};
  Reconstruction out;
  Reconstructor reconstructor(rig);
  reconstructor.Reconstruct(Observe(rig, markers, 0.0, 1), &out);
  ASSERT_EQ(out.markers.size(), 4u);
  int real = 0;
  for (const Marker3D& m : out.markers) {
    EXPECT_EQ(m.status, MarkerStatus::kAmbiguous);
    EXPECT_EQ(m.group, out.markers[0].group);
    EXPECT_EQ(m.num_views, 2);
    real += NearestDistance(markers, m.position) < 1e-3;
  }
  EXPECT_EQ(real, 2) << "the two real markers are among the candidates";

  // A third camera above resolves it: the ghosts are ruled out.
  const Rig rig3(cameras);
  Reconstructor reconstructor3(rig3);
  reconstructor3.Reconstruct(Observe(rig3, markers, 0.0, 1), &out);
  ASSERT_EQ(out.markers.size(), 2u);
  for (const Marker3D& m : out.markers) {
    EXPECT_EQ(m.status, MarkerStatus::kConfirmed);
    EXPECT_EQ(m.num_views, 3);
    EXPECT_LT(NearestDistance(markers, m.position), 1e-3);
  }
}

TEST(Reconstructor, AGhostPairWhosePointsMarkersOfThreeViewsTakeIsNeverACandidate) {
  // The scene above with its third camera: the two markers lie on one epipolar line of the pair
  // (left, right), so that pair gives two ghost pairs, which no view of the top camera can join. Both
  // markers have three views and take the ghosts' points: the ghost pairs are never triangulated
  // (AddFreeTwoViewCandidates), while a marker the top camera does not see, whose pair waits the same
  // way, is made from it and confirmed.
  const Rig rig(SideBySideAndTop());
  const std::vector<Vec3d> markers{Vec3d(0, -200, 1200), Vec3d(0, 150, 1200), Vec3d(100, 0, 700)};
  std::vector<std::vector<int>> truth;
  auto points = Observe(rig, markers, 0.0, 1, &truth);
  for (size_t p = 0; p < points[2].size(); ++p) {  // the third marker hidden from the top camera
    if (truth[2][p] != 2) continue;
    points[2].erase(points[2].begin() + static_cast<std::ptrdiff_t>(p));
    break;
  }
  ASSERT_EQ(points[2].size(), 2u);
  Reconstruction out;
  Reconstructor reconstructor(rig);
  reconstructor.Reconstruct(points, &out);
  ASSERT_EQ(out.markers.size(), 3u);
  for (const Marker3D& m : out.markers) {
    EXPECT_EQ(m.status, MarkerStatus::kConfirmed);
    EXPECT_LT(NearestDistance(markers, m.position), 1e-3);
  }
  EXPECT_EQ(out.markers[2].num_views, 2);  // (confirmed markers best first: the two of three views first)
  EXPECT_LT(glm::length(out.markers[2].position - markers[2]), 1e-3);
  // The three markers and nothing else: the two ghost pairs were never made.
  EXPECT_EQ(reconstructor.stats().candidates, 3u);
  EXPECT_EQ(reconstructor.stats().ruled_out, 0u);
}

TEST(Reconstructor, GhostPairsLeftOutJoinWhenTheResolutionRunsAgain) {
  // The scene above with five more markers (each camera's whole-marker flux is learnt from the plain
  // views of confirmed points), and the marker the top camera does not see recentred in the left one
  // and too faint for a whole marker: confirmed at first, it is a sliver's, and the resolution runs
  // again (MarkRecentredViewsNotOneMarker); the ghost pairs left out before are made for it, as every pair
  // was before they were left out: 10 candidates.
  const Rig rig(SideBySideAndTop());
  std::vector<Vec3d> markers{Vec3d(0, -200, 1200), Vec3d(0, 150, 1200), Vec3d(100, 0, 700)};
  for (const double z : {800.0, 900.0, 1000.0, 1100.0, 1300.0}) markers.push_back(Vec3d(50, z / 10.0 - 100.0, z));
  std::vector<std::vector<int>> truth;
  auto points = Observe(rig, markers, 0.0, 1, &truth);
  for (size_t p = 0; p < points[2].size(); ++p) {  // the third marker hidden from the top camera
    if (truth[2][p] != 2) continue;
    points[2].erase(points[2].begin() + static_cast<std::ptrdiff_t>(p));
    truth[2].erase(truth[2].begin() + static_cast<std::ptrdiff_t>(p));
    break;
  }
  ASSERT_EQ(points[0].size(), markers.size());
  ASSERT_EQ(points[1].size(), markers.size());
  ASSERT_EQ(points[2].size(), markers.size() - 1);
  std::vector<std::vector<double>> flux(3);
  std::vector<std::vector<uint8_t>> recentred(3);
  for (size_t c = 0; c < 3; ++c) {
    for (int m : truth[c]) {
      const bool faint = c == 0 && m == 2;
      flux[c].push_back(faint ? 300.0 : 1500.0);
      recentred[c].push_back(faint ? 1 : 0);
    }
  }
  Reconstruction out;
  {
    // Its view whole (no recentred view): one resolution, and the ghost pairs are never made.
    std::vector<std::vector<double>> whole_flux(3);
    std::vector<std::vector<uint8_t>> none(3);
    for (size_t c = 0; c < 3; ++c) {
      whole_flux[c].assign(points[c].size(), 1500.0);
      none[c].assign(points[c].size(), 0);
    }
    Reconstructor whole(rig);
    whole.Reconstruct(points, &out, {}, {}, {}, {}, whole_flux, none);
    EXPECT_EQ(whole.stats().candidates, 8u);
    EXPECT_EQ(whole.stats().confirmed, 8u);
  }
  Reconstructor reconstructor(rig);
  reconstructor.Reconstruct(points, &out, {}, {}, {}, {}, flux, recentred);
  int confirmed = 0;
  bool faint_reported = false;
  for (const Marker3D& m : out.markers) {
    const bool is_faint = glm::length(m.position - markers[2]) < 1e-3;
    if (m.status == MarkerStatus::kConfirmed) {
      ++confirmed;
      EXPECT_FALSE(is_faint);
      EXPECT_LT(NearestDistance(markers, m.position), 1e-3);
    } else {
      faint_reported |= is_faint;
    }
  }
  EXPECT_EQ(confirmed, 7);
  EXPECT_TRUE(faint_reported);
  EXPECT_EQ(reconstructor.stats().candidates, 10u);  // 8 markers and the 2 ghosts, made for the second resolution
  EXPECT_EQ(reconstructor.stats().ruled_out, 2u);
}

// Each camera's blob half width of a 14 mm marker at `x` (px), as BlobWidthPx gives it for a whole disc.
std::vector<std::vector<double>> WholeDiscWidths(const Rig& rig, const Vec3d& x) {
  std::vector<std::vector<double>> widths;
  for (const Camera& camera : rig.cameras()) widths.push_back({camera.model.fx * 7.0 / camera.DepthOf(x)});
  return widths;
}

TEST(Reconstructor, AViewCutByALimbWeighsLittle) {
  // Four cameras see one marker; in camera 2 a limb hides most of its disc, and the centroid of
  // the sliver left lies 0.7 px off the centre (rendered walks: 0.7-1.2 px; without widths, a plain
  // view farther than kDisagreeingCentrePx from the other three leaves: see
  // AnotherMarkersBlobOnTheRayLeavesAPointOfFourViews). Its blob is less than half as wide as the
  // depth says (0.45): with the widths, the point comes from the whole views.
  const Rig rig = testing::ThesisRig(4);
  const Vec3d x(60.0, 80.0, 1600.0);
  std::vector<std::vector<Vec2d>> points;
  for (const Camera& camera : rig.cameras()) points.push_back({camera.ProjectWorld(x)});
  points[2][0] += Vec2d(0.65, -0.26);
  std::vector<std::vector<double>> widths = WholeDiscWidths(rig, x);
  Reconstructor reconstructor(rig);
  Reconstruction out;
  reconstructor.Reconstruct(points, &out);
  ASSERT_EQ(out.markers.size(), 1u);
  ASSERT_EQ(out.markers[0].num_views, 4);
  const double plain_mm = glm::length(out.markers[0].position - x);
  reconstructor.Reconstruct(points, &out, {}, {}, {}, widths);  // whole widths everywhere: the same point
  ASSERT_EQ(out.markers.size(), 1u);
  EXPECT_NEAR(glm::length(out.markers[0].position - x), plain_mm, 1e-9);
  widths[2][0] *= 0.45;
  reconstructor.Reconstruct(points, &out, {}, {}, {}, widths);
  ASSERT_EQ(out.markers.size(), 1u);
  EXPECT_EQ(out.markers[0].status, MarkerStatus::kConfirmed);
  EXPECT_EQ(out.markers[0].num_views, 4) << "the sliver is still the marker's";
  const double weighed_mm = glm::length(out.markers[0].position - x);
  EXPECT_LT(weighed_mm, 0.1 * plain_mm) << plain_mm << " mm unweighed";
}

TEST(Reconstructor, AWiderOrBlurredViewIsNoCutOne) {
  // Motion blur lengthens a blob, but its width stays; a view wider than the others (a halo)
  // and views within 0.7 of the reference change nothing. Two of three cut: no reference to
  // trust, nothing changes either.
  const Rig rig = testing::ThesisRig(3);
  const Vec3d x(-40.0, 20.0, 1500.0);
  std::vector<std::vector<Vec2d>> points;
  for (const Camera& camera : rig.cameras()) points.push_back({camera.ProjectWorld(x)});
  points[1][0] += Vec2d(0.5, 0.2);
  Reconstructor reconstructor(rig);
  Reconstruction out;
  reconstructor.Reconstruct(points, &out);
  ASSERT_EQ(out.markers.size(), 1u);
  const Vec3d plain = out.markers[0].position;
  for (const std::vector<double>& scale : {std::vector<double>{1.0, 1.3, 1.0}, std::vector<double>{0.8, 1.0, 1.2},
                                           std::vector<double>{1.0, 0.5, 0.5}}) {
    std::vector<std::vector<double>> widths = WholeDiscWidths(rig, x);
    for (size_t c = 0; c < 3; ++c) widths[c][0] *= scale[c];
    reconstructor.Reconstruct(points, &out, {}, {}, {}, widths);
    ASSERT_EQ(out.markers.size(), 1u);
    EXPECT_LT(glm::length(out.markers[0].position - plain), 1e-9) << scale[0] << " " << scale[1] << " " << scale[2];
  }
}

TEST(Reconstructor, ASplitTheOtherViewsDisagreeWithIsNotTheMarkers) {
  // Four cameras; camera 1 saw the marker in a merged blob and split it, stating 0.1 px of
  // uncertainty. A wrong split (its centre 1.2 px off, between two markers) is left out of the
  // marker the other three views agree on; a right one (0.3 px off) stays.
  const Rig rig = testing::ThesisRig(4);
  const Vec3d x(60.0, 80.0, 1600.0);
  std::vector<std::vector<Vec2d>> points;
  for (const Camera& camera : rig.cameras()) points.push_back({camera.ProjectWorld(x)});
  const std::vector<std::vector<double>> uncertainty = {{0.0}, {0.1}, {0.0}, {0.0}};
  Reconstructor reconstructor(rig);
  Reconstruction out;
  const Vec2d on_camera_1 = points[1][0];
  points[1][0] = on_camera_1 + Vec2d(1.0, -0.65);
  reconstructor.Reconstruct(points, &out, {}, {}, uncertainty);
  ASSERT_EQ(out.markers.size(), 1u);
  EXPECT_EQ(out.markers[0].status, MarkerStatus::kConfirmed);
  EXPECT_EQ(out.markers[0].num_views, 3);
  for (const MarkerView& view : out.ViewsOf(out.markers[0])) EXPECT_NE(view.camera, 1) << "the wrong split is used";
  EXPECT_LT(glm::length(out.markers[0].position - x), 1e-6);
  points[1][0] = on_camera_1 + Vec2d(0.25, -0.15);
  reconstructor.Reconstruct(points, &out, {}, {}, uncertainty);
  ASSERT_EQ(out.markers.size(), 1u);
  EXPECT_EQ(out.markers[0].num_views, 4);
}

TEST(Reconstructor, AnotherMarkersBlobOnTheRayLeavesAPointOfFourViews) {
  // Four cameras; in camera 2 the marker is hidden, and another marker's blob (a plain centroid,
  // no stated uncertainty) lies 1.2 px from where this one projects: within the reprojection
  // tolerance, so it joins, but the three other views agree on a point it is 1.2 px off. It
  // leaves (without the rule the four-view point moves by millimetres); a view 0.3 px off stays.
  const Rig rig = testing::ThesisRig(4);
  const Vec3d x(60.0, 80.0, 1600.0);
  std::vector<std::vector<Vec2d>> points;
  for (const Camera& camera : rig.cameras()) points.push_back({camera.ProjectWorld(x)});
  Reconstructor reconstructor(rig);
  Reconstruction out;
  const Vec2d on_camera_2 = points[2][0];
  points[2][0] = on_camera_2 + Vec2d(0.95, 0.75);
  reconstructor.Reconstruct(points, &out);
  ASSERT_EQ(out.markers.size(), 1u);
  EXPECT_EQ(out.markers[0].num_views, 3);
  for (const MarkerView& view : out.ViewsOf(out.markers[0])) EXPECT_NE(view.camera, 2) << "another marker's blob is used";
  EXPECT_LT(glm::length(out.markers[0].position - x), 1e-6);
  points[2][0] = on_camera_2 + Vec2d(0.25, -0.15);
  reconstructor.Reconstruct(points, &out);
  ASSERT_EQ(out.markers.size(), 1u);
  EXPECT_EQ(out.markers[0].num_views, 4);
  // Of three views, nothing tells which one is not the marker's: it stays.
  const Rig rig3 = testing::ThesisRig(3);
  std::vector<std::vector<Vec2d>> three;
  for (size_t c = 0; c < 3; ++c) three.push_back({rig3[c].ProjectWorld(x) + (c == 2 ? Vec2d(0.95, 0.75) : Vec2d(0.0))});
  Reconstructor reconstructor3(rig3);
  reconstructor3.Reconstruct(three, &out);
  ASSERT_EQ(out.markers.size(), 1u);
  EXPECT_EQ(out.markers[0].num_views, 3);
}

TEST(Reconstructor, AMarkerHiddenBehindAnotherInOneCameraKeepsItsOtherViews) {
  // Five cameras; marker B lies 60 mm behind marker A on camera 0's ray, so camera 0 sees one blob
  // for both, and camera 4 does not see B. A is confirmed from all five views; B's candidate (that
  // shared blob and its own three) loses the shared one to A. It keeps its other three views and is
  // confirmed on them (without that, B was ruled out: no point of it at all).
  const Rig rig = testing::ThesisRig(5);
  const Vec3d a(60.0, 80.0, 1600.0);
  const Vec3d b = a + 60.0 * glm::normalize(a - rig[0].CenterInWorld());
  std::vector<std::vector<Vec2d>> points(5);
  for (size_t c = 0; c < 5; ++c) {
    points[c].push_back(rig[c].ProjectWorld(a));
    if (c != 0 && c != 4) points[c].push_back(rig[c].ProjectWorld(b));
  }
  Reconstructor reconstructor(rig);
  Reconstruction out;
  reconstructor.Reconstruct(points, &out);
  int found_a = 0, found_b = 0;
  for (const Marker3D& m : out.markers) {
    EXPECT_EQ(m.status, MarkerStatus::kConfirmed);
    if (glm::length(m.position - a) < 1e-6) {
      ++found_a;
      EXPECT_EQ(m.num_views, 5);
    }
    if (glm::length(m.position - b) < 1e-6) {
      ++found_b;
      EXPECT_EQ(m.num_views, 3);
      for (const MarkerView& view : out.ViewsOf(m)) EXPECT_NE(view.camera, 0) << "A's blob used twice";
    }
  }
  EXPECT_EQ(found_a, 1);
  EXPECT_EQ(found_b, 1);
  EXPECT_EQ(out.markers.size(), 2u);
}

TEST(Reconstructor, AMarkerOfThreeViewsKeepsTwoWhenAnotherTakesTheRecentredBlobTheyShare) {
  // Four cameras; B lies 40 mm behind A on camera 2's ray, and camera 2's one blob for both is a
  // cut disc the detector recentred, or a merged blob that may be one (kCentreUnknown): a centre
  // uncertain enough to join both markers' candidates. Camera 3 sees A only. A is confirmed from
  // four views; B's
  // candidate loses the shared blob to A and keeps its two plain views (cameras 0 and 1), confirmed
  // on them. So it does with the shared blob a plain one (A's blob on B's ray: B hides behind A
  // there); without a rival its two views stand as any pair's would (the pair of them was never made:
  // B's three-view candidate took it).
  const Rig rig = testing::ThesisRig(4);
  const Vec3d a(60.0, 80.0, 1600.0);
  const Vec3d b = a + 40.0 * glm::normalize(a - rig[2].CenterInWorld());
  for (const uint8_t kind : {kRecentred, kCentreUnknown, kNotRecentred}) {
    std::vector<std::vector<Vec2d>> points(4);
    std::vector<std::vector<double>> uncertainty(4), width(4), flux(4);
    std::vector<std::vector<uint8_t>> recentred(4);
    for (size_t c = 0; c < 4; ++c) {
      for (int which = 0; which < 2; ++which) {
        if (c >= 2 && which == 1) continue;  // (one blob for both in camera 2; camera 3 sees A only)
        const Vec3d& m = which == 0 ? a : b;
        points[c].push_back(rig[c].ProjectWorld(m));
        const bool shared = c == 2;
        uncertainty[c].push_back(shared && kind != kNotRecentred ? 0.3 : 0.0);
        width[c].push_back(7.0 * rig[c].model.fx / rig[c].DepthOf(m));
        flux[c].push_back(1000.0);
        recentred[c].push_back(shared ? kind : kNotRecentred);
      }
    }
    Reconstructor reconstructor(rig);
    Reconstruction out;
    reconstructor.Reconstruct(points, &out, {}, {}, uncertainty, width, flux, recentred);
    int found_a = 0, found_b = 0;
    for (const Marker3D& m : out.markers) {
      if (m.status != MarkerStatus::kConfirmed) continue;
      found_a += glm::length(m.position - a) < 0.1 && m.num_views == 4;
      if (glm::length(m.position - b) < 0.1) {
        ++found_b;
        EXPECT_EQ(m.num_views, 2) << int(kind);
        for (const MarkerView& view : out.ViewsOf(m)) EXPECT_NE(view.camera, 2) << "the shared blob used twice";
      }
    }
    EXPECT_EQ(found_a, 1) << int(kind);
    EXPECT_EQ(found_b, 1) << int(kind);
  }
}

TEST(Reconstructor, AMarkerHiddenBehindAnotherBeatsTheGhostItsFreeViewMakesWithALoneBlob) {
  // Four cameras, a head seen as in the 1.3-times-larger child's take: B is seen by cameras 2 and 3
  // only; in camera 1 it hides behind A (on camera 1's ray through B, 50 mm nearer); camera 0 does not
  // see it (turned away). C is seen by camera 0 alone, on the ray through G, where camera 0's ray
  // through C meets camera 2's through B: the pair of C's and B's blobs is a ghost at G, which no
  // other camera's blob covers. A is confirmed from four views; B's candidate of three loses A's blob
  // and keeps its two views; against the ghost's pair it wins, confirmed (before: B ruled out, the
  // ghost confirmed in its place).
  const Rig rig = testing::ThesisRig(4);
  const Vec3d b(40.0, 60.0, 1700.0);
  const Vec3d a = b + 50.0 * glm::normalize(rig[1].CenterInWorld() - b);
  const Vec3d g = b + 240.0 * glm::normalize(b - rig[2].CenterInWorld());
  const Vec3d c = g + 180.0 * glm::normalize(rig[0].CenterInWorld() - g);
  std::vector<std::vector<Vec2d>> points(4);
  for (size_t cam = 0; cam < 4; ++cam) points[cam].push_back(rig[cam].ProjectWorld(a));
  points[0].push_back(rig[0].ProjectWorld(c));
  points[2].push_back(rig[2].ProjectWorld(b));
  points[3].push_back(rig[3].ProjectWorld(b));
  for (size_t cam = 1; cam < 4; cam += 2) {
    const Vec2d ghost_px = rig[cam].ProjectWorld(g);
    for (const Vec2d& p : points[cam]) ASSERT_GT(glm::length(p - ghost_px), 8.0) << "the ghost's place must be empty";
  }
  Reconstructor reconstructor(rig);
  Reconstruction out;
  reconstructor.Reconstruct(points, &out);
  int found_a = 0, found_b = 0, ghosts = 0;
  for (const Marker3D& m : out.markers) {
    if (glm::length(m.position - a) < 0.01) {
      ++found_a;
      EXPECT_EQ(m.status, MarkerStatus::kConfirmed);
      EXPECT_EQ(m.num_views, 4);
    } else if (glm::length(m.position - b) < 0.01) {
      ++found_b;
      EXPECT_EQ(m.status, MarkerStatus::kConfirmed);
      EXPECT_EQ(m.num_views, 2);
    } else {
      ++ghosts;
      EXPECT_NE(m.status, MarkerStatus::kConfirmed) << "a ghost confirmed at " << m.position.x << " " << m.position.y << " "
                                                    << m.position.z;
    }
  }
  EXPECT_EQ(found_a, 1);
  EXPECT_EQ(found_b, 1);
  EXPECT_EQ(ghosts, 0);
}

TEST(Reconstructor, TwoEstimatedCentresThatDisagreeAreNotConfirmed) {
  // Two cameras; camera 1's point is a centre the detector estimated (0.12 px stated), 0.8 px
  // off the epipolar line: within the widened tolerance, but 6 sigma off what camera 0 says.
  // Reported, not confirmed (kAmbiguous); 0.2 px off (within 3 sigma), confirmed.
  const Rig rig = testing::ThesisRig(2);
  const Vec3d x(60.0, 80.0, 1600.0);
  const std::vector<double> none = {0.0}, estimated = {0.12};
  const std::vector<std::vector<double>> uncertainty = {none, estimated};
  Reconstructor reconstructor(rig);
  Reconstruction out;
  for (const double off_px : {0.8, 0.2}) {
    const std::vector<std::vector<Vec2d>> points = {{rig[0].ProjectWorld(x)}, {rig[1].ProjectWorld(x) + Vec2d(0.0, off_px)}};
    reconstructor.Reconstruct(points, &out, {}, {}, uncertainty);
    ASSERT_EQ(out.markers.size(), 1u) << off_px;
    EXPECT_EQ(out.markers[0].status, off_px > 0.5 ? MarkerStatus::kAmbiguous : MarkerStatus::kConfirmed) << off_px;
  }
}

TEST(Reconstructor, OfTwoViewsASliverIsNotConfirmed) {
  // Two cameras; in camera 1 a limb leaves a sliver of the marker, whose centroid lies on the
  // sliver (here 0.4 px off along the epipolar line: nothing but a third view could tell).
  // Its blob is much narrower than camera 0's at the marker's depth: the point is reported, not
  // confirmed (kAmbiguous). A whole blob in both, or a cut disc the detector recentred (stated
  // uncertainty) that is still more than kSliverOfAnEstimatedCentreRatio as wide: confirmed.
  const Rig rig = testing::ThesisRig(2);
  const Vec3d x(60.0, 80.0, 1600.0);
  const double whole_px = 1.5 * rig[1].model.fx / rig[1].DepthOf(x);  // camera 1's whole width at the depth
  const double whole0_px = 1.5 * rig[0].model.fx / rig[0].DepthOf(x);
  Reconstructor reconstructor(rig);
  Reconstruction out;
  struct Case {
    double width_share, uncertainty_px;
    MarkerStatus expected;
  };
  for (const Case& c : {Case{0.5, 0.0, MarkerStatus::kAmbiguous}, Case{1.0, 0.0, MarkerStatus::kConfirmed},
                        Case{0.65, 0.12, MarkerStatus::kConfirmed}, Case{0.5, 0.12, MarkerStatus::kAmbiguous}}) {
    const std::vector<std::vector<Vec2d>> points = {{rig[0].ProjectWorld(x)}, {rig[1].ProjectWorld(x) + Vec2d(0.4, 0.0)}};
    const std::vector<std::vector<double>> uncertainty = {{0.0}, {c.uncertainty_px}};
    const std::vector<std::vector<double>> width = {{whole0_px}, {c.width_share * whole_px}};
    reconstructor.Reconstruct(points, &out, {}, {}, uncertainty, width);
    ASSERT_EQ(out.markers.size(), 1u);
    EXPECT_EQ(out.markers[0].status, c.expected) << c.width_share << " " << c.uncertainty_px;
  }
}

// Two cameras see `markers` whole (flux gain / (depth / 1 m)^2, +-4 % from marker to marker); marker 0's
// view in camera 1 is a cut disc the detector recentred (stated uncertainty 0.37 px) at `recentred_px`
// holding `share` of a whole marker's flux; with `split`, a marker the splitter took out of a merged
// blob there instead (stated uncertainty 0.1 px, not recentred).
// Marker 0 at (60, 80, 1600) mm and 19 random markers at least 300 mm from it (the scenes of the
// flux rules' tests: enough whole markers to learn each camera's whole-marker flux from).
std::vector<Vec3d> MarkerZeroAndNineteenFarFromIt() {
  std::vector<Vec3d> markers = {Vec3d(60.0, 80.0, 1600.0)};
  for (const Vec3d& m : testing::RandomMarkers(40, 77))
    if (markers.size() < 20 && glm::length(m - markers[0]) > 300.0) markers.push_back(m);
  return markers;
}

// Whether a point within `within_mm` of `at` is confirmed, and whether one is reported (kAmbiguous).
struct StatusNear {
  bool confirmed = false, reported = false;
};
StatusNear PointsNear(const Reconstruction& out, const Vec3d& at, double within_mm) {
  StatusNear near;
  for (const Marker3D& m : out.markers) {
    if (glm::length(m.position - at) > within_mm) continue;
    near.confirmed |= m.status == MarkerStatus::kConfirmed;
    near.reported |= m.status == MarkerStatus::kAmbiguous;
  }
  return near;
}

struct TwoViewScene {
  std::vector<std::vector<Vec2d>> points{2};
  std::vector<std::vector<double>> uncertainty{2}, width{2}, flux{2};
  std::vector<std::vector<uint8_t>> recentred{2};
};
TwoViewScene RecentredScene(const Rig& rig, const std::vector<Vec3d>& markers, const Vec2d& recentred_px, double share,
                            bool split = false) {
  TwoViewScene scene;
  const double gain[2] = {2.0e6, 1.4e6};  // each camera its own: the reference is per camera
  for (size_t m = 0; m < markers.size(); ++m) {
    for (size_t c = 0; c < 2; ++c) {
      const double depth_m = rig[c].DepthOf(markers[m]) / 1000.0;
      const double whole = gain[c] / (depth_m * depth_m) * (1.0 + 0.04 * std::sin(1.7 * static_cast<double>(m + 3 * c)));
      const bool cut = m == 0 && c == 1;
      scene.points[c].push_back(cut ? recentred_px : rig[c].ProjectWorld(markers[m]));
      scene.uncertainty[c].push_back(cut ? (split ? 0.1 : 0.37) : 0.0);
      scene.width[c].push_back(7.0 * rig[c].model.fx / rig[c].DepthOf(markers[m]));  // a 14 mm disc, whole
      scene.flux[c].push_back(cut ? share * whole : whole);
      scene.recentred[c].push_back(cut && !split ? 1 : 0);
    }
  }
  return scene;
}

TEST(Reconstructor, ARecentredSliverOfTwoViewsIsNotConfirmed) {
  // Two cameras. The body leaves a sliver of marker 0 in camera 1, and the detector recentred it as
  // a cut disc on the wrong side: 15 mm along camera 0's ray, on the epipolar line, so the two
  // views agree exactly and, without a third, geometry alone confirms a point 15 mm off (the
  // 2-camera walks' confirmed wrong recentred centres, 1.1-1.5 px off). Its blob holds 0.3 of the
  // flux camera 1's whole markers have at its depth (learnt from this frame's confirmed other markers):
  // not confirmed. The same blob at 0.7 of the flux, or with too few markers in the frame to learn
  // the whole-marker flux from, is confirmed as before; every confirmed point is classified against
  // the truth.
  const Rig rig = testing::ThesisRig(2);
  const std::vector<Vec3d> markers = MarkerZeroAndNineteenFarFromIt();
  ASSERT_EQ(markers.size(), 20u);
  const Vec3d ray = glm::normalize(markers[0] - rig[0].CenterInWorld());
  const Vec3d wrong = markers[0] + 15.0 * ray;
  const Vec2d wrong_px = rig[1].ProjectWorld(wrong);
  const double off_px = glm::length(wrong_px - rig[1].ProjectWorld(markers[0]));
  ASSERT_GT(off_px, 1.0);
  ASSERT_LT(off_px, 1.6);
  Reconstructor reconstructor(rig);
  Reconstruction out;
  // How the frame's confirmed points stand against the truth: right (within 0.5 mm of a marker)
  // or wrong; and whether the one near `wrong` is confirmed.
  struct Tally {
    int right = 0, wrong = 0;
    bool wrong_point_confirmed = false;
  };
  auto tally = [&](const Reconstruction& r) {
    Tally t;
    for (const Marker3D& m : r.markers) {
      if (m.status != MarkerStatus::kConfirmed) continue;
      (NearestDistance(markers, m.position) < 0.5 ? t.right : t.wrong) += 1;
      t.wrong_point_confirmed |= glm::length(m.position - wrong) < 1.0;
    }
    return t;
  };
  for (const double share : {0.3, 0.7}) {
    const TwoViewScene s = RecentredScene(rig, markers, wrong_px, share);
    // Without the flux (as before this rule): the sliver's wrong point is confirmed.
    reconstructor.Reconstruct(s.points, &out, {}, {}, s.uncertainty, s.width);
    const Tally without = tally(out);
    EXPECT_TRUE(without.wrong_point_confirmed) << share;
    EXPECT_EQ(without.wrong, 1) << share;
    EXPECT_GE(without.right, 12) << share;  // (two cameras: some markers share an epipolar line with another)
    reconstructor.Reconstruct(s.points, &out, {}, {}, s.uncertainty, s.width, s.flux, s.recentred);
    const Tally t = tally(out);
    EXPECT_EQ(t.right, without.right) << share;  // no whole marker left unconfirmed
    if (share < kFaintRecentredFluxShare) {
      EXPECT_FALSE(t.wrong_point_confirmed) << share;
      EXPECT_EQ(t.wrong, 0) << share;
      bool reported = false;  // still reported, as a point geometry cannot confirm
      for (const Marker3D& m : out.markers) reported |= m.status == MarkerStatus::kAmbiguous && glm::length(m.position - wrong) < 1.0;
      EXPECT_TRUE(reported);
    } else {
      EXPECT_TRUE(t.wrong_point_confirmed) << share;  // a flux a whole marker may have: nothing tells
    }
  }
  // Four markers in the frame: three plain references in camera 1, too few to learn from; no rule.
  const std::vector<Vec3d> few(markers.begin(), markers.begin() + 4);
  const TwoViewScene s = RecentredScene(rig, few, wrong_px, 0.3);
  reconstructor.Reconstruct(s.points, &out, {}, {}, s.uncertainty, s.width, s.flux, s.recentred);
  EXPECT_TRUE(tally(out).wrong_point_confirmed);
  const std::vector<std::vector<double>> short_flux = {s.flux[0], {}};
  EXPECT_THROW(reconstructor.Reconstruct(s.points, &out, {}, {}, s.uncertainty, s.width, short_flux, s.recentred),
               std::invalid_argument);
  EXPECT_THROW(reconstructor.Reconstruct(s.points, &out, {}, {}, s.uncertainty, s.width, s.flux), std::invalid_argument);
}

// Two cameras, marker 0's camera-1 view an estimated centre (a recentred cut disc, or a split) 15 mm
// along camera 0's ray (on the epipolar line: the two views agree exactly), holding `share` of the
// flux a whole marker of camera 1 has at its depth: the status of the point there.
StatusNear AWrongEstimatedCentreOfTwoViews(double share, bool split) {
  const Rig rig = testing::ThesisRig(2);
  const std::vector<Vec3d> markers = MarkerZeroAndNineteenFarFromIt();
  const Vec3d wrong = markers[0] + 15.0 * glm::normalize(markers[0] - rig[0].CenterInWorld());
  const TwoViewScene s = RecentredScene(rig, markers, rig[1].ProjectWorld(wrong), share, split);
  Reconstructor reconstructor(rig);
  Reconstruction out;
  reconstructor.Reconstruct(s.points, &out, {}, {}, s.uncertainty, s.width, s.flux, s.recentred);
  return PointsNear(out, wrong, 1.0);
}

TEST(Reconstructor, TwoMarkersSharingOnlyAViewOfUnknownCentreAreBothConfirmed) {
  // Five cameras; B lies 40 mm behind A on camera 0's ray, and camera 0's one blob for both is a
  // merged blob that may be one cut disc (kCentreUnknown). The other four cameras see both whole:
  // two candidates of five views, equally good, sharing only that view. Such a view makes no
  // rivals: both markers are confirmed (one with it, one from its four other views), not both left
  // ambiguous (the 8-camera pipeline benchmark lost a marker a frame to that).
  const Rig rig = testing::ThesisRig(5);
  const Vec3d a(60.0, 80.0, 1600.0);
  const Vec3d b = a + 40.0 * glm::normalize(a - rig[0].CenterInWorld());
  std::vector<std::vector<Vec2d>> points(5);
  std::vector<std::vector<double>> uncertainty(5), width(5), flux(5);
  std::vector<std::vector<uint8_t>> recentred(5);
  for (size_t c = 0; c < 5; ++c) {
    for (int which = 0; which < 2; ++which) {
      if (c == 0 && which == 1) continue;  // (one blob for both in camera 0)
      const Vec3d& m = which == 0 ? a : b;
      points[c].push_back(rig[c].ProjectWorld(m));
      uncertainty[c].push_back(c == 0 ? 0.3 : 0.0);
      width[c].push_back(7.0 * rig[c].model.fx / rig[c].DepthOf(m));
      flux[c].push_back(1000.0);
      recentred[c].push_back(c == 0 ? kCentreUnknown : kNotRecentred);
    }
  }
  Reconstructor reconstructor(rig);
  Reconstruction out;
  reconstructor.Reconstruct(points, &out, {}, {}, uncertainty, width, flux, recentred);
  EXPECT_TRUE(PointsNear(out, a, 0.1).confirmed);
  EXPECT_TRUE(PointsNear(out, b, 0.1).confirmed);
}

TEST(Reconstructor, AFaintSplitOfTwoViewsIsNotConfirmed) {
  // As above, but camera 1's view of marker 0 is a marker the splitter took out of a merged blob
  // (a sliver's, 19 mm markers: 1.1-1.4 px off, on the epipolar line): holding 0.25 of a whole
  // marker's flux it is not confirmed (reported kAmbiguous); at 0.7 it is.
  for (const double share : {0.25, 0.7}) {
    const StatusNear near = AWrongEstimatedCentreOfTwoViews(share, /*split=*/true);
    EXPECT_EQ(near.confirmed, share >= kFaintRecentredFluxShare) << share;
    EXPECT_EQ(near.reported, share < kFaintRecentredFluxShare) << share;
  }
}

TEST(Reconstructor, ARecentredBlobOfTwoMarkersOfTwoViewsIsNotConfirmed) {
  // The mirror image of the faint rule: camera 1's view of marker 0 is a blob the detector took for
  // one cut disc (recentred), 15 mm along camera 0's ray, but it holds 1.9 times the flux a whole
  // marker of camera 1 has at its depth: two touching markers, not one cut disc (a cut disc holds at
  // most one marker's flux). Not confirmed, still reported (kAmbiguous). At 1.2 (a whole marker and
  // the noise of the reference) it is confirmed as before; a split marker (not recentred) holding 1.9
  // is not judged as too bright (the splitter shares a blob's flux between its parts).
  struct Case {
    double share;
    bool split, confirmed;
  };
  for (const Case& c : {Case{1.9, false, false}, Case{1.2, false, true}, Case{1.9, true, true}}) {
    const StatusNear near = AWrongEstimatedCentreOfTwoViews(c.share, c.split);
    EXPECT_EQ(near.confirmed, c.confirmed) << c.share << " split " << c.split;
    EXPECT_EQ(near.reported, !c.confirmed) << c.share << " split " << c.split;
  }
}

// A scene of `cameras` cameras (the thesis' rig) in which camera 1's view of marker 0 is a merged blob
// that may be one cut disc (kCentreUnknown): its true centre lies `offset_px` along the unit axis
// `axis` from its centroid, and the detector's model gives the shift `shift_px` (sign: `shift_sign`).
// `flux_share` is its flux against a whole marker's. Camera 2 (if any) sees every marker but marker 0.
struct AxisScene {
  explicit AxisScene(size_t cameras)
      : points(cameras), cut_shift(cameras), uncertainty(cameras), width(cameras), flux(cameras), recentred(cameras) {}
  std::vector<std::vector<Vec2d>> points, cut_shift;
  std::vector<std::vector<double>> uncertainty, width, flux;
  std::vector<std::vector<uint8_t>> recentred;
};
AxisScene CutDiscOnItsAxis(const Rig& rig, const std::vector<Vec3d>& markers, const Vec2d& axis, double offset_px,
                           double shift_px, double shift_sign, double flux_share) {
  const size_t n = rig.size();
  AxisScene s(n);
  for (size_t m = 0; m < markers.size(); ++m) {
    for (size_t c = 0; c < n; ++c) {
      if (m == 0 && c == 2) continue;  // (something hides marker 0 from camera 2)
      const double depth_m = rig[c].DepthOf(markers[m]) / 1000.0;
      const double whole = 1.5e6 / (depth_m * depth_m) * (1.0 + 0.04 * std::sin(1.7 * static_cast<double>(m + 3 * c)));
      const bool cut = m == 0 && c == 1;
      const double whole_width_px = 7.0 * rig[c].model.fx / rig[c].DepthOf(markers[m]);  // a 14 mm disc
      s.points[c].push_back(cut ? rig[c].ProjectWorld(markers[m]) - offset_px * axis : rig[c].ProjectWorld(markers[m]));
      s.cut_shift[c].push_back(cut ? shift_sign * shift_px * axis : Vec2d(0.0));
      s.uncertainty[c].push_back(cut ? std::max(0.12, shift_px) : 0.0);
      s.width[c].push_back(cut ? 0.75 * whole_width_px : whole_width_px);
      s.flux[c].push_back(cut ? flux_share * whole : whole);
      s.recentred[c].push_back(cut ? kCentreUnknown : kNotRecentred);
    }
  }
  return s;
}

TEST(Reconstructor, TheOtherViewsEpipolarLinePlacesAnUnknownCentreOnItsAxis) {
  // Two cameras; camera 1's view of marker 0 is a merged blob that may be one cut disc, its centroid
  // 0.55 px off its centre along its narrow axis (the model's shift 0.3 px: the centre is 1.8 shifts
  // off). Where the axis crosses camera 0's epipolar line steeply, the line places the centre on the
  // axis: the point is within 0.3 mm of the marker and confirmed, whichever sign the shift was given
  // with. Without the axis (as before), the centroid's point is a few mm off and only reported. What
  // must not be confirmed (reported kAmbiguous, never a confirmed point off a marker): the axis nearly
  // along the line (the side is not told); the centroid on the line (the centre on either side); the
  // line crossing the axis 5 shifts off (no cut disc's centre); a blob holding 1.8 markers' flux (two
  // touching markers); and, with a third camera that has the point in its image but no view of it, a
  // point two views alone decide.
  const std::vector<Vec3d> markers = MarkerZeroAndNineteenFarFromIt();
  const Rig rig = testing::ThesisRig(2);
  // Camera 0's epipolar line of marker 0 in camera 1: its direction and normal there.
  const Vec3d ray = glm::normalize(markers[0] - rig[0].CenterInWorld());
  const Vec2d along = glm::normalize(rig[1].ProjectWorld(markers[0] + 50.0 * ray) - rig[1].ProjectWorld(markers[0]));
  const Vec2d normal(-along.y, along.x);
  const Vec2d steep = glm::normalize(normal + 0.6 * along);     // crossing the line: cos 0.86 with its normal
  const Vec2d shallow = glm::normalize(0.1 * normal + along);   // nearly along it: cos 0.10
  auto run = [&](const Rig& r, const AxisScene& s, bool with_axis) {
    Reconstructor reconstructor(r);
    Reconstruction out;
    reconstructor.Reconstruct(s.points, &out, {}, {}, s.uncertainty, s.width, s.flux, s.recentred,
                              with_axis ? std::span<const std::vector<Vec2d>>(s.cut_shift) : std::span<const std::vector<Vec2d>>());
    for (const Marker3D& m : out.markers) {
      if (m.status == MarkerStatus::kConfirmed) {
        EXPECT_LT(NearestDistance(markers, m.position), 1.0) << "a confirmed ghost";
      }
    }
    return out;
  };
  for (const double sign : {1.0, -1.0}) {
    const AxisScene s = CutDiscOnItsAxis(rig, markers, steep, 0.55, 0.3, sign, 0.6);
    const StatusNear placed = PointsNear(run(rig, s, true), markers[0], 0.3);
    EXPECT_TRUE(placed.confirmed) << sign;
    const Reconstruction centroid_only = run(rig, s, false);
    EXPECT_FALSE(PointsNear(centroid_only, markers[0], 1.0).confirmed || PointsNear(centroid_only, markers[0], 1.0).reported)
        << "the centroid's point lies within 1 mm: the scene tests nothing";
    EXPECT_TRUE(PointsNear(centroid_only, markers[0], 8.0).reported);
  }
  // Crossing the line at cos 0.3: placed (above kMinAxisCrossing), not steep enough to confirm.
  const Vec2d between = 0.3 * normal + std::sqrt(1.0 - 0.09) * along;
  struct Case {
    const char* what;
    Vec2d axis;
    double offset_px, shift_px, flux_share;
  };
  for (const Case& test : {Case{"along the line", shallow, 0.55, 0.3, 0.6}, Case{"at cos 0.3", between, 0.8, 0.3, 0.6},
                           Case{"on the line", steep, 0.0, 0.3, 0.6}, Case{"3.7 shifts off", steep, 0.55, 0.15, 0.6},
                           Case{"more than a whole marker's flux", steep, 0.55, 0.3, 1.2},
                           Case{"two markers' flux", steep, 0.55, 0.3, 1.8}}) {
    const AxisScene s = CutDiscOnItsAxis(rig, markers, test.axis, test.offset_px, test.shift_px, 1.0, test.flux_share);
    ASSERT_GT(kMaxCentreOffsetWidths * s.width[1][0], test.offset_px) << test.what << ": not placed at all";
    const Reconstruction out = run(rig, s, true);
    EXPECT_FALSE(PointsNear(out, markers[0], 15.0).confirmed) << test.what;
    EXPECT_TRUE(PointsNear(out, markers[0], 15.0).reported) << test.what;
  }
  {
    // A marker camera 1 does not see, on camera 1's ray through the blob 300 mm farther: camera 0's view
    // of it pairs with the same blob. The blob makes no rivals, so neither pairing is confirmed.
    AxisScene s = CutDiscOnItsAxis(rig, markers, steep, 0.55, 0.3, 1.0, 0.6);
    const CameraModel& m1 = rig[1].model;
    const Vec2d normalized((s.points[1][0].x - m1.cx) / m1.fx, (s.points[1][0].y - m1.cy) / m1.fy);
    const double depth_mm = rig[1].DepthOf(markers[0]) + 300.0;
    const Vec3d hidden = rig[1].cam_from_world.Inverse() * Vec3d(normalized * depth_mm, depth_mm);
    ASSERT_LT(glm::length(rig[1].ProjectWorld(hidden) - s.points[1][0]), 1e-6);
    s.points[0].push_back(rig[0].ProjectWorld(hidden));
    s.cut_shift[0].push_back(Vec2d(0.0));
    s.uncertainty[0].push_back(0.0);
    s.width[0].push_back(s.width[0][0]);
    s.flux[0].push_back(s.flux[0][0]);
    s.recentred[0].push_back(kNotRecentred);
    const Reconstruction out = run(rig, s, true);
    EXPECT_FALSE(PointsNear(out, markers[0], 15.0).confirmed) << "the blob shared with another pairing";
    EXPECT_TRUE(PointsNear(out, markers[0], 0.3).reported);
  }
  // Three cameras: camera 2 has marker 0 in its image but no view of it.
  const Rig rig3 = testing::ThesisRig(3);
  ASSERT_TRUE(rig3[2].model.InImage(rig3[2].ProjectWorld(markers[0])));
  const Vec3d ray3 = glm::normalize(markers[0] - rig3[0].CenterInWorld());
  const Vec2d along3 = glm::normalize(rig3[1].ProjectWorld(markers[0] + 50.0 * ray3) - rig3[1].ProjectWorld(markers[0]));
  const Vec2d steep3 = glm::normalize(Vec2d(-along3.y, along3.x) + 0.6 * along3);
  const Reconstruction out3 = run(rig3, CutDiscOnItsAxis(rig3, markers, steep3, 0.55, 0.3, 1.0, 0.6), true);
  EXPECT_FALSE(PointsNear(out3, markers[0], 15.0).confirmed);
  EXPECT_TRUE(PointsNear(out3, markers[0], 0.3).reported) << "placed on its axis all the same";
}

TEST(Reconstructor, CutShiftListsAreCheckedAgainstThePoints) {
  const Rig rig = testing::ThesisRig(2);
  const std::vector<Vec3d> markers = MarkerZeroAndNineteenFarFromIt();
  const AxisScene s = CutDiscOnItsAxis(rig, markers, Vec2d(1.0, 0.0), 0.5, 0.3, 1.0, 0.6);
  std::vector<std::vector<Vec2d>> short_list = s.cut_shift;
  short_list[1].pop_back();
  Reconstructor reconstructor(rig);
  Reconstruction out;
  EXPECT_THROW(reconstructor.Reconstruct(s.points, &out, {}, {}, s.uncertainty, s.width, s.flux, s.recentred, short_list),
               std::invalid_argument);
  const std::vector<std::vector<Vec2d>> one_camera(1);
  EXPECT_THROW(reconstructor.Reconstruct(s.points, &out, {}, {}, s.uncertainty, s.width, s.flux, s.recentred, one_camera),
               std::invalid_argument);
}

TEST(Reconstructor, AViewWhoseCentreIsUnknownNeverConfirmsAPointOfTwo) {
  // Two cameras; camera 1's view of marker 0 is a merged blob that may be one cut disc at its
  // centroid (kCentreUnknown), here exactly on the marker: of two views its error along the
  // epipolar line would be depth, which nothing checks, so the point is reported (kAmbiguous), not
  // confirmed, whatever its flux. The same view recentred by the detector (kRecentred) is confirmed.
  const Rig rig = testing::ThesisRig(2);
  const std::vector<Vec3d> markers = MarkerZeroAndNineteenFarFromIt();
  for (const uint8_t kind : {kCentreUnknown, kRecentred}) {
    TwoViewScene s = RecentredScene(rig, markers, rig[1].ProjectWorld(markers[0]), 0.9);
    s.recentred[1][0] = kind;
    Reconstructor reconstructor(rig);
    Reconstruction out;
    reconstructor.Reconstruct(s.points, &out, {}, {}, s.uncertainty, s.width, s.flux, s.recentred);
    const StatusNear near = PointsNear(out, markers[0], 0.5);
    const bool confirmed = near.confirmed, reported = near.reported;
    EXPECT_EQ(confirmed, kind == kRecentred) << int(kind);
    EXPECT_EQ(reported, kind == kCentreUnknown) << int(kind);
  }
}

TEST(Reconstructor, APointOfThreeViewsWithAnUnknownCentreNeedsThreeKnownOnes) {
  // Three cameras. Marker 0's views: camera 1's plain and whole; camera 0's a plain sliver a limb
  // leaves (0.25 of a whole marker's flux), its centroid where a point 12 mm along camera 1's ray
  // projects; camera 2's a merged blob that may be one cut disc (kCentreUnknown), 0.3 px from there
  // (within its stated uncertainty). The three agree on the wrong point; the unknown centre weighs
  // little, so it stands on the other two, one of them a sliver's: not confirmed (kAmbiguous). With
  // camera 0's blob holding 0.8 of the flux (a whole marker), not confirmed either: two known views
  // and a merged blob agree whether the blob is the marker's cut disc or two touching markers
  // (kMinKnownViewsBesideAnUnknownCentre); nor when camera 0's view is of unknown centre too. Every
  // other marker (three whole views) is confirmed.
  const Rig rig = testing::ThesisRig(3);
  const std::vector<Vec3d> markers = MarkerZeroAndNineteenFarFromIt();
  const Vec3d wrong = markers[0] + 12.0 * glm::normalize(markers[0] - rig[1].CenterInWorld());
  struct Case {
    double share;
    bool both_unknown, confirmed;
  };
  for (const Case& test : {Case{0.25, false, false}, Case{0.8, false, false}, Case{0.8, true, false}}) {
    const double share = test.share;
    std::vector<std::vector<Vec2d>> points(3);
    std::vector<std::vector<double>> uncertainty(3), width(3), flux(3);
    std::vector<std::vector<uint8_t>> recentred(3);
    for (size_t m = 0; m < markers.size(); ++m) {
      for (size_t c = 0; c < 3; ++c) {
        const double depth_m = rig[c].DepthOf(markers[m]) / 1000.0;
        const double whole = 1.5e6 / (depth_m * depth_m);
        const bool sliver = m == 0 && c == 0, unknown = m == 0 && (c == 2 || (c == 0 && test.both_unknown));
        points[c].push_back(sliver ? rig[c].ProjectWorld(wrong)
                            : unknown ? rig[c].ProjectWorld(wrong) + Vec2d(0.0, 0.3)
                                      : rig[c].ProjectWorld(markers[m]));
        uncertainty[c].push_back(unknown ? 0.35 : 0.0);
        width[c].push_back(7.0 * rig[c].model.fx / rig[c].DepthOf(markers[m]));
        flux[c].push_back(sliver ? share * whole : whole);
        recentred[c].push_back(unknown ? kCentreUnknown : kNotRecentred);
      }
    }
    Reconstructor reconstructor(rig);
    Reconstruction out;
    reconstructor.Reconstruct(points, &out, {}, {}, uncertainty, width, flux, recentred);
    bool confirmed = false, reported = false;
    int right = 0;
    for (const Marker3D& m : out.markers) {
      if (m.status == MarkerStatus::kConfirmed && NearestDistance(markers, m.position) < 0.5) ++right;
      if (glm::length(m.position - wrong) > 1.5) continue;
      confirmed |= m.status == MarkerStatus::kConfirmed;
      reported |= m.status == MarkerStatus::kAmbiguous;
    }
    EXPECT_EQ(confirmed, test.confirmed) << share << " " << test.both_unknown;
    EXPECT_EQ(reported, !test.confirmed) << share << " " << test.both_unknown;
    EXPECT_GE(right, 15) << share;
  }
}

// Marker 0 at (60, 80, 1600) and 19 random markers at least 300 mm from it (the flux tests' scene).
std::vector<Vec3d> MarkerAmongNineteen() {
  std::vector<Vec3d> markers = {Vec3d(60.0, 80.0, 1600.0)};
  for (const Vec3d& m : testing::RandomMarkers(30, 78))
    if (markers.size() < 20 && glm::length(m - markers[0]) > 300.0) markers.push_back(m);
  return markers;
}

// A whole marker's flux in `camera` at the marker's depth (falling with its square), a few per cent
// apart from blob to blob (`salt`).
double WholeMarkerFlux(const Camera& camera, const Vec3d& marker, size_t salt) {
  const double depth_m = camera.DepthOf(marker) / 1000.0;
  return 1.8e6 / (depth_m * depth_m) * (1.0 + 0.04 * std::sin(2.3 * static_cast<double>(salt)));
}

// One frame of `markers` in four cameras, every view where the marker projects, with each blob's
// flux; marker 0's view in camera 2 is `offset_px` off, holds `share` of a whole marker's flux and
// has the stated uncertainty and recentred flag given.
struct FrameWithAFaintView {
  std::vector<std::vector<Vec2d>> points;
  std::vector<std::vector<double>> uncertainty, flux;
  std::vector<std::vector<uint8_t>> recentred;
  FrameWithAFaintView(const Rig& rig, std::span<const Vec3d> markers, double share, const Vec2d& offset_px,
                      double uncertainty_px, uint8_t recentred_flag)
      : points(4), uncertainty(4), flux(4), recentred(4) {
    for (size_t m = 0; m < markers.size(); ++m) {
      for (size_t c = 0; c < 4; ++c) {
        const Vec2d p = rig[c].ProjectWorld(markers[m]);
        if (!rig[c].model.InImage(p)) continue;
        const bool faint = m == 0 && c == 2;
        const double whole = WholeMarkerFlux(rig[c], markers[m], m + c);
        points[c].push_back(faint ? p + offset_px : p);
        uncertainty[c].push_back(faint ? uncertainty_px : 0.0);
        flux[c].push_back(faint ? share * whole : whole);
        recentred[c].push_back(faint ? recentred_flag : 0);
      }
    }
  }
};

TEST(Reconstructor, AFaintRecentredViewLeavesAPointOfMoreViews) {
  // Four cameras; marker 0's view in camera 2 is a sliver recentred 1.0 px off (stated 0.37 px: it
  // stays within its tolerance and weighs little). Holding 0.3 of a whole marker's flux at its depth,
  // it leaves the point (confirmed from the other three, no view naming that blob); at 0.7 it stays.
  // A faint one the point agrees with (0.2 px off) leaves too: a sliver the detector centres is
  // 0.3-0.6 px off, within kDisagreeingCentrePx, and pulled points of whole views 5-7 mm away on the
  // rendered 4-camera walks; a whole marker's view (0.7) the point agrees with stays.
  const Rig rig = testing::ThesisRig(4);
  const std::vector<Vec3d> markers = MarkerAmongNineteen();
  Reconstructor reconstructor(rig);
  Reconstruction out;
  struct Case {
    double share, off_px;
    bool leaves;
  };
  for (const Case& cut_case : {Case{0.3, 1.0, true}, Case{0.7, 1.0, false}, Case{0.3, 0.2, true}, Case{0.7, 0.2, false}}) {
    const double share = cut_case.share;
    const FrameWithAFaintView frame(rig, markers, share, Vec2d(cut_case.off_px, 0.0), 0.37, 1);
    const auto& [points, uncertainty, flux, recentred] = frame;
    const Vec2d cut_px = rig[2].ProjectWorld(markers[0]) + Vec2d(cut_case.off_px, 0.0);
    auto views_of_marker0 = [&](bool* names_cut_blob) {
      for (const Marker3D& m : out.markers) {
        if (m.status != MarkerStatus::kConfirmed || glm::length(m.position - markers[0]) > 1.0) continue;
        *names_cut_blob = false;
        for (const MarkerView& v : out.ViewsOf(m)) *names_cut_blob |= v.camera == 2 && glm::length(points[2][v.index] - cut_px) < 1e-9;
        return static_cast<int>(m.num_views);
      }
      return 0;
    };
    bool names_cut_blob = false;
    reconstructor.Reconstruct(points, &out, {}, {}, uncertainty);  // without the flux: all four views
    EXPECT_EQ(views_of_marker0(&names_cut_blob), 4) << share;
    EXPECT_TRUE(names_cut_blob) << share;
    reconstructor.Reconstruct(points, &out, {}, {}, uncertainty, {}, flux, recentred);
    EXPECT_EQ(views_of_marker0(&names_cut_blob), cut_case.leaves ? 3 : 4) << share << " " << cut_case.off_px;
    EXPECT_EQ(names_cut_blob, !cut_case.leaves) << share << " " << cut_case.off_px;
    for (const Marker3D& m : out.markers) {  // every confirmed point is a marker's
      if (m.status != MarkerStatus::kConfirmed) continue;
      EXPECT_LT(NearestDistance(markers, m.position), 0.5) << share;
    }
  }
}

TEST(Reconstructor, AFaintPlainViewLeavesAPointOfMoreViews) {
  // Four cameras; marker 0's view in camera 2 is a plain blob (not recentred, no stated uncertainty)
  // 0.7 px off: the sliver a limb leaves, its centroid on the visible part. Holding 0.3 of a whole
  // marker's flux at its depth, it leaves the point, which stands on the other three (within 0.05 mm
  // of the marker, against 0.3 mm or more with it); at 0.7 of the flux it stays.
  const Rig rig = testing::ThesisRig(4);
  const std::vector<Vec3d> markers = MarkerAmongNineteen();
  Reconstructor reconstructor(rig);
  Reconstruction out;
  for (const double share : {0.3, 0.7}) {
    const FrameWithAFaintView frame(rig, markers, share, Vec2d(0.5, 0.5), 0.0, 0);
    const auto& [points, uncertainty, flux, recentred] = frame;
    auto marker0 = [&]() -> const Marker3D* {
      for (const Marker3D& m : out.markers)
        if (m.status == MarkerStatus::kConfirmed && glm::length(m.position - markers[0]) < 5.0) return &m;
      return nullptr;
    };
    reconstructor.Reconstruct(points, &out, {}, {}, uncertainty);  // without the flux: all four views
    ASSERT_NE(marker0(), nullptr);
    EXPECT_EQ(marker0()->num_views, 4u);
    const double error_with_the_sliver = glm::length(marker0()->position - markers[0]);
    EXPECT_GT(error_with_the_sliver, 0.3) << "the premise: the sliver's view pulls the point off";
    reconstructor.Reconstruct(points, &out, {}, {}, uncertainty, {}, flux, recentred);
    ASSERT_NE(marker0(), nullptr) << share;
    EXPECT_EQ(marker0()->num_views, share < kFaintRecentredFluxShare ? 3u : 4u) << share;
    if (share < kFaintRecentredFluxShare)
      EXPECT_LT(glm::length(marker0()->position - markers[0]), 0.05) << share;
    else
      EXPECT_NEAR(glm::length(marker0()->position - markers[0]), error_with_the_sliver, 1e-9) << share;
    for (const Marker3D& m : out.markers) {  // every other confirmed point is a marker's
      if (m.status != MarkerStatus::kConfirmed || glm::length(m.position - markers[0]) < 5.0) continue;
      EXPECT_LT(NearestDistance(markers, m.position), 0.5) << share;
    }
  }
}

TEST(Reconstructor, ReprojectionErrorRulesOutAClearlyWorseGhost) {
  Camera left{"left", CameraModel{640, 480, 600, 600, 319.5, 239.5, {}},
              Rigid3::LookAt(Vec3d(3000, -500, 1000), Vec3d(0, -500, 1000), Vec3d(0, 0, 1))};
  Camera right = left;
  right.name = "right";
  right.cam_from_world = Rigid3::LookAt(Vec3d(3000, 500, 1000), Vec3d(0, 500, 1000), Vec3d(0, 0, 1));
  const Rig rig({left, right});
  // Marker B is 1.2 px lower than A in the images: within the epipolar tolerance (1.5 px) of
  // A's line, but much worse than the true pairing.
  const Vec3d a(0, -200, 1200);
  const Vec3d b(0, 150, 1200 - 1.2 * 3000.0 / 600.0);
  Reconstruction out;
  Reconstructor reconstructor(rig);
  reconstructor.Reconstruct(Observe(rig, {a, b}, 0.0, 1), &out);
  ASSERT_EQ(out.markers.size(), 2u);
  for (const Marker3D& m : out.markers) {
    EXPECT_EQ(m.status, MarkerStatus::kConfirmed);
    EXPECT_LT(NearestDistance({a, b}, m.position), 1e-3);
  }
  EXPECT_EQ(reconstructor.stats().ruled_out, 2u);
}

TEST(Reconstructor, AMarkerSeenByOneCameraGivesNoConfirmedPoint) {
  const Rig rig = testing::ThesisRig(2);
  const Vec3d x(0, 0, 1000);
  std::vector<std::vector<Vec2d>> points(2);
  points[0].push_back(rig[0].ProjectWorld(x));
  Reconstruction out;
  Reconstructor reconstructor(rig);
  reconstructor.Reconstruct(points, &out);
  EXPECT_TRUE(out.markers.empty());
}

TEST(Reconstructor, ViewsNameTheCamerasAndTheDetectorIndices) {
  const Rig rig = testing::ThesisRig(3);
  const std::vector<Vec3d> markers{Vec3d(0, 0, 1000)};
  std::vector<std::vector<int>> truth;
  auto points = Observe(rig, markers, 0.0, 3, &truth);
  std::vector<std::vector<uint32_t>> index_of{{7}, {3}, {11}};
  Reconstruction out;
  Reconstructor reconstructor(rig);
  reconstructor.Reconstruct(points, &out, index_of);
  ASSERT_EQ(out.markers.size(), 1u);
  const auto views = out.ViewsOf(out.markers[0]);
  ASSERT_EQ(views.size(), 3u);
  EXPECT_EQ(views[0].camera, 0);
  EXPECT_EQ(views[0].index, 7u);
  EXPECT_EQ(views[2].index, 11u);
  EXPECT_LT(views[1].residual_px, 1e-6);
}

TEST(Reconstructor, VolumeLimitsDropCandidatesOutside) {
  const Rig rig = testing::ThesisRig(2);
  ReconstructorOptions options;
  options.use_volume = true;
  options.volume_min_mm = Vec3d(-1000, -1000, 0);
  options.volume_max_mm = Vec3d(1000, 1000, 2000);
  Reconstructor reconstructor(rig, options);
  Reconstruction out;
  reconstructor.Reconstruct(Observe(rig, {Vec3d(0, 0, 1000), Vec3d(1500, 0, 1000)}, 0.0, 1), &out);
  ASSERT_EQ(out.markers.size(), 1u);
  EXPECT_LT(glm::length(out.markers[0].position - Vec3d(0, 0, 1000)), 1e-3);
  options.volume_max_mm = Vec3d(-2000, 0, 0);
  EXPECT_THROW(Reconstructor(rig, options), std::invalid_argument);
  EXPECT_THROW(Reconstructor(Rig({rig[0]})), std::invalid_argument);
}

TEST(Reconstructor, NoAllocationAfterWarmUp) {
  const Rig rig = testing::ThesisRig(4);
  Reconstructor reconstructor(rig);
  std::vector<std::vector<std::vector<Vec2d>>> frames;
  for (uint64_t f = 0; f < 5; ++f) frames.push_back(Observe(rig, testing::RandomMarkers(40, 900 + f), 0.03, f));
  // With each blob's flux and every fourth a recentred cut disc (the whole-marker flux learnt per
  // frame into reused scratch).
  std::vector<std::vector<std::vector<double>>> fluxes;
  std::vector<std::vector<std::vector<uint8_t>>> recentred;
  for (const auto& points : frames) {
    fluxes.emplace_back(points.size());
    recentred.emplace_back(points.size());
    for (size_t c = 0; c < points.size(); ++c)
      for (size_t p = 0; p < points[c].size(); ++p) {
        fluxes.back()[c].push_back(p % 4 == 0 ? 300.0 : 1500.0);
        recentred.back()[c].push_back(p % 4 == 0 ? 1 : 0);
      }
  }
  Reconstruction out;
  for (int warm = 0; warm < 2; ++warm)
    for (size_t f = 0; f < frames.size(); ++f) {
      reconstructor.Reconstruct(frames[f], &out);
      reconstructor.Reconstruct(frames[f], &out, {}, {}, {}, {}, fluxes[f], recentred[f]);
    }
  const long before = testing::g_allocations.load();
  for (size_t f = 0; f < frames.size(); ++f) {
    reconstructor.Reconstruct(frames[f], &out);
    reconstructor.Reconstruct(frames[f], &out, {}, {}, {}, {}, fluxes[f], recentred[f]);
  }
  EXPECT_EQ(testing::g_allocations.load() - before, 0);
}

}  // namespace
}  // namespace irmocap
