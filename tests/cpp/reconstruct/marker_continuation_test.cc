#include "irmocap/reconstruct/marker_continuation.h"

#include <gtest/gtest.h>

#include "test_scenes.h"

namespace irmocap {
namespace {

Vec2d IdealPixel(const Camera& camera, const Vec3d& world) {
  const Vec3d c = camera.cam_from_world * world;
  return camera.model.IdealPixelFromNormalized(Vec2d(c.x / c.z, c.y / c.z));
}

struct Scene {
  Rig rig = testing::ThesisRig(2);
  Vec3d truth{30.0, -20.0, 1100.0};
  std::vector<std::vector<Vec2d>> points{2};
  std::vector<std::vector<uint32_t>> index_of{2};
  Reconstruction reconstruction;
  void See(size_t camera, const Vec3d& where) {
    index_of[camera].push_back(static_cast<uint32_t>(points[camera].size()));
    points[camera].push_back(IdealPixel(rig[camera], where));
  }
};

TEST(MarkerContinuation, AMarkerOneCameraLostContinuesAlongTheOthersRayAtThePrediction) {
  Scene s;
  s.See(0, s.truth);  // camera 1 lost it
  const Vec3d predicted = s.truth + Vec3d(1.0, 2.0, -3.0);
  MarkerContinuation continuation;
  continuation.Continue(s.rig, s.points, s.index_of, {{predicted, 0, 0.2}}, &s.reconstruction);
  ASSERT_EQ(s.reconstruction.markers.size(), 1u);
  const Marker3D& m = s.reconstruction.markers[0];
  EXPECT_EQ(m.status, MarkerStatus::kPredicted);
  ASSERT_EQ(m.num_views, 1u);
  EXPECT_EQ(s.reconstruction.views[0].camera, 0u);
  // On camera 0's ray through the truth, nearest to the prediction: within the prediction's error.
  EXPECT_LT(glm::length(m.position - s.truth), glm::length(predicted - s.truth));
  EXPECT_NEAR(glm::length(IdealPixel(s.rig[0], m.position) - s.points[0][0]), 0.0, 1e-6);
}

TEST(MarkerContinuation, OnlyWhereExactlyOneCameraHasOnePointAndTheTrackIsSteady) {
  MarkerContinuation continuation(MarkerContinuationOptions{.max_frames = 2});
  const auto continued = [&](Scene& s, const TrackPrediction& track) {
    s.reconstruction.Clear();
    continuation.Continue(s.rig, s.points, s.index_of, {track}, &s.reconstruction);
    return s.reconstruction.markers.size();
  };
  Scene both;  // both cameras see it: the reconstruction had its reasons not to pair them
  both.See(0, both.truth);
  both.See(1, both.truth);
  EXPECT_EQ(continued(both, {both.truth, 0, 0.2}), 0u);
  Scene crowded;  // two points at the prediction in the seeing camera: which one is it?
  crowded.See(0, crowded.truth);
  crowded.See(0, crowded.truth + Vec3d(1.0, 0.0, 0.0));
  EXPECT_EQ(continued(crowded, {crowded.truth, 0, 0.2}), 0u);
  Scene one;
  one.See(0, one.truth);
  EXPECT_EQ(continued(one, {one.truth, 2, 0.2}), 0u) << "continued for max_frames already";
  EXPECT_EQ(continued(one, {one.truth, 0, 5.0}), 0u) << "its last step broke from constant velocity";
  EXPECT_EQ(continued(one, {one.truth + Vec3d(0.0, 0.0, 400.0), 0, 0.2}), 0u) << "the prediction is elsewhere";
  EXPECT_EQ(continued(one, {one.truth, 1, 0.2}), 1u);
  // The marker is there already (reconstructed): nothing to continue.
  one.reconstruction.Clear();
  Marker3D there;
  there.position = one.truth;
  one.reconstruction.markers.push_back(there);
  continuation.Continue(one.rig, one.points, one.index_of, {{one.truth, 0, 0.2}}, &one.reconstruction);
  EXPECT_EQ(one.reconstruction.markers.size(), 1u);
  EXPECT_THROW(MarkerContinuation(MarkerContinuationOptions{.radius_px = 0.0}), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
