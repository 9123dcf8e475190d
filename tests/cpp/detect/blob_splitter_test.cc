#include "irmocap/detect/blob_splitter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "irmocap/detect/blob_detector.h"
#include "irmocap/source/synthetic.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

constexpr double kFocalPx = 620.0;
constexpr double kMarkerRadiusMm = 7.0;

struct Rendered {
  FrameBuffer image;
  std::vector<BlobTruth> truth;
};

Rendered Render(SyntheticRenderer& renderer, const std::vector<Vec3d>& markers, uint64_t frame) {
  const CameraModel& model = renderer.rig()[0].model;
  Rendered out{FrameBuffer(model.width, model.height), {}};
  std::vector<std::vector<BlobTruth>> truth;
  renderer.Render(frame, markers, {}, {&out.image}, &truth);
  out.truth = truth[0];
  return out;
}

// Markers in a row, `spacing_radii` marker radii apart in the image, in a direction that turns
// with `k`, at a depth giving `radius_px`.
std::vector<Vec3d> MarkersInARow(const Rig& rig, int count, double spacing_radii, double radius_px, int k) {
  const Vec3d centre = rig[0].CenterInWorld();
  const Vec3d look = glm::normalize(rig[0].cam_from_world.Inverse().rotation * Vec3d(0, 0, 1));
  const double depth = kFocalPx * kMarkerRadiusMm / radius_px;
  const Vec3d first = centre + look * depth + Vec3d(-200.0 + 10.0 * (k % 40), 0.0, -150.0 + 8.0 * (k % 37));
  const Vec3d right = glm::normalize(glm::cross(look, Vec3d(0, 0, 1)));
  const Vec3d up = glm::normalize(glm::cross(right, look));
  const double angle = 0.37 * k;
  const Vec3d along = std::cos(angle) * right + std::sin(angle) * up;
  std::vector<Vec3d> markers;
  for (int i = 0; i < count; ++i) markers.push_back(first + along * (i * spacing_radii * kMarkerRadiusMm));
  return markers;
}

struct SplitScore {
  int blobs = 0, split_as_expected = 0, missed = 0;
  int one_marker = 0;  // reported as one (unmerged) marker: a position between the markers
  double sum_sq_px = 0.0;
  int centres = 0;
  double Rms() const { return std::sqrt(sum_sq_px / std::max(1, centres)); }
};

SplitScore ScoreRows(int count, double spacing_radii, const SyntheticOptions& options, int trials) {
  const Rig rig = testing::ThesisRig(2, kFocalPx);
  std::mt19937 random(5);
  std::uniform_real_distribution<double> radius(2.0, 5.0);
  SplitScore score;
  BlobDetector plain(BlobDetectorOptions{.split_merged = false});
  BlobDetector splitting;
  std::vector<Marker2D> found;
  SyntheticRenderer renderer(Rig({rig[0]}), options);
  for (int k = 0; k < trials; ++k) {
    const Rendered r = Render(renderer, MarkersInARow(rig, count, spacing_radii, radius(random), k), static_cast<uint64_t>(k));
    bool all_visible = true;
    for (const BlobTruth& t : r.truth) all_visible &= t.state == BlobState::kVisible;
    if (!all_visible) continue;
    plain.Detect(r.image.View(), nullptr, &found);
    if (found.size() != 1) continue;  // not merged at this spacing and blur: not a test of the splitter
    ++score.blobs;
    splitting.Detect(r.image.View(), nullptr, &found);
    if (found.size() != static_cast<size_t>(count)) {
      ++score.missed;
      score.one_marker += found.size() == 1 && !found[0].merged;
      continue;
    }
    ++score.split_as_expected;
    for (const BlobTruth& t : r.truth) {
      double best = 1e9;
      for (const Marker2D& m : found) best = std::min(best, glm::length(m.pixel - t.pixel));
      score.sum_sq_px += best * best;
      ++score.centres;
    }
  }
  return score;
}

SyntheticOptions Blooming() {
  SyntheticOptions options;
  options.psf_sigma_px = 1.0;  // a bright marker's halo: touching blobs at 1.5 diameters
  return options;
}

TEST(BlobSplitter, TwoMarkersOneAndAHalfDiametersApartSplitWithinATenthOfAPixel) {
  const SplitScore s = ScoreRows(2, 3.0, Blooming(), 120);
  std::printf("2 markers 1.5 diameters apart: %d merged blobs, %d split, centre RMS %.4f px\n", s.blobs,
              s.split_as_expected, s.Rms());
  ASSERT_GE(s.blobs, 60) << "the pairs must touch in the image";
  EXPECT_EQ(s.missed, 0);
  EXPECT_LE(s.Rms(), 0.1);
}

TEST(BlobSplitter, OverlappingPairsAndRowsOfThree) {
  struct Case {
    int count;
    double spacing_radii;
    double max_rms_px;
    double min_split_fraction;
  };
  // Spacing in radii: 2 = the discs touch; 1.2 = they overlap by 40 % of a diameter. What is
  // not split stays merged: never one marker between the two.
  for (const Case& c : {Case{2, 2.0, 0.06, 0.95}, Case{2, 1.5, 0.1, 0.9}, Case{2, 1.2, 0.2, 0.85},
                        Case{3, 2.2, 0.06, 0.95}}) {
    const SplitScore s = ScoreRows(c.count, c.spacing_radii, SyntheticOptions{}, 120);
    std::printf("%d markers %.1f radii apart: %d merged blobs, %d split, %d one marker, centre RMS %.4f px\n", c.count,
                c.spacing_radii, s.blobs, s.split_as_expected, s.one_marker, s.Rms());
    ASSERT_GE(s.blobs, 60);
    EXPECT_GE(s.split_as_expected, c.min_split_fraction * s.blobs) << c.count << " markers " << c.spacing_radii;
    EXPECT_LE(s.Rms(), c.max_rms_px) << c.count << " markers " << c.spacing_radii;
    EXPECT_EQ(s.one_marker, 0) << c.count << " markers " << c.spacing_radii;
  }
}

TEST(BlobSplitter, MarkersCutByTheImageEdgeAreCentredOnTheirMirrorWindow) {
  // A marker whose disc the image's edge cuts: the plain centroid lies inside, toward the
  // visible part; the mirror window of the visible part gives the centre.
  const Rig rig = testing::ThesisRig(2, kFocalPx);
  const CameraModel& model = rig[0].model;
  const Rigid3 world_from_cam = rig[0].cam_from_world.Inverse();
  SyntheticRenderer renderer(Rig({rig[0]}), SyntheticOptions{});
  BlobDetector plain(BlobDetectorOptions{.split_merged = false}), recentring;
  std::vector<Marker2D> found;
  double plain_sq = 0.0, fitted_sq = 0.0;
  int count = 0;
  for (int k = 0; k < 80; ++k) {
    const double radius_px = 2.0 + 0.04 * k, depth = kFocalPx * kMarkerRadiusMm / radius_px;
    const double inside_px = radius_px * (0.3 + 0.6 * ((k * 7) % 10) / 10.0);  // centre to edge
    Vec2d pixel(model.cx + 37.0 * std::sin(k), model.cy + 29.0 * std::cos(k));
    switch (k % 4) {
      case 0: pixel.x = -0.5 + inside_px; break;
      case 1: pixel.y = -0.5 + inside_px; break;
      case 2: pixel.x = model.width - 0.5 - inside_px; break;
      default: pixel.y = model.height - 0.5 - inside_px; break;
    }
    const Vec3d in_cam((pixel.x - model.cx) / model.fx * depth, (pixel.y - model.cy) / model.fy * depth, depth);
    const Rendered r = Render(renderer, {world_from_cam * in_cam}, static_cast<uint64_t>(k));
    if (r.truth[0].state != BlobState::kVisible) continue;
    plain.Detect(r.image.View(), nullptr, &found);
    if (found.size() != 1) continue;
    const double plain_error = glm::length(found[0].pixel - r.truth[0].pixel);
    recentring.Detect(r.image.View(), nullptr, &found);
    ASSERT_EQ(found.size(), 1u) << "one marker, not split";
    EXPECT_TRUE(found[0].truncated);
    EXPECT_FALSE(found[0].merged);
    const double error = glm::length(found[0].pixel - r.truth[0].pixel);
    EXPECT_LE(error, std::max(0.05, 3.0 * found[0].uncertainty_px));
    plain_sq += plain_error * plain_error;
    fitted_sq += error * error;
    ++count;
  }
  const double plain_rms = std::sqrt(plain_sq / count), fitted_rms = std::sqrt(fitted_sq / count);
  std::printf("markers cut by the image edge: %d, centroid RMS %.3f px, mirror window RMS %.3f px\n", count, plain_rms,
              fitted_rms);
  ASSERT_GE(count, 60);
  EXPECT_LE(fitted_rms, 0.1);
  EXPECT_GE(plain_rms, 3.0 * fitted_rms);
}

// One marker of `radius_px` behind a capsule (a forearm) halfway to the camera whose edge
// crosses the disc `edge_px` from its centre (negative: before it), the limb's direction in the
// image turning with `k`.
BlobTruth RenderBehindALimb(SyntheticRenderer& renderer, double radius_px, double edge_px, int k, FrameBuffer* image) {
  const Camera& camera = renderer.rig()[0];
  const Rigid3 world_from_cam = camera.cam_from_world.Inverse();
  const double depth = kFocalPx * kMarkerRadiusMm / radius_px;
  const Vec3d marker_in_cam(-60.0 + 2.0 * k, 40.0 - 1.5 * k, depth);
  const double limb_depth = 0.5 * depth, limb_radius_mm = 40.0;
  const double half_width_px = kFocalPx * limb_radius_mm / limb_depth;
  const double angle = 0.5 * k;
  const Vec2d across(std::cos(angle), std::sin(angle)), along(-std::sin(angle), std::cos(angle));
  const Vec2d marker_px(kFocalPx * marker_in_cam.x / depth, kFocalPx * marker_in_cam.y / depth);  // from the principal point
  const Vec2d limb_px = marker_px + across * (edge_px + half_width_px);
  auto in_world = [&](const Vec2d& px, double z) { return world_from_cam * Vec3d(px.x / kFocalPx * z, px.y / kFocalPx * z, z); };
  const Capsule limb{in_world(limb_px - along * 200.0, limb_depth), in_world(limb_px + along * 200.0, limb_depth), limb_radius_mm};
  std::vector<std::vector<BlobTruth>> truth;
  renderer.Render(static_cast<uint64_t>(k), {world_from_cam * marker_in_cam}, {limb}, {image}, &truth);
  return truth[0][0];
}

TEST(BlobSplitter, AMarkerPartlyBehindALimbIsCentredOnItsWholeDisc) {
  // A capsule (a forearm) halfway to the camera hides one side of a marker of 4-6 px radius:
  // the blob is a disc cut by a line. Its centroid lies on the visible part; the crescent fit
  // finds the disc's centre.
  const Rig rig = testing::ThesisRig(2, kFocalPx);
  const Camera& camera = rig[0];
  SyntheticOptions options;
  options.partial_occlusion = true;
  SyntheticRenderer renderer(Rig({camera}), options);
  BlobDetector plain(BlobDetectorOptions{.split_merged = false}), fitting(BlobDetectorOptions{.crescents = true}),
      cautious;  // (crescents off, the default: such a blob stays merged)
  std::vector<Marker2D> found;
  double plain_sq = 0.0, fitted_sq = 0.0;
  int count = 0, crescents = 0;
  for (int k = 0; k < 60; ++k) {
    const double radius_px = 4.0 + 2.0 * (k % 5) / 4.0;
    // The limb's edge crosses the disc between 0.4 radii before and 0.5 after its centre.
    const double edge_px = radius_px * (-0.4 + 0.9 * ((k * 7) % 10) / 9.0);
    FrameBuffer image(camera.model.width, camera.model.height);
    const BlobTruth t = RenderBehindALimb(renderer, radius_px, edge_px, k, &image);
    if (t.state != BlobState::kVisible || t.visible_fraction > 0.85 || t.visible_fraction < 0.5) continue;
    plain.Detect(image.View(), nullptr, &found);
    if (found.size() != 1) continue;
    const double plain_error = glm::length(found[0].pixel - t.pixel);
    cautious.Detect(image.View(), nullptr, &found);
    EXPECT_TRUE(found.size() == 1 && (found[0].merged || glm::length(found[0].pixel - t.pixel) < 0.5))
        << "without crescents: merged (or round enough to be centred), never split";
    fitting.Detect(image.View(), nullptr, &found);
    ++count;
    EXPECT_EQ(found.size(), 1u) << "a crescent is one marker, not " << found.size() << " (visible " << t.visible_fraction
                                << ", radius " << t.radius_px << " px)";
    if (found.size() != 1 || !found[0].truncated) continue;  // not taken for a crescent (round enough, or merged)
    ++crescents;
    const double error = glm::length(found[0].pixel - t.pixel);
    plain_sq += plain_error * plain_error;
    fitted_sq += error * error;
  }
  const double plain_rms = std::sqrt(plain_sq / std::max(1, crescents)), fitted_rms = std::sqrt(fitted_sq / std::max(1, crescents));
  std::printf("markers 50-85 %% visible behind a limb: %d, %d centred as crescents: centroid RMS %.3f px, crescent fit RMS %.3f px\n",
              count, crescents, plain_rms, fitted_rms);
  ASSERT_GE(count, 25);
  EXPECT_GE(crescents, count * 2 / 3);
  EXPECT_LE(fitted_rms, 0.3);
  EXPECT_GE(plain_rms, 2.0 * fitted_rms);
}

TEST(BlobSplitter, AMarkerPredictedBehindALimbIsOneMarkerAtItsCentre) {
  // The previous frames predict one marker in the blob (0.1 px off): a small marker whose disc
  // the limb cuts a little is that marker (without the prediction it stays merged, lost, unless
  // its lopsided shape tells it from a pair: CutDiscCentre), a large one is centred as a crescent
  // (crescents off: the prediction tells it from a pair).
  const Rig rig = testing::ThesisRig(2, kFocalPx);
  SyntheticOptions options;
  options.partial_occlusion = true;
  SyntheticRenderer renderer(Rig({rig[0]}), options);
  BlobDetector detector;
  std::vector<Marker2D> found;
  int merged_without = 0, small = 0, large = 0;
  double small_sq = 0.0, large_sq = 0.0;
  for (int k = 0; k < 160; ++k) {
    const bool is_small = k % 2 == 0;
    const double radius_px = is_small ? 1.2 + 1.3 * (k % 9) / 8.0 : 4.0 + 2.0 * (k % 5) / 4.0;
    const double edge_px = is_small ? radius_px * (0.5 + 0.5 * ((k * 7) % 10) / 9.0)   // 80-99 % visible
                                    : radius_px * (-0.4 + 0.9 * ((k * 7) % 10) / 9.0);  // 50-85 %
    FrameBuffer image(rig[0].model.width, rig[0].model.height);
    const BlobTruth t = RenderBehindALimb(renderer, radius_px, edge_px, k, &image);
    if (t.state != BlobState::kVisible || t.visible_fraction < 0.5 || t.visible_fraction > 0.99) continue;
    detector.Detect(image.View(), nullptr, &found);
    if (found.size() != 1 || !(found[0].merged || found[0].truncated)) continue;  // round enough already
    ++merged_without;
    const std::vector<Vec2d> predicted = {t.pixel + Vec2d(0.07, -0.07)};
    detector.Detect(image.View(), nullptr, &found, &predicted);
    ASSERT_EQ(found.size(), 1u) << "one marker predicted, one found";
    if (found[0].merged) continue;
    const double error = glm::length(found[0].pixel - t.pixel);
    (is_small ? small_sq : large_sq) += error * error;
    ++(is_small ? small : large);
  }
  const double small_rms = std::sqrt(small_sq / std::max(1, small)), large_rms = std::sqrt(large_sq / std::max(1, large));
  std::printf("predicted markers behind a limb, flagged merged without the prediction: %d; with it %d small (RMS %.3f px), "
              "%d large (RMS %.3f px)\n", merged_without, small, small_rms, large, large_rms);
  // The rest stay merged: small discs a fifth of which is hidden, whose centroid lies farther
  // from the prediction than a second marker would pull it (kOnePredictedMarkerPx).
  EXPECT_GE(small + large, merged_without * 2 / 3);
  ASSERT_GE(small, 10);
  ASSERT_GE(large, 15);
  EXPECT_LE(small_rms, 0.3);
  EXPECT_LE(large_rms, 0.3);
}

TEST(BlobSplitter, ASmallMarkerBehindALimbIsCentredOnItsWholeDiscWithoutAPrediction) {
  // Discs of 1-2 px radius that a limb cuts (60-97 % visible) look merged by their shape; lopsided
  // across their narrow axis, they are one marker centred on the whole disc, not on the visible
  // part (issue 15: crescents <= 0.3 px), with no prediction to tell them from a pair.
  const Rig rig = testing::ThesisRig(2, kFocalPx);
  SyntheticOptions options;
  options.partial_occlusion = true;
  SyntheticRenderer renderer(Rig({rig[0]}), options);
  BlobDetector detector;
  std::vector<Marker2D> found;
  int merged_by_shape = 0, centred = 0;
  double sum_sq = 0.0;
  for (int k = 0; k < 200; ++k) {
    const double radius_px = 1.0 + 1.0 * (k % 11) / 10.0;
    const double edge_px = radius_px * (0.3 + 0.65 * ((k * 7) % 13) / 12.0);
    FrameBuffer image(rig[0].model.width, rig[0].model.height);
    const BlobTruth t = RenderBehindALimb(renderer, radius_px, edge_px, k, &image);
    if (t.state != BlobState::kVisible || t.visible_fraction < 0.6 || t.visible_fraction > 0.97) continue;
    detector.Detect(image.View(), nullptr, &found);
    if (found.size() != 1 || found[0].roundness >= BlobDetectorOptions{}.merged_roundness ||
        found[0].area_px < BlobDetectorOptions{}.min_merged_area_px)
      continue;
    ++merged_by_shape;
    if (found[0].merged) continue;
    EXPECT_TRUE(found[0].truncated);
    EXPECT_GT(found[0].uncertainty_px, 0.0);
    sum_sq += glm::dot(found[0].pixel - t.pixel, found[0].pixel - t.pixel);
    ++centred;
  }
  const double rms = std::sqrt(sum_sq / std::max(1, centred));
  std::printf("small markers behind a limb, merged by their shape: %d; centred on the whole disc: %d (RMS %.3f px)\n",
              merged_by_shape, centred, rms);
  ASSERT_GE(merged_by_shape, 20);
  EXPECT_GE(centred, merged_by_shape / 2);
  EXPECT_LE(rms, 0.2);
}

// Discs of 1-2 px radius a limb cuts, one per image, the cut turning with k: visit(k, image, truth)
// for each of `trials` whose visible fraction lies in `visible`. The limb's edge lies
// `edge_radii` (from, to) radii from the disc's centre, towards the limb (negative: past it).
struct CutDiscRange {
  double edge_from_radii = 0.1, edge_to_radii = 0.95;  // 50-97 % visible
  double min_visible = 0.5, max_visible = 0.97;
};
template <typename Visit>
void ForEachSmallCutDisc(int trials, Visit visit, CutDiscRange range = {}) {
  const Rig rig = testing::ThesisRig(2, kFocalPx);
  SyntheticOptions options;
  options.partial_occlusion = true;
  SyntheticRenderer renderer(Rig({rig[0]}), options);
  for (int k = 0; k < trials; ++k) {
    const double radius_px = 1.0 + 1.0 * (k % 11) / 10.0;
    const double edge_px =
        radius_px * (range.edge_from_radii + (range.edge_to_radii - range.edge_from_radii) * ((k * 7) % 13) / 12.0);
    FrameBuffer image(rig[0].model.width, rig[0].model.height);
    const BlobTruth t = RenderBehindALimb(renderer, radius_px, edge_px, k, &image);
    if (t.state != BlobState::kVisible || t.visible_fraction < range.min_visible || t.visible_fraction > range.max_visible)
      continue;
    visit(k, image, t);
  }
}

TEST(BlobSplitter, ASmallMarkerBehindALimbThatLooksMergedIsCentredOnThePredictionsSide) {
  // The small cut discs the detector leaves merged by itself (barely lopsided: it cannot tell the
  // cut's side; or thinner than roundness 0.66), with the previous frames' prediction inside
  // (0.15 px off the truth, as constant velocity predicts a walk): one marker centred on its whole
  // disc, not on its visible part (issue 15: with the thesis' two cameras these markers were lost).
  BlobDetector detector;
  std::vector<Marker2D> found;
  int left_merged = 0, centred = 0;
  double sum_sq = 0.0, centroid_sq = 0.0;
  ForEachSmallCutDisc(400, [&](int k, const FrameBuffer& image, const BlobTruth& t) {
    detector.Detect(image.View(), nullptr, &found);
    if (found.size() != 1 || !found[0].merged || found[0].area_px > 30.0) return;
    ++left_merged;
    const Vec2d centroid = found[0].pixel;
    const std::vector<Vec2d> predicted = {t.pixel + 0.15 * Vec2d(std::cos(1.3 * k), std::sin(1.3 * k))};
    detector.Detect(image.View(), nullptr, &found, &predicted);
    ASSERT_EQ(found.size(), 1u);
    if (found[0].merged) return;
    EXPECT_TRUE(found[0].truncated && !found[0].split);
    EXPECT_GT(found[0].uncertainty_px, 0.0);
    sum_sq += glm::dot(found[0].pixel - t.pixel, found[0].pixel - t.pixel);
    centroid_sq += glm::dot(centroid - t.pixel, centroid - t.pixel);
    ++centred;
  });
  const double rms = std::sqrt(sum_sq / std::max(1, centred)), centroid_rms = std::sqrt(centroid_sq / std::max(1, centred));
  std::printf("small cut discs left merged without a prediction: %d; centred with one: %d (RMS %.3f px; their "
              "centroids %.3f px)\n", left_merged, centred, rms, centroid_rms);
  ASSERT_GE(left_merged, 20);
  EXPECT_GE(centred, left_merged / 2);
  EXPECT_LE(rms, 0.2);
  EXPECT_LT(rms, 0.75 * centroid_rms);
}

TEST(BlobSplitter, ASmallCutDiscWithNoPredictionStaysMergedButMayBeOneMarker) {
  // The small cut discs the detector leaves merged and no prediction reaches (no marker followed
  // there yet): still merged (they may be two touching markers), but flagged as maybe one cut disc
  // at the centroid (Marker2D::MayBeOneCutDisc) with the uncertainty of the cut-disc model's shift,
  // which the centroid's error stays within (the reconstruction weighs such a view by it). With
  // two markers predicted inside, the blob is two: no such flag. Each carries its narrow axis
  // (cut_shift_px): the true centre lies along it from the centroid, hardly across it.
  BlobDetector detector;
  std::vector<Marker2D> found;
  int left_merged = 0, may_be_one = 0, within_three_sigma = 0, with_axis = 0;
  double sum_sq = 0.0, sum_sq_sigma = 0.0, sum_sq_across = 0.0, sum_sq_along = 0.0;
  ForEachSmallCutDisc(400, [&](int /*k*/, const FrameBuffer& image, const BlobTruth& t) {
    detector.Detect(image.View(), nullptr, &found);
    if (found.size() != 1 || !found[0].merged || found[0].area_px > 30.0) return;
    ++left_merged;
    if (!found[0].MayBeOneCutDisc()) return;
    ++may_be_one;
    const double error = glm::length(found[0].pixel - t.pixel);
    sum_sq += error * error;
    sum_sq_sigma += found[0].uncertainty_px * found[0].uncertainty_px;
    within_three_sigma += error <= 3.0 * std::hypot(found[0].uncertainty_px, 0.1);
    // Its narrow axis (cut_shift_px, the model's shift long): the true centre lies on it, off the
    // centroid along it, not across it (the other camera's epipolar line places it there).
    const Vec2d shift = found[0].cut_shift_px;
    if (glm::length(shift) > 0.0) {
      ++with_axis;
      const Vec2d axis = glm::normalize(shift);
      const Vec2d off = t.pixel - found[0].pixel;
      sum_sq_across += std::pow(off.x * axis.y - off.y * axis.x, 2);
      sum_sq_along += std::pow(glm::dot(off, axis), 2);
      EXPECT_GE(found[0].uncertainty_px, glm::length(shift) - 1e-12) << "the stated uncertainty is at least the shift";
    }
    const std::vector<Vec2d> two = {t.pixel + Vec2d(0.4, 0.0), t.pixel - Vec2d(0.4, 0.0)};
    detector.Detect(image.View(), nullptr, &found, &two);
    for (const Marker2D& m : found) EXPECT_FALSE(m.MayBeOneCutDisc()) << "two markers predicted inside";
  });
  const double rms = std::sqrt(sum_sq / std::max(1, may_be_one)), sigma_rms = std::sqrt(sum_sq_sigma / std::max(1, may_be_one));
  std::printf("small cut discs left merged without a prediction: %d; may be one cut disc: %d (centroid error RMS %.3f px, "
              "stated %.3f px; within 3 sigma %d)\n", left_merged, may_be_one, rms, sigma_rms, within_three_sigma);
  const double across_rms = std::sqrt(sum_sq_across / std::max(1, with_axis));
  const double along_rms = std::sqrt(sum_sq_along / std::max(1, with_axis));
  std::printf("with their narrow axis: %d; the true centre off the centroid along it %.3f px RMS, across it %.3f px\n",
              with_axis, along_rms, across_rms);
  ASSERT_GE(left_merged, 20);
  EXPECT_GE(may_be_one, left_merged * 3 / 4);
  EXPECT_GE(within_three_sigma, may_be_one * 9 / 10);
  EXPECT_EQ(with_axis, may_be_one);
  EXPECT_LT(across_rms, 0.5 * along_rms) << "the axis is not the narrow one";
}

TEST(BlobSplitter, ACutDiscItsOnePredictedMarkerDoesNotCentreMayStillBeOneMarker) {
  // The small cut discs the detector leaves merged and flags as maybe one cut disc without a prediction.
  // With the one predicted marker inside lying 0.8 px across the narrow axis from the centroid (its
  // cut-disc centre, on the axis, lies beyond kPredictedCutDiscGatePx of it: not centred), the blob is
  // still maybe one cut disc, with the same centroid, axis and shift as without the prediction: the
  // prediction says nothing against it (before, such a blob gave no position, and with two cameras the
  // marker was lost where frame by frame it was placed on its axis).
  BlobDetector detector;
  std::vector<Marker2D> found;
  int may_be_one = 0, kept = 0;
  ForEachSmallCutDisc(400, [&](int /*k*/, const FrameBuffer& image, const BlobTruth& /*t*/) {
    detector.Detect(image.View(), nullptr, &found);
    if (found.size() != 1 || !found[0].MayBeOneCutDisc() || glm::length(found[0].cut_shift_px) == 0.0) return;
    const Marker2D alone = found[0];
    const Vec2d axis = glm::normalize(alone.cut_shift_px);
    const std::vector<Vec2d> across = {alone.pixel + 0.8 * Vec2d(-axis.y, axis.x)};
    ++may_be_one;
    detector.Detect(image.View(), nullptr, &found, &across);
    ASSERT_EQ(found.size(), 1u);
    if (!found[0].merged) return;  // (centred by the splitter's answer: not this rule's)
    EXPECT_TRUE(found[0].MayBeOneCutDisc()) << "one predicted marker inside that does not centre it";
    kept += found[0].MayBeOneCutDisc() && glm::length(found[0].pixel - alone.pixel) < 1e-12 &&
            glm::length(found[0].cut_shift_px - alone.cut_shift_px) < 1e-12;
  });
  std::printf("maybe one cut disc alone: %d; still so with one predicted marker 0.8 px across its axis: %d\n", may_be_one, kept);
  ASSERT_GE(may_be_one, 20);
  EXPECT_GE(kept, may_be_one * 3 / 4);
}

// The centroid of the pixels at or above `threshold`, weighted as the detector weighs them (an
// image holding one blob: the centroid the detector starts from).
Vec2d IntensityCentroid(const FrameBuffer& image, int threshold) {
  const ImageView view = image.View();
  double sum_w = 0.0, sum_x = 0.0, sum_y = 0.0;
  for (int y = 0; y < view.height; ++y) {
    for (int x = 0; x < view.width; ++x) {
      const int v = view.At(x, y);
      if (v < threshold) continue;
      sum_w += v - threshold + 1;
      sum_x += (v - threshold + 1) * x;
      sum_y += (v - threshold + 1) * y;
    }
  }
  return Vec2d(sum_x / sum_w, sum_y / sum_w);
}

TEST(BlobSplitter, ALopsidedSliverOfASmallMarkerIsCentredWithoutAPrediction) {
  // A limb hides more than half of a small marker (1-2 px radius, 25-50 % visible): a sliver, its
  // roundness 0.5-0.66. Where it is strongly lopsided across its narrow axis (kSliverSkewness), it is
  // one marker, centred on its whole disc from its shape alone (before, it stayed merged: with two
  // cameras and the other view's epipolar line along its axis, the point lay 6-8 mm off in depth).
  // Those not lopsided enough stay maybe one cut disc; touching pairs never pass (the test below).
  // Measured: 38 of 233 slivers centred, 0.47 px RMS from the true centre against their centroids'
  // 0.85 (the cut-disc model's shift, fitted on discs at least half visible, is about half what a
  // sliver needs here; scaled up for slivers it lost recall on the rendered walks, whose noisy,
  // blurred slivers it fits better: 0.32 px median there).
  BlobDetector detector;
  std::vector<Marker2D> found;
  int slivers = 0, centred = 0, left_maybe_one = 0;
  double sum_sq = 0.0, centroid_sq = 0.0;
  const CutDiscRange slivers_only{.edge_from_radii = -0.05, .edge_to_radii = -0.5, .min_visible = 0.25, .max_visible = 0.5};
  ForEachSmallCutDisc(1200, [&](int /*k*/, const FrameBuffer& image, const BlobTruth& t) {
    detector.Detect(image.View(), nullptr, &found);
    if (found.size() != 1 || found[0].split || found[0].area_px > 30.0 || found[0].roundness < 0.5 ||
        found[0].roundness >= 0.66 || !(found[0].merged || found[0].truncated))
      return;  // not a sliver merged by its shape (or split by the splitter: not this rule's)
    ++slivers;
    if (found[0].MayBeOneCutDisc()) ++left_maybe_one;
    if (found[0].merged) return;
    ++centred;
    const Vec2d centroid = IntensityCentroid(image, BlobDetectorOptions{}.threshold);
    sum_sq += glm::dot(found[0].pixel - t.pixel, found[0].pixel - t.pixel);
    centroid_sq += glm::dot(centroid - t.pixel, centroid - t.pixel);
  }, slivers_only);
  const double rms = std::sqrt(sum_sq / std::max(1, centred)), centroid_rms = std::sqrt(centroid_sq / std::max(1, centred));
  std::printf("slivers of small markers (roundness 0.5-0.66): %d; centred without a prediction: %d (RMS %.3f px; their "
              "centroids %.3f px); left maybe one cut disc: %d\n", slivers, centred, rms, centroid_rms, left_maybe_one);
  ASSERT_GE(slivers, 40);
  EXPECT_GE(centred, slivers / 8);
  EXPECT_LE(rms, 0.55);
  EXPECT_LT(rms, 0.7 * centroid_rms);
}

TEST(BlobSplitter, ASmallMarkerBehindALimbIsNotSplitInTwoWhereOneIsPredicted) {
  // A small cut disc the splitter takes apart by its shape alone (two discs explain it better than
  // one): with the one marker the previous frames predict inside, it is that marker, centred on
  // its whole disc (a split of it put one half 0.3-0.5 px off the centre and the other on nothing;
  // with two cameras the halves paired with other points).
  BlobDetector detector;
  std::vector<Marker2D> found;
  int split_alone = 0, split_predicted = 0, one_centred = 0;
  double sum_sq = 0.0;
  ForEachSmallCutDisc(1200, [&](int k, const FrameBuffer& image, const BlobTruth& t) {
    detector.Detect(image.View(), nullptr, &found);
    if (found.size() < 2) return;
    ++split_alone;
    const std::vector<Vec2d> predicted = {t.pixel + 0.15 * Vec2d(std::cos(1.3 * k), std::sin(1.3 * k))};
    detector.Detect(image.View(), nullptr, &found, &predicted);
    if (found.size() >= 2) {
      ++split_predicted;
      return;
    }
    ASSERT_EQ(found.size(), 1u);
    if (found[0].merged) return;
    ++one_centred;
    sum_sq += glm::dot(found[0].pixel - t.pixel, found[0].pixel - t.pixel);
  });
  const double rms = std::sqrt(sum_sq / std::max(1, one_centred));
  std::printf("small cut discs split in two without a prediction: %d; with one: still split %d, one marker %d "
              "(RMS %.3f px)\n", split_alone, split_predicted, one_centred, rms);
  ASSERT_GE(split_alone, 10);
  EXPECT_LE(split_predicted, split_alone / 4);
  EXPECT_LE(rms, 0.25);
}

TEST(BlobSplitter, SmallTouchingPairsAreNoMarkerBehindALimb) {
  // Two touching markers of 1-2 px radius are symmetric about their middle: never one marker
  // centred as if cut by a limb (between them), whatever their spacing (0.8-1.6 radii).
  const Rig rig = testing::ThesisRig(2, kFocalPx);
  SyntheticRenderer renderer(Rig({rig[0]}), SyntheticOptions{});
  BlobDetector detector;
  std::vector<Marker2D> found;
  // With one of them predicted (the other was hidden before), not one cut disc either: only the
  // closest pairs (0.8 radii of 1 px, the splitter's answer: their centroid lies at the
  // prediction) are taken for the predicted marker, and then centred near it, not beyond.
  int pairs = 0, taken_for_one = 0, taken_for_the_predicted = 0;
  double farthest_from_the_predicted_px = 0.0;
  for (int k = 0; k < 150; ++k) {
    const double radius_px = 1.0 + 1.0 * (k % 7) / 6.0, spacing = 0.8 + 0.8 * (k % 5) / 4.0;
    const Rendered r = Render(renderer, MarkersInARow(rig, 2, spacing, radius_px, k), static_cast<uint64_t>(k));
    if (r.truth[0].state != BlobState::kVisible || r.truth[1].state != BlobState::kVisible || r.truth[0].min_gap_px >= 0)
      continue;
    ++pairs;
    detector.Detect(r.image.View(), nullptr, &found);
    for (const Marker2D& m : found) taken_for_one += m.truncated && !m.split;
    const std::vector<Vec2d> one = {r.truth[k % 2].pixel};
    detector.Detect(r.image.View(), nullptr, &found, &one);
    for (const Marker2D& m : found) {
      if (!m.truncated || m.split) continue;
      ++taken_for_the_predicted;
      farthest_from_the_predicted_px = std::max(farthest_from_the_predicted_px, glm::length(m.pixel - one[0]));
    }
  }
  std::printf("small touching pairs: %d; taken for one marker behind a limb: %d, with one of them predicted: %d (at most "
              "%.2f px from it)\n", pairs, taken_for_one, taken_for_the_predicted, farthest_from_the_predicted_px);
  ASSERT_GE(pairs, 80);
  EXPECT_EQ(taken_for_one, 0);
  EXPECT_LE(taken_for_the_predicted, 2);
  EXPECT_LE(farthest_from_the_predicted_px, 0.4);
}

TEST(BlobSplitter, ASliverBesideAWholeMarkerGivesNoPosition) {
  // Two markers touching in the image, the second behind a limb but for a sliver (3-12 % of its
  // disc) on the first one's side: one merged blob. A second disc fitted to the sliver lies a pixel
  // or more off its marker; that part holds a tenth of the whole marker's flux or less and gives no
  // position (on a rendered walk with 4 cameras such a part made a confirmed 3D point 7.8 mm off).
  // Where the blob is split, the whole marker is found. (Slivers of 14-20 % give parts of 12-20 %
  // of the flux, some of them still reported 1.2-1.9 px off: on the walks right parts of markers
  // at least half visible hold that share too.)
  const Rig rig = testing::ThesisRig(2, kFocalPx);
  const Camera& camera = rig[0];
  const Rigid3 world_from_cam = camera.cam_from_world.Inverse();
  SyntheticOptions options;
  options.partial_occlusion = true;
  SyntheticRenderer renderer(Rig({camera}), options);
  BlobDetector plain(BlobDetectorOptions{.split_merged = false}), detector;
  std::vector<Marker2D> found;
  int blobs = 0, split = 0, wrong = 0, whole_found = 0;
  double whole_sq = 0.0;
  for (int k = 0; k < 240; ++k) {
    const double radius_px = 1.3 + 0.9 * (k % 7) / 6.0, spacing_radii = 2.2 + 0.8 * (k % 5) / 4.0;
    const double edge_px = radius_px * (-0.85 + 0.3 * ((k * 3) % 8) / 7.0);  // the limb's edge from the sliver's centre
    const double depth = kFocalPx * kMarkerRadiusMm / radius_px, angle = 0.61 * k;
    const Vec2d across(std::cos(angle), std::sin(angle)), along(-std::sin(angle), std::cos(angle));
    const Vec2d whole_px(-80.0 + 3.0 * k, 50.0 - 2.0 * k);  // from the principal point
    const Vec2d sliver_px = whole_px + across * (spacing_radii * radius_px);
    const double limb_depth = 0.5 * depth, limb_radius_mm = 40.0, half_width_px = kFocalPx * limb_radius_mm / limb_depth;
    const Vec2d limb_px = sliver_px + across * (edge_px + half_width_px);
    auto in_world = [&](const Vec2d& px, double z) { return world_from_cam * Vec3d(px.x / kFocalPx * z, px.y / kFocalPx * z, z); };
    const Capsule limb{in_world(limb_px - along * 200.0, limb_depth), in_world(limb_px + along * 200.0, limb_depth), limb_radius_mm};
    std::vector<std::vector<BlobTruth>> truth;
    FrameBuffer image(camera.model.width, camera.model.height);
    renderer.Render(static_cast<uint64_t>(k), {in_world(whole_px, depth), in_world(sliver_px, depth)}, {limb}, {&image}, &truth);
    const BlobTruth &whole = truth[0][0], &sliver = truth[0][1];
    if (whole.state != BlobState::kVisible || whole.visible_fraction < 1.0 || sliver.state != BlobState::kVisible ||
        sliver.visible_fraction < 0.03 || sliver.visible_fraction > 0.12)
      continue;
    plain.Detect(image.View(), nullptr, &found);
    if (found.size() != 1 || !found[0].merged) continue;  // not one merged blob: not this case
    ++blobs;
    detector.Detect(image.View(), nullptr, &found);
    double nearest_whole = 1e9;
    bool any_position = false;
    for (const Marker2D& m : found) {
      if (m.merged) continue;
      any_position = true;
      const double to_whole = glm::length(m.pixel - whole.pixel), to_sliver = glm::length(m.pixel - sliver.pixel);
      wrong += std::min(to_whole, to_sliver) > 1.0;
      nearest_whole = std::min(nearest_whole, to_whole);
    }
    split += any_position;
    if (nearest_whole <= 0.5) {
      ++whole_found;
      whole_sq += nearest_whole * nearest_whole;
    }
  }
  std::printf("a marker beside a sliver of another, one merged blob: %d, split %d, markers > 1 px from both centres %d, "
              "whole marker found %d (RMS %.3f px)\n", blobs, split, wrong, whole_found,
              std::sqrt(whole_sq / std::max(1, whole_found)));
  ASSERT_GE(blobs, 30);
  ASSERT_GE(split, 10);  // (the others stay merged: no position at all)
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(whole_found, split);
}

TEST(BlobSplitter, APairIsNeverTakenForTheOneMarkerPredictedInIt) {
  // Two touching markers of which the previous frames saw one (the other was hidden): not one
  // marker between them. With both predicted, both are found.
  int single = 0, pairs = 0, both_found = 0, both_found_unpredicted = 0;
  const Rig rig = testing::ThesisRig(2, kFocalPx);
  SyntheticRenderer renderer(Rig({rig[0]}), SyntheticOptions{});
  BlobDetector detector;
  std::vector<Marker2D> found;
  for (int k = 0; k < 120; ++k) {
    const double radius_px = 1.5 + 1.5 * (k % 7) / 6.0, spacing = 1.0 + 0.6 * (k % 5) / 4.0;
    const Rendered r = Render(renderer, MarkersInARow(rig, 2, spacing, radius_px, k), static_cast<uint64_t>(k));
    if (r.truth[0].state != BlobState::kVisible || r.truth[1].state != BlobState::kVisible || r.truth[0].min_gap_px >= 0)
      continue;
    ++pairs;
    const std::vector<Vec2d> one = {r.truth[0].pixel}, two = {r.truth[0].pixel, r.truth[1].pixel};
    detector.Detect(r.image.View(), nullptr, &found, &one);
    int unmerged = 0;
    for (const Marker2D& m : found) unmerged += !m.merged;
    single += unmerged == 1;
    auto both_near = [&] {
      int near = 0;
      for (const BlobTruth& t : {r.truth[0], r.truth[1]})
        for (const Marker2D& m : found) near += !m.merged && glm::length(m.pixel - t.pixel) < 0.3;
      return near == 2;
    };
    detector.Detect(r.image.View(), nullptr, &found, &two);
    both_found += both_near();
    detector.Detect(r.image.View(), nullptr, &found);
    both_found_unpredicted += both_near();
  }
  std::printf("touching pairs 1-1.6 radii apart: %d; one marker reported with one predicted: %d; both found with both "
              "predicted: %d (without a prediction: %d)\n", pairs, single, both_found, both_found_unpredicted);
  ASSERT_GE(pairs, 80);
  EXPECT_EQ(single, 0);
  EXPECT_GE(both_found, both_found_unpredicted);
}

TEST(BlobSplitter, AHandMovingThreeMetresASecondIsOneMarkerAtItsMidExposurePosition) {
  // Motion blur: a wrist marker at 3 m/s across the view, 1-4 ms exposure, 3 m and 1.5 m away
  // (0.6-5 px of smear on discs of 1.5-3 px radius): one marker, centred within 0.3 px of where
  // it was mid-exposure, never split.
  const Rig rig = testing::ThesisRig(2, kFocalPx);
  const Camera& camera = rig[0];
  const Rigid3 world_from_cam = camera.cam_from_world.Inverse();
  const Mat3d world_from_cam_rotation = glm::transpose(camera.cam_from_world.rotation);
  BlobDetector detector;
  std::vector<Marker2D> found;
  double sum_sq = 0.0;
  int count = 0;
  for (double exposure_s : {0.001, 0.002, 0.004}) {
    SyntheticOptions options;
    options.exposure_s = exposure_s;
    SyntheticRenderer renderer(Rig({camera}), options);
    for (int k = 0; k < 40; ++k) {
      const double depth = k % 2 == 0 ? 3000.0 : 1500.0;
      const Vec3d marker_in_cam((-300.0 + 15.0 * k) * depth / 3000.0, (-100.0 + 5.0 * k) * depth / 3000.0, depth);
      const double angle = 0.7 * k;
      const Vec3d velocity = world_from_cam_rotation * Vec3d(3000.0 * std::cos(angle), 3000.0 * std::sin(angle), 0.0);
      std::vector<std::vector<BlobTruth>> truth;
      FrameBuffer image(camera.model.width, camera.model.height);
      renderer.Render(static_cast<uint64_t>(k), {world_from_cam * marker_in_cam}, {}, {&image}, &truth, {velocity});
      detector.Detect(image.View(), nullptr, &found);
      ASSERT_EQ(found.size(), 1u) << exposure_s << " s exposure";
      EXPECT_FALSE(found[0].split);
      const double error = glm::length(found[0].pixel - truth[0][0].pixel);
      EXPECT_LE(error, 0.3) << exposure_s << " s exposure";
      sum_sq += error * error;
      ++count;
    }
  }
  std::printf("3 m/s, 1-4 ms exposure, 1.5-3 m: centre RMS %.3f px over %d blobs\n", std::sqrt(sum_sq / count), count);
}

// A hand-drawn blob, for shapes the simulator does not render.
FrameBuffer Draw(int width, int height, const std::function<double(double, double)>& brightness) {
  FrameBuffer image(width, height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      image.pixels[static_cast<size_t>(y * width + x)] =
          static_cast<uint8_t>(std::clamp(10.0 + brightness(x, y), 0.0, 255.0));
  return image;
}

TEST(BlobSplitter, ShapesThatAreNoDiscsStayMerged) {
  BlobDetector detector;
  std::vector<Marker2D> found;
  // A streak (a marker smeared along its path): one elongated blob, no row of discs.
  const FrameBuffer streak = Draw(80, 40, [](double x, double y) {
    const double along = std::clamp(x, 20.0, 60.0);
    return std::hypot(x - along, y - 20.0) <= 3.0 ? 200.0 : 0.0;
  });
  detector.Detect(streak.View(), nullptr, &found);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_TRUE(found[0].merged);
  // A ring (a reflection around a lamp).
  const FrameBuffer ring = Draw(80, 80, [](double x, double y) {
    const double r = std::hypot(x - 40.0, y - 40.0);
    return r >= 12.0 && r <= 16.0 ? 200.0 : 0.0;
  });
  detector.Detect(ring.View(), nullptr, &found);
  for (const Marker2D& m : found) EXPECT_FALSE(m.split) << "a ring is no set of markers";
}

TEST(BlobSplitter, RefusesBadOptions) {
  EXPECT_THROW(BlobSplitter(BlobSplitterOptions{.max_markers = 1}), std::invalid_argument);
  EXPECT_THROW(BlobSplitter(BlobSplitterOptions{.max_mismatch = 0.0}), std::invalid_argument);
  EXPECT_THROW(BlobDetector(BlobDetectorOptions{.max_markers_per_blob = 9}), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
