// The calibration report's coverage image agrees with its numbers: a region is outlined as
// covered exactly when coverage_fraction counts it (kCoveredRegionMinSamples samples).
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "irmocap/calibrate/calibration_report.h"

namespace irmocap {
namespace {

// The image's layout (calibration_report.cc): one 320 x 240 panel per camera under a 24 px title.
constexpr int kPanelWidth = 320, kPanelHeight = 240, kTitle = 24;
const cv::Vec3b kCoveredOutline(80, 220, 80);  // BGR

TEST(CalibrationReportTest, CoverageImageOutlinesExactlyTheCoveredRegions) {
  CameraCalibrationQuality camera;
  camera.name = "cam0";
  camera.coverage = {0, 1, kCoveredRegionMinSamples - 1, kCoveredRegionMinSamples, 4, 29, 30, 100, 2};
  CalibrationReport report;
  report.cameras = {camera};
  report.image_sizes = {Vec2d(640.0, 480.0)};
  const std::vector<uint8_t> png = report.CoveragePng();
  const cv::Mat image = cv::imdecode(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  ASSERT_GE(image.rows, kTitle + kPanelHeight);
  for (int row = 0; row < kCoverageRows; ++row) {
    for (int column = 0; column < kCoverageColumns; ++column) {
      const int count = camera.coverage[row * kCoverageColumns + column];
      // Just inside the cell's left edge, half-way down: the outline if there is one.
      const int x = column * kPanelWidth / 3 + 1;
      const int y = kTitle + row * kPanelHeight / 3 + kPanelHeight / 6;
      const bool outlined = image.at<cv::Vec3b>(y, x) == kCoveredOutline;
      EXPECT_EQ(outlined, count >= kCoveredRegionMinSamples) << "region " << row << "," << column << ": " << count;
    }
  }
}

}  // namespace
}  // namespace irmocap
