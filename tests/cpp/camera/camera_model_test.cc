#include "irmocap/camera/camera_model.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <random>

namespace irmocap {
namespace {

CameraModel DistortedVga() {
  return CameraModel{640, 480, 610.0, 615.0, 322.0, 237.0, {-0.28, 0.11, 0.0012, -0.0008, -0.02}};
}

TEST(CameraModel, ProjectMatchesOpenCvProjectPoints) {
  const CameraModel m = DistortedVga();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 200; ++i) points.emplace_back(u(rng) * 1500, u(rng) * 1100, 2500 + 1000 * u(rng));
  const cv::Matx33d k(m.fx, 0, m.cx, 0, m.fy, m.cy, 0, 0, 1);
  const std::vector<double> dist(m.distortion.begin(), m.distortion.end());
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, dist, expected);
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec2d p = m.Project(Vec3d(points[i].x, points[i].y, points[i].z));
    EXPECT_NEAR(p.x, expected[i].x, 1e-9);
    EXPECT_NEAR(p.y, expected[i].y, 1e-9);
  }
}

TEST(CameraModel, UndistortInvertsDistortAndAgreesWithOpenCv) {
  const CameraModel m = DistortedVga();
  const cv::Matx33d k(m.fx, 0, m.cx, 0, m.fy, m.cy, 0, 0, 1);
  const std::vector<double> dist(m.distortion.begin(), m.distortion.end());
  double worst = 0.0, worst_cv = 0.0;
  for (int y = 0; y < m.height; y += 16) {
    for (int x = 0; x < m.width; x += 16) {
      const Vec2d pixel(x, y);
      const Vec2d n = m.NormalizedFromPixel(pixel);
      const Vec2d back = m.Project(Vec3d(n.x, n.y, 1.0));
      worst = std::max(worst, glm::length(back - pixel));
      std::vector<cv::Point2d> in{{double(x), double(y)}}, out;
      cv::undistortPoints(in, out, k, dist, cv::noArray(), cv::noArray(),
                          cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-14));
      worst_cv = std::max(worst_cv, glm::length(Vec2d(out[0].x, out[0].y) - n) * m.fx);
    }
  }
  EXPECT_LT(worst, 1e-8) << "round trip pixel -> ray -> pixel";
  EXPECT_LT(worst_cv, 1e-3) << "same undistorted point as OpenCV (pixels)";
}

TEST(CameraModel, UndistortPixelIsIdentityWithoutDistortion) {
  CameraModel m{640, 480, 600, 600, 320, 240, {}};
  const Vec2d p = m.UndistortPixel(Vec2d(100.25, 33.5));
  EXPECT_DOUBLE_EQ(p.x, 100.25);
  EXPECT_DOUBLE_EQ(p.y, 33.5);
  EXPECT_TRUE(std::isnan(m.Project(Vec3d(0, 0, -1)).x));
}

TEST(CameraModel, CheckNamesTheBadValue) {
  CameraModel m{640, 480, -1.0, 600, 320, 240, {}};
  try {
    m.Check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("focal"), std::string::npos);
  }
}

}  // namespace
}  // namespace irmocap
