// Intrinsic calibration against rendered board images with a known camera: the focal length within
// 0.2 % and undistorted points within 0.1 px of the truth; rejection of bad views with reasons.
#include "irmocap/calibrate/intrinsics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <opencv2/imgproc.hpp>

#include "irmocap/calibrate/board_renderer.h"
#include "irmocap/calibrate/calibration_board.h"
#include "irmocap/calibrate/image_files.h"
#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// The camera to recover: VGA, principal point off-centre, strong barrel distortion.
CameraModel TruthCamera() {
  return CameraModel{640, 480, 800.0, 801.5, 327.3, 236.1, {-0.25, 0.08, 0.0008, -0.0005, -0.01}};
}

Mat3d RotationXYZ(double ax_deg, double ay_deg, double az_deg) {
  return Rigid3::RotationFromAxisAngle({0.0, 0.0, az_deg * kDegToRad}) *
         Rigid3::RotationFromAxisAngle({ax_deg * kDegToRad, 0.0, 0.0}) *
         Rigid3::RotationFromAxisAngle({0.0, ay_deg * kDegToRad, 0.0});
}

// cam_from_board with the board centre at `centre_in_cam` (mm), turned by the given angles.
Rigid3 BoardPose(const CalibrationBoard& board, const Vec3d& centre_in_cam, double ax_deg, double ay_deg,
                 double az_deg) {
  const Vec3d centre_in_board(0.5 * (board.inner_corners_x - 1) * board.square_mm,
                              0.5 * (board.inner_corners_y - 1) * board.square_mm, 0.0);
  Rigid3 pose;
  pose.rotation = RotationXYZ(ax_deg, ay_deg, az_deg);
  pose.translation = centre_in_cam - pose.rotation * centre_in_board;
  return pose;
}

// True if the whole board with its white margin is in the image, `margin_px` from the border.
bool BoardInImage(const CameraModel& camera, const CalibrationBoard& board, const Rigid3& cam_from_board,
                  double margin_mm, double margin_px) {
  const int steps = 20;
  const double x0 = board.MinXMm() - margin_mm, x1 = board.MaxXMm() + margin_mm;
  const double y0 = board.MinYMm() - margin_mm, y1 = board.MaxYMm() + margin_mm;
  for (int i = 0; i <= steps; ++i) {
    const double a = static_cast<double>(i) / steps;
    for (const Vec3d& q : {Vec3d(x0 + a * (x1 - x0), y0, 0), Vec3d(x0 + a * (x1 - x0), y1, 0),
                           Vec3d(x0, y0 + a * (y1 - y0), 0), Vec3d(x1, y0 + a * (y1 - y0), 0)}) {
      const Vec3d in_cam = cam_from_board * q;
      if (in_cam.z <= 0.0 || !camera.InImage(camera.Project(in_cam), margin_px)) return false;
    }
  }
  return true;
}

// `count` poses spread over the image (the boards reach its edges and corners), tilted 15-40
// degrees in varied directions, 330-600 mm away. Deterministic for a seed.
std::vector<Rigid3> VariedPoses(const CameraModel& camera, const CalibrationBoard& board, int count, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Rigid3> poses;
  int k = 0, attempt = 0;
  while (static_cast<int>(poses.size()) < count && k < 10 * count) {
    if (++attempt > 1000) {  // no board fits this region at the drawn distances: go to the next
      ++k;
      attempt = 0;
    }
    // Aim at a 3 x 3 grid of image regions in turn, so every part of the image is covered.
    const double u = ((k % 3) + unit(rng)) / 3.0 * camera.width, v = (((k / 3) % 3) + unit(rng)) / 3.0 * camera.height;
    const double z = 330.0 + 270.0 * unit(rng);
    const Vec2d n = camera.NormalizedFromPixel({u, v});
    const double tilt = 15.0 + 25.0 * unit(rng), direction = 2.0 * M_PI * unit(rng);
    const Rigid3 pose = BoardPose(board, Vec3d(n.x * z, n.y * z, z), tilt * std::cos(direction),
                                  tilt * std::sin(direction), -20.0 + 40.0 * unit(rng));
    if (BoardInImage(camera, board, pose, BoardRenderOptions{}.margin_mm, 3.0)) {
      poses.push_back(pose);
      ++k;
      attempt = 0;
    }
  }
  return poses;
}

std::vector<FrameBuffer> Render(const CameraModel& camera, const CalibrationBoard& board,
                                const std::vector<Rigid3>& poses, BoardRenderOptions options = {}) {
  std::vector<FrameBuffer> images;
  for (size_t i = 0; i < poses.size(); ++i) {
    options.seed = 1000 + i;
    images.push_back(RenderBoardImage(camera, poses[i], board, options));
  }
  return images;
}

std::vector<ImageView> Views(const std::vector<FrameBuffer>& images) {
  std::vector<ImageView> views;
  for (const FrameBuffer& image : images) views.push_back(image.View());
  return views;
}

// Largest distance between the ideal (undistorted) pixels the two models give for `pixels`.
double MaxUndistortDifferencePx(const CameraModel& estimate, const CameraModel& truth, const std::vector<Vec2d>& pixels) {
  double worst = 0.0;
  for (const Vec2d& p : pixels) worst = std::max(worst, glm::length(estimate.UndistortPixel(p) - truth.UndistortPixel(p)));
  return worst;
}

// Points of a 10 px grid inside the convex hull of `observed` (the part of the image the boards
// covered; beyond it the distortion is extrapolated).
std::vector<Vec2d> GridInsideHull(const std::vector<Vec2d>& observed, int width, int height) {
  std::vector<cv::Point2f> points, hull;
  for (const Vec2d& p : observed) points.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
  cv::convexHull(points, hull);
  std::vector<Vec2d> grid;
  for (int y = 0; y < height; y += 10)
    for (int x = 0; x < width; x += 10)
      if (cv::pointPolygonTest(hull, cv::Point2f(static_cast<float>(x), static_cast<float>(y)), false) >= 0) grid.emplace_back(x, y);
  return grid;
}

// The shared scene: 20 varied views of a 9 x 6 board, rendered once.
struct Scene {
  CameraModel truth = TruthCamera();
  CalibrationBoard board;
  std::vector<Rigid3> poses;
  std::vector<FrameBuffer> images;
};
const Scene& SharedScene() {
  static const Scene* scene = [] {
    auto* s = new Scene;
    s->poses = VariedPoses(s->truth, s->board, 20, 7);
    const auto start = std::chrono::steady_clock::now();
    s->images = Render(s->truth, s->board, s->poses);
    std::printf("rendered %zu VGA board images in %.2f s\n", s->images.size(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    return s;
  }();
  return *scene;
}

TEST(CalibrationBoard, CornersAreRowByRowAndSquaresAlternate) {
  const CalibrationBoard board{4, 3, 10.0};
  const auto corners = board.CornersInBoard();
  ASSERT_EQ(corners.size(), 12u);
  EXPECT_EQ(corners[1], Vec3d(10, 0, 0));
  EXPECT_EQ(corners[4], Vec3d(0, 10, 0));
  EXPECT_EQ(corners[11], Vec3d(30, 20, 0));
  EXPECT_TRUE(board.IsBlackAt(-5, -5));
  EXPECT_FALSE(board.IsBlackAt(5, -5));
  EXPECT_TRUE(board.IsBlackAt(5, 5));
  EXPECT_FALSE(board.IsBlackAt(-15, 5));  // outside the squares: the white margin
  EXPECT_THROW((CalibrationBoard{5, 5, 10.0}.Check()), std::invalid_argument);
  try {
    CalibrationBoard{9, 6, -1.0}.Check();
    FAIL() << "a negative square size must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("square_mm"), std::string::npos) << e.what();
  }
}

TEST(BoardRenderer, SquaresLandWhereTheCameraProjectsThem) {
  const Scene& scene = SharedScene();
  BoardRenderOptions clean;
  clean.noise_sigma = 0.0;
  clean.blur_sigma_px = 0.0;
  const FrameBuffer image = RenderBoardImage(scene.truth, scene.poses[0], scene.board, clean);
  // The centre of every square, projected with the distortion, is black or white as the board says.
  const double s = scene.board.square_mm;
  int checked = 0;
  for (int j = -1; j < scene.board.inner_corners_y; ++j)
    for (int i = -1; i < scene.board.inner_corners_x; ++i) {
      const Vec2d p = scene.truth.Project(scene.poses[0] * Vec3d((i + 0.5) * s, (j + 0.5) * s, 0.0));
      const uint8_t value = image.View().At(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
      EXPECT_EQ(value, scene.board.IsBlackAt((i + 0.5) * s, (j + 0.5) * s) ? 30 : 220) << i << ", " << j;
      ++checked;
    }
  EXPECT_EQ(checked, 70);
  // Deterministic, and the seed changes the noise.
  BoardRenderOptions noisy;
  noisy.seed = 5;
  EXPECT_EQ(RenderBoardImage(scene.truth, scene.poses[0], scene.board, noisy).pixels,
            RenderBoardImage(scene.truth, scene.poses[0], scene.board, noisy).pixels);
  BoardRenderOptions other = noisy;
  other.seed = 6;
  EXPECT_NE(RenderBoardImage(scene.truth, scene.poses[0], scene.board, noisy).pixels,
            RenderBoardImage(scene.truth, scene.poses[0], scene.board, other).pixels);
  BoardRenderOptions bad;
  bad.samples_per_axis = 0;
  EXPECT_THROW(RenderBoardImage(scene.truth, scene.poses[0], scene.board, bad), std::invalid_argument);
}

TEST(CalibrateIntrinsics, RecoversFocalLengthAndDistortion) {
  const Scene& scene = SharedScene();
  ASSERT_EQ(scene.images.size(), 20u);
  const auto start = std::chrono::steady_clock::now();
  const IntrinsicsResult result = CalibrateIntrinsics(Views(scene.images), scene.board);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%scalibrated in %.2f s\n", result.Summary().c_str(), seconds);
  ASSERT_TRUE(result.ok) << result.Summary();
  EXPECT_EQ(result.num_used_views, 20) << result.Summary();
  EXPECT_TRUE(result.warnings.empty()) << result.Summary();
  const CameraModel& estimate = result.camera_model;
  const CameraModel& truth = scene.truth;
  EXPECT_EQ(estimate.width, 640);
  EXPECT_EQ(estimate.height, 480);
  const double fx_error = std::abs(estimate.fx / truth.fx - 1.0), fy_error = std::abs(estimate.fy / truth.fy - 1.0);
  std::printf("focal error: fx %.4f %%, fy %.4f %%; principal point error %.3f, %.3f px\n", 100 * fx_error,
              100 * fy_error, estimate.cx - truth.cx, estimate.cy - truth.cy);
  EXPECT_LT(fx_error, 0.002);
  EXPECT_LT(fy_error, 0.002);
  EXPECT_NEAR(estimate.cx, truth.cx, 2.0);
  EXPECT_NEAR(estimate.cy, truth.cy, 2.0);
  EXPECT_LT(result.rms_px, 0.1);

  // Every true board corner (distorted by the truth) undistorts to the same ideal pixel.
  std::vector<Vec2d> corners_px;
  for (const Rigid3& pose : scene.poses)
    for (const Vec3d& q : scene.board.CornersInBoard()) corners_px.push_back(truth.Project(pose * q));
  const double corner_error = MaxUndistortDifferencePx(estimate, truth, corners_px);
  // So does every point of a 10 px grid over the part of the image the boards covered.
  const std::vector<Vec2d> grid_px = GridInsideHull(corners_px, truth.width, truth.height);
  ASSERT_GT(grid_px.size(), 1500u);  // 60 % of the image
  const double grid_error = MaxUndistortDifferencePx(estimate, truth, grid_px);
  // Outside, out to the image corners, the distortion is extrapolated: reported, not asserted.
  std::vector<Vec2d> whole_px;
  for (int y = 0; y < truth.height; y += 10)
    for (int x = 0; x < truth.width; x += 10) whole_px.emplace_back(x, y);
  std::printf("undistortion error: board corners max %.4f px, grid inside the boards' hull (%zu points) max %.4f px, "
              "whole image max %.4f px\n",
              corner_error, grid_px.size(), grid_error, MaxUndistortDifferencePx(estimate, truth, whole_px));
  EXPECT_LT(corner_error, 0.1);
  EXPECT_LT(grid_error, 0.1);
  // The truth's own images would not pass a model that ignores the distortion: the check has teeth.
  CameraModel pinhole = estimate;
  pinhole.distortion = {};
  EXPECT_GT(MaxUndistortDifferencePx(pinhole, truth, corners_px), 10.0);

  // Detected corners sit on the truth's projections (in board order, or read from the other end).
  double sum_squared = 0.0;
  for (size_t v = 0; v < scene.images.size(); ++v) {
    const IntrinsicsView& view = result.views[v];
    ASSERT_EQ(view.corners_px.size(), 54u);
    const Vec2d* truth_px = &corners_px[54 * v];
    const bool reversed = glm::length(view.corners_px[0] - truth_px[0]) > glm::length(view.corners_px[0] - truth_px[53]);
    for (size_t i = 0; i < 54; ++i) {
      const Vec2d d = view.corners_px[i] - truth_px[reversed ? 53 - i : i];
      sum_squared += glm::dot(d, d);
    }
    EXPECT_EQ(view.status, ViewStatus::kUsed);
    EXPECT_TRUE(view.reason.empty());
    EXPECT_LT(view.rms_px, 0.15) << "view " << v;
    EXPECT_GT(view.tilt_deg, 10.0) << "view " << v;
  }
  const double corner_rms_px = std::sqrt(sum_squared / static_cast<double>(corners_px.size()));
  std::printf("detected corners: %.4f px RMS from the truth\n", corner_rms_px);
  EXPECT_LT(corner_rms_px, 0.05);

  // Without the corner refinement in rectified views: still a calibration, from other corners.
  IntrinsicsOptions unrefined;
  unrefined.refinement_passes = 0;
  const IntrinsicsResult plain = CalibrateIntrinsics(Views(scene.images), scene.board, unrefined);
  ASSERT_TRUE(plain.ok) << plain.Summary();
  EXPECT_LT(std::abs(plain.camera_model.fx / truth.fx - 1.0), 0.002);
  EXPECT_NE(plain.views[0].corners_px, result.views[0].corners_px);
  std::printf("without refinement: fx error %.4f %%, board corners max %.4f px\n",
              100 * std::abs(plain.camera_model.fx / truth.fx - 1.0),
              MaxUndistortDifferencePx(plain.camera_model, truth, corners_px));
}

TEST(CalibrateIntrinsics, SameInputGivesTheSameResult) {
  const Scene& scene = SharedScene();
  const std::vector<ImageView> views = Views(scene.images);
  const std::vector<ImageView> first(views.begin(), views.begin() + 8);
  const IntrinsicsResult a = CalibrateIntrinsics(first, scene.board);
  const IntrinsicsResult b = CalibrateIntrinsics(first, scene.board);
  ASSERT_TRUE(a.ok) << a.Summary();
  EXPECT_EQ(a.camera_model.fx, b.camera_model.fx);
  EXPECT_EQ(a.camera_model.cy, b.camera_model.cy);
  EXPECT_EQ(a.camera_model.distortion, b.camera_model.distortion);
  EXPECT_EQ(a.rms_px, b.rms_px);
  for (size_t v = 0; v < first.size(); ++v) EXPECT_EQ(a.views[v].corners_px, b.views[v].corners_px);
  // And the rendering that fed it is byte-identical when repeated.
  EXPECT_EQ(Render(scene.truth, scene.board, {scene.poses[3]})[0].pixels,
            RenderBoardImage(scene.truth, scene.poses[3], scene.board, [] {
              BoardRenderOptions o;
              o.seed = 1000;
              return o;
            }()).pixels);
}

// `count` good views from the shared scene followed by `extra`.
std::vector<ImageView> GoodViewsAnd(size_t count, const std::vector<FrameBuffer>& extra) {
  std::vector<ImageView> views = Views(SharedScene().images);
  views.resize(count);
  for (const FrameBuffer& image : extra) views.push_back(image.View());
  return views;
}

bool Contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(CalibrateIntrinsics, RejectsBlurredViewsWithTheReason) {
  const Scene& scene = SharedScene();
  BoardRenderOptions blurred;
  blurred.blur_sigma_px = 3.0;
  const std::vector<FrameBuffer> extra = {RenderBoardImage(scene.truth, scene.poses[10], scene.board, blurred),
                                          RenderBoardImage(scene.truth, scene.poses[11], scene.board, blurred)};
  const IntrinsicsResult result = CalibrateIntrinsics(GoodViewsAnd(8, extra), scene.board);
  ASSERT_TRUE(result.ok) << result.Summary();
  EXPECT_EQ(result.num_used_views, 8);
  for (size_t v : {8u, 9u}) {
    const IntrinsicsView& view = result.views[v];
    EXPECT_TRUE(view.found) << "the blurred board is still found, then refused for its blur";
    EXPECT_EQ(view.status, ViewStatus::kBlurred);
    EXPECT_GT(view.edge_width_px, IntrinsicsOptions{}.max_edge_width_px);
    EXPECT_TRUE(Contains(view.reason, "image " + std::to_string(v) + ": the board is blurred")) << view.reason;
    EXPECT_TRUE(Contains(view.reason, "hold the board still")) << view.reason;
    EXPECT_TRUE(Contains(result.Summary(), view.reason));
  }
  for (size_t v = 0; v < 8; ++v) EXPECT_LT(result.views[v].edge_width_px, IntrinsicsOptions{}.max_edge_width_px);
}

TEST(CalibrateIntrinsics, RejectsImagesWithoutTheBoard) {
  const Scene& scene = SharedScene();
  // A flat grey image, and a board with other corner counts than the one asked for.
  FrameBuffer empty_scene(640, 480);
  std::fill(empty_scene.pixels.begin(), empty_scene.pixels.end(), uint8_t{90});
  const CalibrationBoard other{7, 5, 30.0};
  const FrameBuffer other_board = RenderBoardImage(scene.truth, BoardPose(other, {0, 0, 500}, 20, 10, 0), other);
  const IntrinsicsResult result = CalibrateIntrinsics(GoodViewsAnd(6, {empty_scene, other_board}), scene.board);
  ASSERT_TRUE(result.ok) << result.Summary();
  for (size_t v : {6u, 7u}) {
    EXPECT_EQ(result.views[v].status, ViewStatus::kNotFound);
    EXPECT_FALSE(result.views[v].found);
    EXPECT_TRUE(result.views[v].corners_px.empty());
    EXPECT_TRUE(Contains(result.views[v].reason, "the board (9 x 6 inner corners) was not found")) << result.views[v].reason;
  }
}

TEST(CalibrateIntrinsics, RejectsDuplicateOutlierWrongSizeAndTinyViews) {
  const Scene& scene = SharedScene();
  BoardRenderOptions other_noise;
  other_noise.seed = 99;
  // The same pose again (new noise); a view through another lens (no distortion), which no
  // single model fits together with the rest; and a view of another size.
  CameraModel other_lens = scene.truth;
  other_lens.distortion = {};
  CameraModel small = scene.truth;
  small.width = 320;
  small.height = 240;
  small.cx /= 2;
  small.cy /= 2;
  const std::vector<FrameBuffer> extra = {
      RenderBoardImage(scene.truth, scene.poses[2], scene.board, other_noise),
      RenderBoardImage(other_lens, scene.poses[13], scene.board),
      RenderBoardImage(small, BoardPose(scene.board, {0, 0, 900}, 20, 0, 0), scene.board),
      RenderBoardImage(scene.truth, BoardPose(scene.board, {0, 0, 2300}, 15, 10, 0), scene.board)};
  const IntrinsicsResult result = CalibrateIntrinsics(GoodViewsAnd(12, extra), scene.board);
  ASSERT_TRUE(result.ok) << result.Summary();
  EXPECT_EQ(result.num_used_views, 12);
  EXPECT_EQ(result.views[12].status, ViewStatus::kDuplicate);
  EXPECT_TRUE(Contains(result.views[12].reason, "nearly the same view as image 2")) << result.views[12].reason;
  EXPECT_EQ(result.views[13].status, ViewStatus::kOutlier);
  EXPECT_TRUE(Contains(result.views[13].reason, "reprojection error")) << result.views[13].reason;
  EXPECT_GT(result.views[13].rms_px, 10 * result.rms_px);
  EXPECT_EQ(result.views[14].status, ViewStatus::kWrongSize);
  EXPECT_TRUE(Contains(result.views[14].reason, "320x240")) << result.views[14].reason;
  EXPECT_EQ(result.views[15].status, ViewStatus::kTooSmall) << result.views[15].reason;
  EXPECT_TRUE(result.views[15].found);
  EXPECT_TRUE(Contains(result.views[15].reason, "bring it closer")) << result.views[15].reason;
  // Without the outlier the estimate is as good as from the clean views.
  EXPECT_LT(std::abs(result.camera_model.fx / scene.truth.fx - 1.0), 0.002);
}

TEST(CalibrateIntrinsics, TooFewViewsIsNotOk) {
  const IntrinsicsResult result = CalibrateIntrinsics(GoodViewsAnd(3, {}), SharedScene().board);
  EXPECT_FALSE(result.ok);
  ASSERT_EQ(result.errors.size(), 1u);
  EXPECT_TRUE(Contains(result.errors[0], "only 3 usable views of 3 (need at least 5)")) << result.errors[0];
  EXPECT_TRUE(Contains(result.Summary(), "failed"));
  // Exactly the minimum works.
  EXPECT_TRUE(CalibrateIntrinsics(GoodViewsAnd(5, {}), SharedScene().board).ok);
  EXPECT_FALSE(CalibrateIntrinsics({}, SharedScene().board).ok);
}

TEST(CalibrateIntrinsics, FrontoParallelViewsAskForTilt) {
  const Scene& scene = SharedScene();
  std::vector<Rigid3> poses;
  for (int k = 0; k < 9; ++k) {
    const double z = 650.0 + 30.0 * k;
    poses.push_back(BoardPose(scene.board, {40.0 * (k % 3 - 1), 25.0 * (k / 3 - 1), z}, 0.0, 0.0, 5.0 * (k - 4)));
    ASSERT_TRUE(BoardInImage(scene.truth, scene.board, poses.back(), 25.0, 3.0)) << k;
  }
  const std::vector<FrameBuffer> images = Render(scene.truth, scene.board, poses);
  const IntrinsicsResult result = CalibrateIntrinsics(Views(images), scene.board);
  std::printf("%s", result.Summary().c_str());
  EXPECT_FALSE(result.ok);
  ASSERT_FALSE(result.errors.empty());
  EXPECT_TRUE(Contains(result.errors[0], "fronto-parallel")) << result.errors[0];
  EXPECT_TRUE(Contains(result.errors[0], "tilt the board")) << result.errors[0];
  // The same views plus tilted ones calibrate.
  std::vector<ImageView> mixed = Views(images);
  for (size_t v = 0; v < 6; ++v) mixed.push_back(scene.images[v].View());
  EXPECT_TRUE(CalibrateIntrinsics(mixed, scene.board).ok);
}

TEST(CalibrateIntrinsics, BoardsOnlyInTheMiddleGiveACoverageWarning) {
  const Scene& scene = SharedScene();
  std::vector<Rigid3> poses;
  for (int k = 0; k < 8; ++k) {
    const double direction = k * M_PI / 4.0;
    poses.push_back(BoardPose(scene.board, {0.0, 0.0, 650.0}, 30.0 * std::cos(direction), 30.0 * std::sin(direction), 0.0));
  }
  const IntrinsicsResult result = CalibrateIntrinsics(Views(Render(scene.truth, scene.board, poses)), scene.board);
  ASSERT_TRUE(result.ok) << result.Summary();
  ASSERT_EQ(result.warnings.size(), 1u) << result.Summary();
  EXPECT_TRUE(Contains(result.warnings[0], "of 16 image regions")) << result.warnings[0];
  EXPECT_TRUE(Contains(result.warnings[0], "show the board near the image edges")) << result.warnings[0];
}

TEST(CalibrateIntrinsics, BadParametersThrowWithTheName) {
  const std::vector<ImageView> views = GoodViewsAnd(5, {});
  const auto message_of = [&](const IntrinsicsOptions& options, const CalibrationBoard& board,
                              const std::vector<ImageView>& images) -> std::string {
    try {
      CalibrateIntrinsics(images, board, options);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  IntrinsicsOptions few;
  few.min_views = 2;
  EXPECT_TRUE(Contains(message_of(few, CalibrationBoard{}, views), "min_views"));
  IntrinsicsOptions outlier;
  outlier.outlier_factor = 0.5;
  EXPECT_TRUE(Contains(message_of(outlier, CalibrationBoard{}, views), "outlier_factor"));
  EXPECT_TRUE(Contains(message_of({}, CalibrationBoard{9, 6, 0.0}, views), "square_mm"));
  std::vector<ImageView> with_empty = views;
  with_empty.push_back(ImageView{});
  EXPECT_TRUE(Contains(message_of({}, CalibrationBoard{}, with_empty), "image 5 is empty"));
}

TEST(ImageFiles, ReadsAFolderBackAndNamesBadFiles) {
  const Scene& scene = SharedScene();
  const auto folder = FreshTestFolder("intrinsics_images");
  EXPECT_THROW(ListImageFiles(folder), FileError);  // empty
  for (int i = 0; i < 3; ++i) WriteGreyImage(folder / ("board_" + std::to_string(i) + ".png"), scene.images[i].View());
  std::ofstream(folder / "notes.txt") << "not an image";
  const auto files = ListImageFiles(folder);
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0].filename(), "board_0.png");
  const auto images = ReadGreyImages(files);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(images[static_cast<size_t>(i)].pixels, scene.images[static_cast<size_t>(i)].pixels);
  const auto message_of = [](const std::vector<std::filesystem::path>& paths) -> std::string {
    try {
      ReadGreyImages(paths);
    } catch (const FileError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_TRUE(Contains(message_of({folder / "absent.png"}), "absent.png: file not found"));
  std::ofstream(folder / "broken.png") << "not a png";
  EXPECT_TRUE(Contains(message_of({folder / "broken.png"}), "broken.png: cannot be read as an image"));
  EXPECT_THROW(ListImageFiles(folder / "absent"), FileError);
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace irmocap
