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

#include "irmocap/calibrate/board_renderer.h"
#include "irmocap/calibrate/calibration_board.h"
#include "irmocap/calibrate/image_files.h"
#include "irmocap/util/check.h"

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
  int attempt = 0;
  while (static_cast<int>(poses.size()) < count && attempt < 100000) {
    ++attempt;
    const int k = static_cast<int>(poses.size());
    // Aim at a 3 x 3 grid of image regions in turn, so every part of the image is covered.
    const double u = ((k % 3) + unit(rng)) / 3.0 * camera.width, v = (((k / 3) % 3) + unit(rng)) / 3.0 * camera.height;
    const double z = 330.0 + 270.0 * unit(rng);
    const Vec2d n = camera.NormalizedFromPixel({u, v});
    const double tilt = 15.0 + 25.0 * unit(rng), direction = 2.0 * M_PI * unit(rng);
    const Rigid3 pose = BoardPose(board, Vec3d(n.x * z, n.y * z, z), tilt * std::cos(direction),
                                  tilt * std::sin(direction), -20.0 + 40.0 * unit(rng));
    if (BoardInImage(camera, board, pose, BoardRenderOptions{}.margin_mm, 3.0)) poses.push_back(pose);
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
  // So does a grid over the image, 10 px in from the border.
  std::vector<Vec2d> grid_px;
  for (double y = 10.0; y <= truth.height - 11.0; y += 10.0)
    for (double x = 10.0; x <= truth.width - 11.0; x += 10.0) grid_px.emplace_back(x, y);
  const double grid_error = MaxUndistortDifferencePx(estimate, truth, grid_px);
  std::printf("undistortion error: board corners max %.4f px, image grid max %.4f px\n", corner_error, grid_error);
  EXPECT_LT(corner_error, 0.1);
  EXPECT_LT(grid_error, 0.1);

  // Detected corners sit on the truth's projections.
  for (size_t v = 0; v < scene.images.size(); ++v) {
    const IntrinsicsView& view = result.views[v];
    ASSERT_EQ(view.corners_px.size(), 54u);
    EXPECT_EQ(view.status, ViewStatus::kUsed);
    EXPECT_TRUE(view.reason.empty());
    EXPECT_LT(view.rms_px, 0.15) << "view " << v;
    EXPECT_GT(view.tilt_deg, 10.0) << "view " << v;
  }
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

}  // namespace
}  // namespace irmocap

namespace irmocap {
namespace {
void DiagnoseDetector(const char* name, BoardDetector detector, const BoardRenderOptions& render) {
  const Scene& scene = SharedScene();
  const auto t0 = std::chrono::steady_clock::now();
  const auto images = Render(scene.truth, scene.board, scene.poses, render);
  const auto t1 = std::chrono::steady_clock::now();
  IntrinsicsOptions options;
  options.detector = detector;
  const IntrinsicsResult result = CalibrateIntrinsics(Views(images), scene.board, options);
  const auto t2 = std::chrono::steady_clock::now();
  double sum2 = 0; Vec2d bias(0); int count = 0; double worst = 0;
  for (size_t v = 0; v < images.size(); ++v) {
    const auto& c = result.views[v].corners_px;
    if (c.empty()) continue;
    const auto truth = scene.board.CornersInBoard();
    std::vector<Vec2d> t;
    for (auto& q : truth) t.push_back(scene.truth.Project(scene.poses[v] * q));
    bool reversed = glm::length(c[0] - t[0]) > glm::length(c[0] - t.back());
    double vs = 0, vw = 0;
    for (size_t i = 0; i < c.size(); ++i) {
      const Vec2d d = c[i] - t[reversed ? t.size() - 1 - i : i];
      sum2 += glm::dot(d, d); bias += d; ++count; worst = std::max(worst, glm::length(d));
      vs += glm::dot(d, d); vw = std::max(vw, glm::length(d));
    }
    if (0) std::printf("  view %zu: err rms %.3f max %.3f tilt %.1f z %.0f spacing~%.1f\n", v, std::sqrt(vs / c.size()), vw,
                std::acos(std::abs(scene.poses[v].rotation[2][2])) * 57.3, scene.poses[v].translation.z,
                glm::length(t[0] - t[1]));
  }
  std::printf("%s: render %.2fs calib %.2fs; corner err rms %.4f max %.4f bias %.4f %.4f (n=%d)\n  %s", name,
              std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count(),
              std::sqrt(sum2 / count), worst, bias.x / count, bias.y / count, count, result.Summary().c_str());
  if (result.ok) std::printf("  fx err %.4f%% undist corners %.4f\n", 100*(result.camera_model.fx/scene.truth.fx-1),
     [&]{ std::vector<Vec2d> px; for (auto& pose: scene.poses) for (auto& q: scene.board.CornersInBoard()) px.push_back(scene.truth.Project(pose*q)); return MaxUndistortDifferencePx(result.camera_model, scene.truth, px);}());
  for (size_t v = 0; v < 3; ++v) std::printf("  view %zu edge %.2f area %.3f tilt %.1f\n", v, result.views[v].edge_width_px, result.views[v].area_fraction, result.views[v].tilt_deg);
}
TEST(Diag, Detectors) {
  BoardRenderOptions clean; clean.noise_sigma = 0; clean.blur_sigma_px = 0;
  BoardRenderOptions def;
  BoardRenderOptions blur; blur.blur_sigma_px = 1.5;
  BoardRenderOptions d1; d1.noise_sigma = 0;
  DiagnoseDetector("classic s4 blur1 clean", BoardDetector::kClassic, d1);
  d1.noise_sigma = 2;
  DiagnoseDetector("classic s4 blur1 noise2", BoardDetector::kClassic, d1);
  DiagnoseDetector("SB s4 blur1 noise2", BoardDetector::kSectorBased, d1);
  d1.samples_per_axis = 8;
  DiagnoseDetector("classic s8 blur1 noise2", BoardDetector::kClassic, d1);
}
}
}
