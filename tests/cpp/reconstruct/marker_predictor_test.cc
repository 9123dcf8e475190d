#include "irmocap/reconstruct/marker_predictor.h"

#include <gtest/gtest.h>

namespace irmocap {
namespace {

constexpr int64_t kFrameNs = 10'000'000;  // 100 frames/s

Reconstruction Markers(const std::vector<Vec3d>& positions, MarkerStatus status = MarkerStatus::kConfirmed) {
  Reconstruction r;
  for (const Vec3d& p : positions) {
    Marker3D m;
    m.position = p;
    m.status = status;
    r.markers.push_back(m);
  }
  return r;
}

TEST(MarkerPredictor, PredictsEachMarkerAtItsVelocityOnceSeenTwice) {
  MarkerPredictor predictor;
  std::vector<TrackPrediction> predicted;
  const Vec3d v_a(2000.0, 0.0, 0.0), v_b(0.0, -1000.0, 500.0);  // mm/s: a hand and a foot
  for (int f = 0; f < 5; ++f) {
    const double t = f * 0.01;
    predictor.Update(Markers({Vec3d(0, 0, 1000) + v_a * t, Vec3d(300, 0, 100) + v_b * t}), f * kFrameNs);
    predictor.Predict((f + 1) * kFrameNs, &predicted);
    if (f == 0) {
      EXPECT_TRUE(predicted.empty()) << "one frame gives no velocity";
      continue;
    }
    ASSERT_EQ(predicted.size(), 2u);
    EXPECT_NEAR(glm::length(predicted[0].position_mm - (Vec3d(0, 0, 1000) + v_a * (t + 0.01))), 0.0, 1e-6);
    EXPECT_NEAR(glm::length(predicted[1].position_mm - (Vec3d(300, 0, 100) + v_b * (t + 0.01))), 0.0, 1e-6);
  }
}

TEST(MarkerPredictor, FollowsOnlyConfirmedMarkersAndForgetsLostOnes) {
  MarkerPredictor predictor(MarkerPredictorOptions{.max_missed_frames = 2});
  std::vector<TrackPrediction> predicted;
  predictor.Update(Markers({Vec3d(0, 0, 0)}), 0);
  predictor.Update(Markers({Vec3d(5, 0, 0)}), kFrameNs);
  predictor.Update(Markers({Vec3d(500, 500, 500)}, MarkerStatus::kAmbiguous), 2 * kFrameNs);  // a ghost: not followed
  predictor.Predict(3 * kFrameNs, &predicted);
  ASSERT_EQ(predicted.size(), 1u);
  EXPECT_NEAR(predicted[0].position_mm.x, 15.0, 1e-9);  // went on at its velocity through the missed frame
  predictor.Update(Markers({}), 3 * kFrameNs);
  EXPECT_EQ(predictor.NumTracks(), 1u);
  predictor.Update(Markers({}), 4 * kFrameNs);
  EXPECT_EQ(predictor.NumTracks(), 0u) << "dropped after 2 missed frames";
}

TEST(MarkerPredictor, CountsContinuedFramesAndHowFarEachStepBrokeFromConstantVelocity) {
  MarkerPredictor predictor;
  std::vector<TrackPrediction> predicted;
  auto at = [](double x, MarkerStatus status = MarkerStatus::kConfirmed) { return Markers({Vec3d(x, 0, 0)}, status); };
  predictor.Update(at(0), 0);
  predictor.Update(at(10), kFrameNs);
  predictor.Update(at(20), 2 * kFrameNs);  // a steady step
  predictor.Predict(3 * kFrameNs, &predicted);
  ASSERT_EQ(predicted.size(), 1u);
  EXPECT_NEAR(predicted[0].last_step_change_mm, 0.0, 1e-9);
  EXPECT_EQ(predicted[0].continued_frames, 0);
  predictor.Update(at(34, MarkerStatus::kPredicted), 3 * kFrameNs);  // 4 mm more than the step before
  predictor.Predict(4 * kFrameNs, &predicted);
  ASSERT_EQ(predicted.size(), 1u);
  EXPECT_NEAR(predicted[0].last_step_change_mm, 4.0, 1e-9);
  EXPECT_EQ(predicted[0].continued_frames, 1);
  predictor.Update(at(48), 4 * kFrameNs);
  predictor.Predict(5 * kFrameNs, &predicted);
  EXPECT_EQ(predicted[0].continued_frames, 0) << "measured again";
  EXPECT_EQ(predictor.NumTracks(), 1u) << "a continued marker keeps its track, it starts none";
}

TEST(MarkerPredictor, AMarkerBeyondTheGateStartsANewTrack) {
  MarkerPredictor predictor(MarkerPredictorOptions{.gate_mm = 20.0});
  predictor.Update(Markers({Vec3d(0, 0, 0)}), 0);
  predictor.Update(Markers({Vec3d(50, 0, 0)}), kFrameNs);
  EXPECT_EQ(predictor.NumTracks(), 2u);  // the old one (missed once) and a new one
  std::vector<TrackPrediction> predicted;
  predictor.Predict(2 * kFrameNs, &predicted);
  EXPECT_TRUE(predicted.empty()) << "neither has a velocity";
}

TEST(MarkerPredictor, ASeekOrStallForgetsTheHistory) {
  MarkerPredictor predictor;
  predictor.Update(Markers({Vec3d(0, 0, 0)}), 0);
  predictor.Update(Markers({Vec3d(1, 0, 0)}), kFrameNs);
  predictor.Update(Markers({Vec3d(2, 0, 0)}), kFrameNs / 2);  // back in time: a seek
  std::vector<TrackPrediction> predicted;
  predictor.Predict(kFrameNs, &predicted);
  EXPECT_TRUE(predicted.empty());
  predictor.Update(Markers({Vec3d(3, 0, 0)}), kFrameNs);
  predictor.Update(Markers({Vec3d(4, 0, 0)}), kFrameNs + 1'000'000'000);  // a second later: a stall
  predictor.Predict(kFrameNs + 1'010'000'000, &predicted);
  EXPECT_TRUE(predicted.empty());
  EXPECT_THROW(MarkerPredictor(MarkerPredictorOptions{.gate_mm = 0.0}), std::invalid_argument);
}

TEST(MarkerPredictor, ProjectsIntoACameraOnlyWhatIsInFrontAndInside) {
  Camera camera{"cam0", CameraModel{640, 480, 600.0, 600.0, 319.5, 239.5, {}}, {}};
  MarkerPredictor predictor;
  for (int f = 0; f < 2; ++f)
    predictor.Update(Markers({Vec3d(0, 0, 3000 + f), Vec3d(0, 0, -3000), Vec3d(5000, 0, 1000)}), f * kFrameNs);
  std::vector<Vec2d> pixels;
  predictor.PredictInImage(2 * kFrameNs, camera, &pixels);
  ASSERT_EQ(pixels.size(), 1u);
  EXPECT_NEAR(pixels[0].x, 319.5, 1e-9);
  predictor.PredictInImage(kFrameNs, camera, &pixels);  // not after the last update: nothing
  EXPECT_TRUE(pixels.empty());
}

}  // namespace
}  // namespace irmocap
