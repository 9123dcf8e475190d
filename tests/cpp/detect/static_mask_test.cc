#include "irmocap/detect/static_mask.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "irmocap/detect/blob_detector.h"
#include "irmocap/source/synthetic.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

// Static reflections of every kind the simulator places: glints, strobe rings, hot pixels.
SyntheticOptions Reflections() {
  SyntheticOptions options;
  options.glints_per_camera = 8;
  options.strobes_per_camera = 2;
  options.hot_pixels_per_camera = 6;
  options.seed = 11;
  return options;
}

double DistanceToMask(const ImageMask& mask, const Vec2d& p) {
  double best = 1e9;
  for (const MaskRect& r : mask.rects()) {
    const double dx = std::max({r.x0 - 0.5 - p.x, 0.0, p.x - r.x1 - 0.5});
    const double dy = std::max({r.y0 - 0.5 - p.y, 0.0, p.y - r.y1 - 0.5});
    best = std::min(best, std::hypot(dx, dy));
  }
  return best;
}

StaticMaskResult LearnFromEmptyVolume(SyntheticRenderer& renderer, int frames, std::vector<BlobTruth>* glints) {
  const CameraModel& model = renderer.rig()[0].model;
  StaticMaskLearner learner(model.width, model.height);
  FrameBuffer image(model.width, model.height);
  std::vector<std::vector<BlobTruth>> truth;
  for (int f = 0; f < frames; ++f) {
    renderer.Render(static_cast<uint64_t>(f), {}, {}, {&image}, &truth);
    learner.Add(image.View());
  }
  *glints = truth[0];
  return learner.Finish();
}

TEST(StaticMask, LearntFromTheEmptyVolumeItRemovesEveryReflectionAndNoMarker) {
  const Rig rig = testing::ThesisRig(2);
  SyntheticRenderer renderer(Rig({rig[0]}), Reflections());
  std::vector<BlobTruth> glints;
  const StaticMaskResult learnt = LearnFromEmptyVolume(renderer, 60, &glints);
  const CameraModel& model = rig[0].model;
  ASSERT_EQ(glints.size(), 10u);
  EXPECT_EQ(learnt.EmptyFrames(), 60u);
  EXPECT_EQ(learnt.moving_spots, 0u);
  for (const BlobTruth& g : glints) EXPECT_TRUE(learnt.mask.Contains(int(std::lround(g.pixel.x)), int(std::lround(g.pixel.y))));
  std::printf("mask: %zu regions, %zu rectangles, %lld pixels (%.2f %% of the image)\n", learnt.static_regions,
              learnt.mask.size(), static_cast<long long>(learnt.masked_pixels),
              100.0 * learnt.masked_pixels / (model.width * model.height));
  EXPECT_LT(learnt.masked_pixels, model.width * model.height / 100);

  // Without the mask even a plain detector sees the reflections; with it, nothing at all in the
  // empty volume (hot pixels included: a one-pixel blob counts here).
  BlobDetector unmasked(BlobDetectorOptions{.min_area_px = 1.0}), masked(BlobDetectorOptions{.min_area_px = 1.0});
  masked.set_mask(learnt.mask);
  FrameBuffer image(model.width, model.height);
  std::vector<std::vector<BlobTruth>> truth;
  std::vector<Marker2D> found;
  for (int f = 100; f < 120; ++f) {
    renderer.Render(static_cast<uint64_t>(f), {}, {}, {&image}, &truth);
    unmasked.Detect(image.View(), nullptr, &found);
    EXPECT_GE(found.size(), 10u);
    masked.Detect(image.View(), nullptr, &found);
    EXPECT_EQ(found.size(), 0u) << "frame " << f;
  }

  // Markers in the volume: every one that the mask does not cover is found where it is.
  BlobDetector detector;
  detector.set_mask(learnt.mask);
  int markers = 0, found_there = 0, covered = 0;
  for (int f = 0; f < 40; ++f) {
    renderer.Render(static_cast<uint64_t>(f), testing::RandomMarkers(40, 100 + f), {}, {&image}, &truth);
    detector.Detect(image.View(), &model, &found);
    for (const BlobTruth& t : truth[0]) {
      if (t.marker < 0 || t.state != BlobState::kVisible || t.min_gap_px < 1.0) continue;
      if (DistanceToMask(learnt.mask, t.pixel) <= t.radius_px + 1.0) {
        ++covered;  // on a reflection: behind the mask as it is behind the reflection
        continue;
      }
      ++markers;
      for (const Marker2D& m : found) {
        if (glm::length(m.pixel - t.pixel) < 0.3) {
          ++found_there;
          break;
        }
      }
    }
  }
  std::printf("markers: %d clear of the mask, %d found; %d on a masked reflection\n", markers, found_there, covered);
  ASSERT_GE(markers, 800);
  EXPECT_EQ(found_there, markers);
}

TEST(StaticMask, AMarkerHeldStillIsNotAReflection) {
  // Someone standing in the volume: their markers sway by a pixel or so. Not masked, and the
  // frames are not empty.
  const Rig rig = testing::ThesisRig(2);
  SyntheticOptions options = Reflections();
  SyntheticRenderer renderer(Rig({rig[0]}), options);
  const CameraModel& model = rig[0].model;
  StaticMaskLearner learner(model.width, model.height);
  FrameBuffer image(model.width, model.height);
  std::vector<std::vector<BlobTruth>> truth;
  const Vec3d still(0.0, 0.0, 1000.0);
  for (int f = 0; f < 80; ++f) {
    const double t = 0.05 * f;  // a sway of 8 mm at 3 m: about 1.5 px
    renderer.Render(static_cast<uint64_t>(f), {still + Vec3d(8.0 * std::sin(t), 5.0 * std::cos(1.3 * t), 0.0)}, {},
                    {&image}, &truth);
    learner.Add(image.View());
  }
  const StaticMaskResult learnt = learner.Finish();
  ASSERT_EQ(truth[0][0].state, BlobState::kVisible);
  EXPECT_EQ(learnt.moving_spots, 1u);
  EXPECT_FALSE(learnt.mask.Contains(int(std::lround(truth[0][0].pixel.x)), int(std::lround(truth[0][0].pixel.y))));
  EXPECT_EQ(learnt.EmptyFrames(), 0u);
  for (const BlobTruth& g : truth[0])
    if (g.marker < 0) EXPECT_TRUE(learnt.mask.Contains(int(std::lround(g.pixel.x)), int(std::lround(g.pixel.y))));
}

TEST(StaticMask, AWalkerPassingThroughLeavesTheReflectionsMaskedAndItsFramesNotEmpty) {
  const Rig rig = testing::ThesisRig(2);
  SyntheticRenderer renderer(Rig({rig[0]}), Reflections());
  const CameraModel& model = rig[0].model;
  StaticMaskLearner learner(model.width, model.height);
  FrameBuffer image(model.width, model.height);
  std::vector<std::vector<BlobTruth>> truth;
  int frames_with_markers = 0;
  for (int f = 0; f < 100; ++f) {
    std::vector<Vec3d> markers;
    if (f >= 40 && f < 70) markers = testing::RandomMarkers(20, 7 + f);  // someone walks through
    renderer.Render(static_cast<uint64_t>(f), markers, {}, {&image}, &truth);
    learner.Add(image.View());
    frames_with_markers += markers.empty() ? 0 : 1;
  }
  const StaticMaskResult learnt = learner.Finish();
  for (const BlobTruth& g : truth[0])
    if (g.marker < 0) EXPECT_TRUE(learnt.mask.Contains(int(std::lround(g.pixel.x)), int(std::lround(g.pixel.y))));
  EXPECT_EQ(learnt.EmptyFrames(), 100u - frames_with_markers);
  for (int f = 40; f < 70; ++f) EXPECT_EQ(learnt.empty[static_cast<size_t>(f)], 0) << f;
}

TEST(StaticMask, AMarkerBesideAMaskedRegionIsCentredOnItsWholeDisc) {
  // The mask cuts the pixels of a marker passing beside a masked strobe: the detector centres
  // it against the mask's side as against the image's edge.
  const Rig rig = testing::ThesisRig(2);
  const CameraModel& model = rig[0].model;
  const Rigid3 world_from_cam = rig[0].cam_from_world.Inverse();
  SyntheticRenderer renderer(Rig({rig[0]}), SyntheticOptions{});
  const MaskRect rect{300, 200, 340, 260};
  BlobDetector detector, plain(BlobDetectorOptions{.split_merged = false});
  detector.set_mask(ImageMask({rect}));
  plain.set_mask(ImageMask({rect}));
  FrameBuffer image(model.width, model.height);
  std::vector<std::vector<BlobTruth>> truth;
  std::vector<Marker2D> found;
  double sum_sq = 0.0, plain_sq = 0.0;
  int count = 0;
  for (int k = 0; k < 60; ++k) {
    const double radius_px = 2.5 + 0.05 * k, depth = 620.0 * 7.0 / radius_px;
    const double inside_px = radius_px * (0.35 + 0.5 * ((k * 7) % 10) / 10.0);  // centre to the mask's side
    Vec2d pixel(320.0 + 7.0 * std::sin(k), 230.0 + 9.0 * std::cos(k));
    switch (k % 4) {
      case 0: pixel.x = rect.x0 - 0.5 - inside_px; break;
      case 1: pixel.y = rect.y0 - 0.5 - inside_px; break;
      case 2: pixel.x = rect.x1 + 0.5 + inside_px; break;
      default: pixel.y = rect.y1 + 0.5 + inside_px; break;
    }
    const Vec3d in_cam((pixel.x - model.cx) / model.fx * depth, (pixel.y - model.cy) / model.fy * depth, depth);
    renderer.Render(static_cast<uint64_t>(k), {world_from_cam * in_cam}, {}, {&image}, &truth);
    detector.Detect(image.View(), nullptr, &found);
    ASSERT_EQ(found.size(), 1u) << k;
    EXPECT_TRUE(found[0].truncated);
    const double error = glm::length(found[0].pixel - truth[0][0].pixel);
    sum_sq += error * error;
    plain.Detect(image.View(), nullptr, &found);
    ASSERT_EQ(found.size(), 1u);
    plain_sq += std::pow(glm::length(found[0].pixel - truth[0][0].pixel), 2);
    ++count;
  }
  const double rms = std::sqrt(sum_sq / count), plain_rms = std::sqrt(plain_sq / count);
  std::printf("markers beside a masked region: %d, RMS %.3f px (centroid of the unmasked part: %.3f px)\n", count,
              rms, plain_rms);
  EXPECT_LE(rms, 0.1);
  EXPECT_GE(plain_rms, 3.0 * rms);
  EXPECT_GE(detector.stats().beside_mask, 60u);
}

TEST(MaskedRows, SpansAreSortedDisjointAndClippedToTheImage) {
  const ImageMask mask({{10, 0, 20, 1}, {15, 1, 30, 2}, {0, 2, 3, 2}, {50, 5, 60, 5}});
  MaskedRows rows;
  rows.Build(mask, 40, 4);
  ASSERT_EQ(rows.height(), 4);
  ASSERT_EQ(rows.end(1) - rows.begin(1), 1);
  EXPECT_EQ(rows.begin(1)->x0, 10);
  EXPECT_EQ(rows.begin(1)->x1, 31);
  ASSERT_EQ(rows.end(2) - rows.begin(2), 2);
  EXPECT_EQ(rows.begin(2)->x0, 0);
  EXPECT_EQ(rows.begin(2)[1].x0, 15);
  EXPECT_EQ(rows.end(3) - rows.begin(3), 0);
  EXPECT_TRUE(rows.Masked(30, 1));
  EXPECT_FALSE(rows.Masked(31, 1));
  EXPECT_FALSE(rows.Masked(5, 7));
  EXPECT_EQ(mask.MaskedPixels(40, 4), 11 + 21 + 4 + 16);
  EXPECT_THROW(mask.Check(40, 4), std::invalid_argument);  // the last rectangle lies outside
  EXPECT_NO_THROW(mask.Check(64, 8));
}

TEST(StaticMaskLearner, RefusesBadOptionsAndImagesOfAnotherSize) {
  EXPECT_THROW(StaticMaskLearner(640, 480, StaticMaskOptions{.min_bright_fraction = 0.0}), std::invalid_argument);
  EXPECT_THROW(StaticMaskLearner(0, 480), std::invalid_argument);
  StaticMaskLearner learner(64, 48);
  FrameBuffer other(32, 48);
  EXPECT_THROW(learner.Add(other.View()), std::invalid_argument);
  const StaticMaskResult nothing = learner.Finish();
  EXPECT_EQ(nothing.frames, 0u);
  EXPECT_TRUE(nothing.mask.empty());
}

}  // namespace
}  // namespace irmocap
