#include "irmocap/detect/image_filter.h"

#include <gtest/gtest.h>

#include "irmocap/detect/blob_detector.h"
#include "irmocap/source/synthetic.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

TEST(ImageFilter, LearntBackgroundRemovesStaticGlintsButKeepsMarkers) {
  const Rig rig = Rig({testing::ThesisRig(2)[0]});
  SyntheticOptions options;
  options.glints_per_camera = 8;
  SyntheticRenderer renderer(rig, options);
  ImageFilter filter;
  FrameBuffer image(640, 480), filtered;
  for (uint64_t f = 0; f < 5; ++f) {  // empty volume: glints and noise only
    renderer.Render(f, {}, {}, {&image}, nullptr);
    filter.LearnBackground(image.View());
  }
  std::vector<std::vector<BlobTruth>> truth;
  renderer.Render(10, testing::RandomMarkers(20, 3), {}, {&image}, &truth);
  BlobDetector detector;
  std::vector<Marker2D> raw, clean;
  detector.Detect(image.View(), nullptr, &raw);
  filter.Apply(image.View(), &filtered);
  detector.Detect(filtered.View(), nullptr, &clean);
  int visible_markers = 0, glints = 0;
  for (const BlobTruth& t : truth[0]) {
    if (t.state != BlobState::kVisible) continue;
    if (t.marker < 0) ++glints; else if (t.min_gap_px > 3.0) ++visible_markers;
  }
  ASSERT_EQ(glints, 8);
  EXPECT_GE(static_cast<int>(raw.size()), visible_markers + 6) << "glints are detected without the filter";
  int glints_left = 0;
  for (const Marker2D& m : clean) {
    for (const BlobTruth& t : truth[0])
      if (t.marker < 0 && glm::length(t.pixel - m.pixel) < 2.0) ++glints_left;
  }
  EXPECT_EQ(glints_left, 0);
  EXPECT_GE(static_cast<int>(clean.size()), visible_markers);
}

TEST(ImageFilter, GainAndOffsetStretchContrast) {
  ImageFilter filter(ImageFilterOptions{.background_strength = 0.0, .offset = 10.0, .gain = 2.0});
  FrameBuffer image(4, 1), out;
  image.pixels = {0, 10, 60, 200};
  filter.Apply(image.View(), &out);
  EXPECT_EQ(out.pixels, (std::vector<uint8_t>{0, 0, 100, 255}));
  EXPECT_THROW(ImageFilter(ImageFilterOptions{.gain = 0.0}), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
