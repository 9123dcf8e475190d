// The calibration report's coverage image agrees with its numbers: a region is outlined and filled
// green as covered exactly when coverage_fraction counts it (kCoveredRegionMinSamples samples),
// red otherwise, and a legend under the panels says so.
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
      // The fill at the cell's lower right (clear of its number and the sample dots): green when
      // covered, red when not.
      const cv::Vec3b fill = image.at<cv::Vec3b>(kTitle + (row + 1) * kPanelHeight / 3 - 6,
                                                 (column + 1) * kPanelWidth / 3 - 6);
      const bool green = fill[1] > fill[2] + 40, red = fill[2] > fill[1] + 40;  // BGR
      EXPECT_EQ(green, count >= kCoveredRegionMinSamples) << "region " << row << "," << column << ": " << count;
      EXPECT_EQ(red, count < kCoveredRegionMinSamples) << "region " << row << "," << column << ": " << count;
    }
  }
  // The legend: a row under the panels holding both colours' swatches and text.
  ASSERT_GE(image.rows, kTitle + kPanelHeight + 16);
  const cv::Mat legend = image.rowRange(kTitle + kPanelHeight + 2, image.rows);
  int text_pixels = 0;
  for (int y = 0; y < legend.rows; ++y) {
    for (int x = 0; x < legend.cols; ++x) text_pixels += legend.at<cv::Vec3b>(y, x)[0] > 150;
  }
  EXPECT_GT(text_pixels, 100) << "no legend under the panels";
}

}  // namespace
}  // namespace irmocap
