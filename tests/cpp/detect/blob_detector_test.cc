#include "irmocap/detect/blob_detector.h"
#include "irmocap/detect/image_filter.h"
#include "irmocap/reconstruct/reconstructor.h"

#include <gtest/gtest.h>

#include "alloc_counter.h"
#include "irmocap/source/synthetic.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

struct Frame1 {
  FrameBuffer image;
  std::vector<BlobTruth> truth;
};

Frame1 Render(const Rig& rig, const std::vector<Vec3d>& markers, SyntheticOptions options, uint64_t frame = 0) {
  SyntheticRenderer renderer(Rig({rig[0]}), options);
  Frame1 out{FrameBuffer(rig[0].model.width, rig[0].model.height), {}};
  std::vector<std::vector<BlobTruth>> truth;
  renderer.Render(frame, markers, {}, {&out.image}, &truth);
  out.truth = truth[0];
  return out;
}

// Nearest detection to `pixel`, or nullptr beyond `max_px`.
const Marker2D* Nearest(const std::vector<Marker2D>& found, const Vec2d& pixel, double max_px) {
  const Marker2D* best = nullptr;
  double best_d = max_px;
  for (const Marker2D& m : found) {
    const double d = glm::length(m.pixel - pixel);
    if (d < best_d) {
      best_d = d;
      best = &m;
    }
  }
  return best;
}

TEST(BlobDetector, SubPixelCentroidsOnSimulatorBlobs) {
  // Thesis layout: 14 mm markers 2.5-4.5 m from a VGA camera (radius 1-1.7 px), and a
  // closer set (larger blobs); realistic read and shot noise.
  for (const double focal : {620.0, 1200.0}) {
    const Rig rig = testing::ThesisRig(2, focal);
    BlobDetector detector;
    double sum_sq = 0.0;
    int count = 0, missed = 0;
    double min_roundness = 1.0;
    for (uint64_t f = 0; f < 20; ++f) {
      const Frame1 frame = Render(rig, testing::RandomMarkers(50, 10 + f), SyntheticOptions{}, f);
      std::vector<Marker2D> found;
      detector.Detect(frame.image.View(), &rig[0].model, &found);
      for (const BlobTruth& t : frame.truth) {
        if (t.state != BlobState::kVisible || t.min_gap_px < 3.0) continue;
        if (!rig[0].model.InImage(t.pixel, t.radius_px + 2.0)) continue;  // cut by the image border
        const Marker2D* m = Nearest(found, t.pixel, 2.0);
        if (m == nullptr) {
          ++missed;
          continue;
        }
        EXPECT_FALSE(m->merged) << "roundness " << m->roundness << " area " << m->area_px;
        min_roundness = std::min(min_roundness, m->roundness);
        sum_sq += glm::dot(m->pixel - t.pixel, m->pixel - t.pixel);
        ++count;
      }
    }
    const double rms = std::sqrt(sum_sq / count);
    EXPECT_GT(count, 500);
    EXPECT_EQ(missed, 0);
    EXPECT_LE(rms, 0.03) << "focal " << focal << ": centroid RMS error " << rms << " px over " << count << " blobs";
    std::printf("focal %.0f px: centroid RMS %.4f px over %d blobs, lowest roundness of a single blob %.3f\n", focal,
                rms, count, min_roundness);
  }
}

TEST(BlobDetector, MergedBlobsAreSplitOrFlaggedNeverReportedBetween) {
  const Rig rig = testing::ThesisRig(2, 620.0);
  const Vec3d center = rig[0].CenterInWorld();
  int flagged = 0, split = 0, total = 0, centres = 0;
  double sum_sq_px = 0.0;
  for (int k = 0; k < 40; ++k) {
    // Two markers whose images overlap partly (0.8 to 1.8 radii apart), e.g. the two wrist
    // markers seen nearly end-on.
    const Vec3d a(0.0, -400.0 + 20.0 * k, 900.0 + 5.0 * k);
    const double depth = rig[0].DepthOf(a);
    const double radius_px = 620.0 * 7.0 / depth;
    const double separation_px = radius_px * (0.8 + 0.025 * k);
    const Vec3d side = glm::normalize(glm::cross(a - center, Vec3d(0, 0, 1)));
    const Vec3d b = a + side * (separation_px * depth / 620.0) + glm::normalize(a - center) * 40.0;
    const Frame1 frame = Render(rig, {a, b}, SyntheticOptions{}, static_cast<uint64_t>(k));
    ASSERT_EQ(frame.truth[0].state, BlobState::kVisible);
    ASSERT_EQ(frame.truth[1].state, BlobState::kVisible);
    ASSERT_LT(frame.truth[0].min_gap_px, 0.0);
    ++total;
    // Without the splitter: one blob, flagged merged (no marker's position).
    BlobDetector flagging(BlobDetectorOptions{.split_merged = false});
    std::vector<Marker2D> found;
    flagging.Detect(frame.image.View(), &rig[0].model, &found);
    ASSERT_EQ(found.size(), 1u) << "one connected blob";
    flagged += found[0].merged;
    // With it: the two markers, each on its own centre, or still one merged blob.
    BlobDetector splitting;
    splitting.Detect(frame.image.View(), &rig[0].model, &found);
    if (found.size() == 1) {
      EXPECT_TRUE(found[0].merged) << "a blob of two markers is never one marker, " << separation_px / radius_px << " radii";
      continue;
    }
    ASSERT_EQ(found.size(), 2u);
    for (const BlobTruth& t : frame.truth) {
      const Marker2D* m = Nearest(found, t.pixel, 3.0);
      ASSERT_NE(m, nullptr) << "split " << separation_px / radius_px << " radii apart";
      const double error_px = glm::length(m->pixel - t.pixel);
      EXPECT_LE(error_px, 3.0 * m->uncertainty_px) << "the stated uncertainty holds";
      sum_sq_px += error_px * error_px;
      ++centres;
      EXPECT_TRUE(m->split);
      EXPECT_FALSE(m->merged);
    }
    ++split;
    EXPECT_EQ(splitting.stats().split_blobs, 1u);
    EXPECT_EQ(splitting.stats().split_markers, 2u);
  }
  EXPECT_EQ(flagged, total) << "every merged pair must be flagged";
  EXPECT_GE(split, 10) << "pairs taken apart (centres 1-2.2 px apart: many stay one merged blob)";
  const double rms_px = std::sqrt(sum_sq_px / std::max(1, centres));
  EXPECT_LE(rms_px, 0.2);  // discs of 1.2 px radius, centres 1-2.2 px apart: each within its stated uncertainty (above)
  std::printf("%d of %d merged pairs (0.8-1.8 radii apart, radius 1.2 px) split, centre RMS %.3f px\n", split, total,
              rms_px);
}

TEST(BlobDetector, AreaLimitsAndThresholdAreHonoured) {
  FrameBuffer image(64, 48);
  std::fill(image.pixels.begin(), image.pixels.end(), uint8_t{5});
  image.pixels[10 * 64 + 10] = 200;                                    // 1 px: noise
  for (int y = 20; y < 24; ++y)
    for (int x = 30; x < 34; ++x) image.pixels[static_cast<size_t>(y * 64 + x)] = 180;  // 16 px square
  BlobDetector detector(BlobDetectorOptions{.threshold = 40, .min_area_px = 2.0, .max_area_px = 100.0});
  std::vector<Marker2D> found;
  detector.Detect(image.View(), nullptr, &found);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_NEAR(found[0].pixel.x, 31.5, 1e-12);
  EXPECT_NEAR(found[0].pixel.y, 21.5, 1e-12);
  EXPECT_EQ(found[0].area_px, 16.0);
  EXPECT_EQ(detector.stats().rejected_area, 1u);
  detector.set_options({.threshold = 40, .min_area_px = 1.0, .max_area_px = 10.0});
  detector.Detect(image.View(), nullptr, &found);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].area_px, 1.0);
}

TEST(BlobDetector, JoinsUShapedComponentsIntoOne) {
  // A U shape: two runs that meet only at the bottom row, so labels merge late.
  FrameBuffer image(32, 32);
  for (int y = 5; y < 15; ++y) {
    image.pixels[static_cast<size_t>(y * 32 + 5)] = 200;
    image.pixels[static_cast<size_t>(y * 32 + 15)] = 200;
  }
  for (int x = 5; x <= 15; ++x) image.pixels[static_cast<size_t>(15 * 32 + x)] = 200;
  BlobDetector detector(BlobDetectorOptions{.min_roundness = 0.0, .merged_roundness = 0.0});
  std::vector<Marker2D> found;
  detector.Detect(image.View(), nullptr, &found);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].area_px, 31.0);
}

// The row scan skips dark pixels in blocks (16, 64 and, with AVX2, 128 at a time): a blob at
// every column, alone or after another blob in its row, is found where it is, in rows whose
// width is and is not a multiple of the blocks.
TEST(BlobDetector, FindsABlobAtEveryColumn) {
  BlobDetector detector;
  std::vector<Marker2D> found;
  for (int width : {17, 64, 127, 128, 129, 255, 256, 300, 640}) {
    for (int x0 = 0; x0 + 2 <= width; ++x0) {
      for (bool after_another : {false, true}) {
        if (after_another && x0 < 4) continue;
        FrameBuffer image(width, 3);
        image.pixels[static_cast<size_t>(width + x0)] = image.pixels[static_cast<size_t>(width + x0 + 1)] = 200;
        if (after_another) image.pixels[static_cast<size_t>(width)] = image.pixels[static_cast<size_t>(width + 1)] = 90;
        detector.Detect(image.View(), nullptr, &found);
        ASSERT_EQ(found.size(), after_another ? 2u : 1u) << "width " << width << ", blob at " << x0;
        const Marker2D& blob = found.back().flux > 200.0 ? found.back() : found.front();
        EXPECT_EQ(blob.pixel.x, x0 + 0.5) << "width " << width;
        EXPECT_EQ(blob.pixel.y, 1.0);
        EXPECT_EQ(blob.area_px, 2.0);
      }
    }
  }
}

TEST(BlobDetector, UndistortsCentroids) {
  Rig rig = testing::ThesisRig(2);
  rig[0].model.distortion = {-0.25, 0.08, 0.0, 0.0, 0.0};
  const Frame1 frame = Render(rig, testing::RandomMarkers(30, 7), SyntheticOptions{});
  BlobDetector detector;
  std::vector<Marker2D> found;
  detector.Detect(frame.image.View(), &rig[0].model, &found);
  ASSERT_FALSE(found.empty());
  for (const Marker2D& m : found) {
    const Vec2d expected = rig[0].model.UndistortPixel(m.pixel);
    EXPECT_NEAR(m.undistorted.x, expected.x, 1e-9);
    EXPECT_NEAR(m.undistorted.y, expected.y, 1e-9);
  }
}

TEST(BlobDetector, NoAllocationAfterWarmUp) {
  const Rig rig = testing::ThesisRig(2);
  SyntheticOptions options;
  options.glints_per_camera = 5;
  std::vector<Frame1> frames;
  for (uint64_t f = 0; f < 6; ++f) frames.push_back(Render(rig, testing::RandomMarkers(60, 40 + f), options, f));
  BlobDetector detector;
  std::vector<Marker2D> found;
  found.reserve(256);
  for (const auto& frame : frames) detector.Detect(frame.image.View(), &rig[0].model, &found);  // warm-up
  const long before = testing::g_allocations.load();
  for (int repeat = 0; repeat < 3; ++repeat)
    for (const auto& frame : frames) detector.Detect(frame.image.View(), &rig[0].model, &found);
  EXPECT_EQ(testing::g_allocations.load() - before, 0);
}

// One convention for options: Check() throws, naming the field and the allowed range (it used to
// print to stderr and return false, and the caller's message said "see the message above").
TEST(BlobDetectorOptions, CheckNamesTheFieldAndItsRange) {
  auto message = [](const BlobDetectorOptions& o) {
    try {
      o.Check();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message(BlobDetectorOptions{.threshold = 0}), "BlobDetectorOptions: threshold must be in 1..255");
  EXPECT_EQ(message(BlobDetectorOptions{.min_area_px = 10, .max_area_px = 5}),
            "BlobDetectorOptions: max_area_px must be at least min_area_px");
  EXPECT_EQ(message(BlobDetectorOptions{}), "accepted");
  EXPECT_THROW(BlobDetector(BlobDetectorOptions{.threshold = 300}), std::invalid_argument);
  EXPECT_THROW((ImageFilterOptions{.gain = 0.0}.Check()), std::invalid_argument);
  EXPECT_THROW((ReconstructorOptions{.epipolar_tolerance_px = -1.0}.Check()), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
