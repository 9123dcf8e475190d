#include "irmocap/source/synthetic.h"

#include <gtest/gtest.h>

#include "test_scenes.h"

namespace irmocap {
namespace {

struct Rendered {
  std::vector<FrameBuffer> images;
  std::vector<std::vector<BlobTruth>> truth;
};

Rendered RenderOnce(SyntheticRenderer& renderer, const std::vector<Vec3d>& markers,
                    const std::vector<Capsule>& occluders = {}, uint64_t frame = 0) {
  Rendered r;
  std::vector<FrameBuffer*> targets;
  for (const Camera& c : renderer.rig().cameras()) r.images.emplace_back(c.model.width, c.model.height);
  for (auto& image : r.images) targets.push_back(&image);
  renderer.Render(frame, markers, occluders, targets, &r.truth);
  return r;
}

TEST(SyntheticRenderer, BlobRadiusFollowsDistanceAndDiameter) {
  SyntheticRenderer renderer(testing::ThesisRig(2), SyntheticOptions{});
  const Vec3d near(1000, 0, 1000), far(-1000, 300, 1000);
  const Rendered r = RenderOnce(renderer, {near, far});
  const BlobTruth& a = r.truth[0][0];
  const BlobTruth& b = r.truth[0][1];
  EXPECT_EQ(a.state, BlobState::kVisible);
  EXPECT_NEAR(a.radius_px, 620.0 * 7.0 / a.depth_mm, 1e-9);
  EXPECT_GT(a.radius_px, b.radius_px);
  // The image is bright at the marker and dark far from it.
  const ImageView view = r.images[0].View();
  EXPECT_GT(view.At(static_cast<int>(std::lround(a.pixel.x)), static_cast<int>(std::lround(a.pixel.y))), 150);
  EXPECT_LT(view.At(5, 5), 30);
}

TEST(SyntheticRenderer, BodyProxyOccludesMarkersBehindIt) {
  SyntheticRenderer renderer(testing::ThesisRig(2), SyntheticOptions{});
  const Vec3d behind(-300, 0, 1000), beside(-300, 600, 1000);
  // A vertical capsule between the cameras (x = +3500) and the marker behind it.
  const Capsule body{Vec3d(0, 0, 500), Vec3d(0, 0, 1500), 150.0};
  const Rendered r = RenderOnce(renderer, {behind, beside}, {body});
  EXPECT_EQ(r.truth[0][0].state, BlobState::kOccludedByBody);
  EXPECT_EQ(r.truth[0][1].state, BlobState::kVisible);
}

TEST(SyntheticRenderer, NearerMarkerHidesOneStraightBehindIt) {
  const Rig rig = testing::ThesisRig(2);
  SyntheticRenderer renderer(rig, SyntheticOptions{});
  const Vec3d center = rig[0].CenterInWorld();
  const Vec3d front(0, 0, 1000);
  const Vec3d back = front + glm::normalize(front - center) * 50.0;  // on the same sight line
  const Rendered r = RenderOnce(renderer, {front, back});
  EXPECT_EQ(r.truth[0][0].state, BlobState::kVisible);
  EXPECT_EQ(r.truth[0][1].state, BlobState::kHiddenByMarker);
  EXPECT_EQ(r.truth[1][1].state, BlobState::kVisible) << "the other camera sees both";
}

TEST(SyntheticRenderer, DeterministicPerFrameAndNoiseChangesBetweenFrames) {
  SyntheticOptions options;
  options.glints_per_camera = 3;
  SyntheticRenderer a(testing::ThesisRig(2), options), b(testing::ThesisRig(2), options);
  const auto markers = testing::RandomMarkers(20, 1);
  const Rendered ra = RenderOnce(a, markers, {}, 5), rb = RenderOnce(b, markers, {}, 5);
  EXPECT_EQ(ra.images[0].pixels, rb.images[0].pixels);
  const Rendered rc = RenderOnce(a, markers, {}, 6);
  EXPECT_NE(ra.images[0].pixels, rc.images[0].pixels);
  size_t glints = 0;
  for (const BlobTruth& t : ra.truth[0]) glints += t.marker == -1;
  EXPECT_EQ(glints, 3u);
}

TEST(SyntheticRenderer, DropProbabilityDropsAboutThatShare) {
  SyntheticOptions options;
  options.drop_probability = 0.25;
  SyntheticRenderer renderer(testing::ThesisRig(2), options);
  const auto markers = testing::RandomMarkers(400, 2, 300.0);
  const Rendered r = RenderOnce(renderer, markers);
  int dropped = 0, total = 0;
  for (const BlobTruth& t : r.truth[0]) {
    if (t.state == BlobState::kOutsideImage) continue;
    ++total;
    dropped += t.state == BlobState::kDropped;
  }
  EXPECT_NEAR(static_cast<double>(dropped) / total, 0.25, 0.06);
}

TEST(SyntheticRenderer, AbsentAndOutsideMarkersAreReported) {
  SyntheticRenderer renderer(testing::ThesisRig(2), SyntheticOptions{});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Rendered r = RenderOnce(renderer, {Vec3d(nan), Vec3d(0, 9000, 1000), Vec3d(9000, 0, 1000)});
  EXPECT_EQ(r.truth[0][0].state, BlobState::kAbsent);
  EXPECT_EQ(r.truth[0][1].state, BlobState::kOutsideImage);
  EXPECT_EQ(r.truth[0][2].state, BlobState::kOutsideImage) << "behind the camera";
}

TEST(SyntheticRenderer, RejectsBadOptions) {
  SyntheticOptions options;
  options.marker_diameter_mm = 0.0;
  EXPECT_THROW(SyntheticRenderer(testing::ThesisRig(2), options), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
