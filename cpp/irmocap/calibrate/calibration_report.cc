#include "irmocap/calibrate/calibration_report.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

const char* const kColumnNames[kCoverageColumns] = {"left", "centre", "right"};  // region names
const char* const kRowNames[kCoverageRows] = {"top", "middle", "bottom"};
const cv::Scalar kCoveredOutline(80, 220, 80);  // BGR: a covered region in the coverage image
const cv::Scalar kCoveredFill(40, 150, 40);     // its fill at 30 samples and more (lighter below)
const cv::Scalar kTooFewFill(40, 40, 150);      // a region with too few samples

std::string RegionName(int row, int column) {
  if (row == 1 && column == 1) return "centre";
  if (row == 1) return StrCat(kColumnNames[column], " edge");
  if (column == 1) return StrCat(kRowNames[row], " edge");
  return StrCat(kRowNames[row], "-", kColumnNames[column], " corner");
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(ch) < 0x20) {
          std::ostringstream hex;
          hex << "\\u" << std::hex << std::setw(4) << std::setfill('0') << static_cast<int>(ch);
          out += hex.str();
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

std::string JsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << std::setprecision(10) << v;
  return s.str();
}

std::string ModelJson(const CameraModel& m) {
  std::ostringstream j;
  j << "{\"fx\": " << JsonNumber(m.fx) << ", \"fy\": " << JsonNumber(m.fy) << ", \"cx\": " << JsonNumber(m.cx)
    << ", \"cy\": " << JsonNumber(m.cy) << ", \"distortion\": [";
  for (size_t k = 0; k < m.distortion.size(); ++k) j << (k ? ", " : "") << JsonNumber(m.distortion[k]);
  j << "]}";
  return j.str();
}

// What was refined, from what to what, and how well it is determined (null: not determined).
std::string IntrinsicsJson(const CameraCalibrationQuality& c) {
  std::ostringstream j;
  j << "{\"refined\": " << (c.intrinsics_refined ? "true" : "false")
    << ", \"source\": " << JsonString(ToString(c.intrinsics_source));
  if (c.intrinsics_refined) {
    const IntrinsicsUncertainty& u = c.uncertainty;
    j << ", \"parameters\": [\"focal length\"" << (u.aspect_refined ? ", \"aspect ratio\"" : "")
      << ", \"principal point\", \"k1\", \"k2\"], \"held\": [" << (u.aspect_refined ? "" : "\"aspect ratio\", ")
      << "\"p1\", \"p2\", \"k3\"]"
      << ", \"focal_change_percent\": "
      << JsonNumber(100.0 * (c.intrinsics_after.fx / c.intrinsics_before.fx - 1.0))
      << ", \"determined\": " << (c.intrinsics_determined ? "true" : "false") << ", \"sd\": {\"fx_px\": "
      << JsonNumber(u.focal_sd_px) << ", \"fy_px\": " << JsonNumber(u.fy_sd_px) << ", \"cx_px\": "
      << JsonNumber(u.cx_sd_px) << ", \"cy_px\": " << JsonNumber(u.cy_sd_px) << ", \"k1\": " << JsonNumber(u.k1_sd)
      << ", \"k2\": " << JsonNumber(u.k2_sd) << ", \"corner_px\": " << JsonNumber(u.corner_sd_px) << "}";
    j << ", \"before\": " << ModelJson(c.intrinsics_before);
  }
  j << ", \"after\": " << ModelJson(c.intrinsics_after) << "}";
  return j.str();
}

// How well the pose is determined (expected errors relative to the rig as a whole; null: not
// estimated, e.g. a single marker without a scale).
std::string PoseJson(const CameraCalibrationQuality& c) {
  std::ostringstream j;
  const PoseUncertainty& u = c.pose_uncertainty;
  j << "{\"determined\": " << (c.pose_determined ? "true" : "false") << ", \"expected_error\": ";
  if (u.estimated) {
    j << "{\"centre_mm\": " << JsonNumber(u.centre_sd_mm) << ", \"rotation_deg\": " << JsonNumber(u.rotation_sd_deg)
      << ", \"focal_percent\": " << JsonNumber(u.focal_sd_percent) << "}";
  } else {
    j << "null";
  }
  j << "}";
  return j.str();
}

}  // namespace

const char* ToString(CalibrationStatus status) {
  switch (status) {
    case CalibrationStatus::kGood: return "good";
    case CalibrationStatus::kWeak: return "weak";
    case CalibrationStatus::kFailed: return "failed";
  }
  return "?";
}

CoverageGrid CoverageOf(const std::vector<Vec2d>& samples_px, int width, int height) {
  CoverageGrid grid{};
  for (const Vec2d& p : samples_px) {
    const int column = std::clamp(static_cast<int>((p.x + 0.5) * kCoverageColumns / width), 0, kCoverageColumns - 1);
    const int row = std::clamp(static_cast<int>((p.y + 0.5) * kCoverageRows / height), 0, kCoverageRows - 1);
    ++grid[row * kCoverageColumns + column];
  }
  return grid;
}

std::optional<std::string> DescribeWeakCoverage(const std::string& camera_name, size_t frames,
                                                const std::vector<Vec2d>& samples_px, int width, int height,
                                                int min_regions, int min_samples_per_region) {
  const CoverageGrid grid = CoverageOf(samples_px, width, height);
  int regions = 0;
  for (int count : grid) regions += count >= min_samples_per_region;
  if (regions >= min_regions) return std::nullopt;
  std::string where;
  std::vector<std::string> targets;
  if (samples_px.size() < 3) {
    where = "too few to cover any part of its image";
    targets = {"the whole"};
  } else {
    std::vector<double> u, v;
    for (const Vec2d& p : samples_px) {
      u.push_back((p.x + 0.5) / width);
      v.push_back((p.y + 0.5) / height);
    }
    std::sort(u.begin(), u.end());
    std::sort(v.begin(), v.end());
    const auto percentile = [](const std::vector<double>& x, double q) {
      return x[static_cast<size_t>(q * static_cast<double>(x.size() - 1))];
    };
    const double u5 = percentile(u, 0.05), u95 = percentile(u, 0.95), v5 = percentile(v, 0.05), v95 = percentile(v, 0.95);
    const char* horizontal = u95 <= 0.5 ? "left" : u5 >= 0.5 ? "right" : nullptr;
    const char* vertical = v95 <= 0.5 ? "top" : v5 >= 0.5 ? "bottom" : nullptr;
    if (horizontal && vertical) {
      where = StrCat("all in its ", vertical, "-", horizontal, " corner");
    } else if (horizontal) {
      where = StrCat("all in its ", horizontal, " half");
    } else if (vertical) {
      where = StrCat("all in its ", vertical, " half");
    } else {
      where = StrCat("in only ", regions, " of its 9 image regions");
    }
    if (u5 > 1.0 / 3.0) targets.push_back("the left side");
    if (u95 < 2.0 / 3.0) targets.push_back("the right side");
    if (v5 > 1.0 / 3.0) targets.push_back("the top");
    if (v95 < 2.0 / 3.0) targets.push_back("the bottom");
    if (targets.empty()) {
      for (int r = 0; r < kCoverageRows; ++r)
        for (int c = 0; c < kCoverageColumns; ++c)
          if (grid[r * kCoverageColumns + c] < min_samples_per_region) targets.push_back(StrCat("the ", RegionName(r, c)));
    }
  }
  std::string what;
  for (size_t i = 0; i < targets.size(); ++i) {
    if (i > 0) what += i + 1 == targets.size() ? " and " : ", ";
    what += targets[i];
  }
  return StrCat(camera_name, " saw the wand in ", frames, " frames, ", where, ": wave the wand through ", what,
                " of its view");
}

std::string CalibrationReport::ToJson() const {
  std::ostringstream j;
  j << "{\n  \"format\": \"irmocap.calibration_report/1\",\n";
  j << "  \"status\": " << JsonString(ToString(status)) << ",\n";
  j << "  \"reasons\": [";
  for (size_t i = 0; i < reasons.size(); ++i) j << (i ? ", " : "") << JsonString(reasons[i]);
  j << "],\n";
  j << "  \"frames\": {\"total\": " << frames_total << ", \"used\": " << frames_used
    << ", \"ambiguous\": " << frames_ambiguous << ", \"poor\": " << frames_poor << "},\n";
  j << "  \"wand\": {\"nominal_length_mm\": " << JsonNumber(wand_length_mm) << ", \"frames\": " << wand.frames
    << ", \"mean_mm\": " << JsonNumber(wand.mean_mm) << ", \"sd_mm\": " << JsonNumber(wand.sd_mm)
    << ", \"rms_error_mm\": " << JsonNumber(wand.rms_error_mm) << ", \"max_error_mm\": " << JsonNumber(wand.max_error_mm)
    << "},\n";
  j << "  \"adjustment\": {\"converged\": " << (adjustment.converged ? "true" : "false")
    << ", \"iterations\": " << adjustment.iterations << ", \"initial_rms_px\": " << JsonNumber(adjustment.initial_rms_px)
    << ", \"final_rms_px\": " << JsonNumber(adjustment.final_rms_px) << ", \"time_s\": " << JsonNumber(adjustment.time_s)
    << ", \"message\": " << JsonString(adjustment.message) << "},\n";
  j << "  \"time_s\": " << JsonNumber(time_s) << ",\n";
  j << "  \"cameras\": [";
  for (size_t i = 0; i < cameras.size(); ++i) {
    const CameraCalibrationQuality& c = cameras[i];
    j << (i ? ",\n" : "\n") << "    {\"name\": " << JsonString(c.name) << ", \"frames_seen\": " << c.frames_seen
      << ", \"observations\": " << c.observations << ", \"outliers\": " << c.outliers
      << ", \"rms_px\": " << JsonNumber(c.rms_px) << ", \"coverage_fraction\": " << JsonNumber(c.coverage_fraction)
      << ", \"coverage\": [";
    for (size_t k = 0; k < c.coverage.size(); ++k) j << (k ? ", " : "") << c.coverage[k];
    j << "],\n     \"pose\": " << PoseJson(c) << ",\n     \"intrinsics\": " << IntrinsicsJson(c) << "}";
  }
  j << "\n  ]\n}\n";
  return j.str();
}

std::vector<uint8_t> CalibrationReport::CoveragePng() const {
  constexpr int kPanelWidth = 320, kPanelHeight = 240, kMargin = 24, kLegendHeight = 22;
  const int panels = std::max<int>(1, static_cast<int>(cameras.size()));
  cv::Mat canvas(kMargin + kPanelHeight + kLegendHeight, panels * (kPanelWidth + 8), CV_8UC3, cv::Scalar(32, 32, 32));
  for (size_t i = 0; i < cameras.size(); ++i) {
    const CameraCalibrationQuality& c = cameras[i];
    const int x0 = static_cast<int>(i) * (kPanelWidth + 8);
    cv::Mat panel = canvas(cv::Rect(x0, kMargin, kPanelWidth, kPanelHeight));
    panel.setTo(cv::Scalar(0, 0, 0));
    // Scale from the camera image: infer its size from the samples' bounds if unknown.
    double width = 1.0, height = 1.0;
    for (const Vec2d& p : c.samples_px) {
      width = std::max(width, p.x + 1.0);
      height = std::max(height, p.y + 1.0);
    }
    if (image_sizes.size() == cameras.size()) {
      width = image_sizes[i].x;
      height = image_sizes[i].y;
    }
    for (int r = 0; r < kCoverageRows; ++r) {
      for (int col = 0; col < kCoverageColumns; ++col) {
        const int count = c.coverage[r * kCoverageColumns + col];
        const cv::Rect cell(col * kPanelWidth / 3, r * kPanelHeight / 3, kPanelWidth / 3, kPanelHeight / 3);
        // A covered region (the count coverage_fraction uses) is green, deepening with the count up
        // to 30 samples, and outlined; one with too few samples is red: the picture and the table's
        // "k/9 regions" say the same.
        const bool covered = count >= kCoveredRegionMinSamples;
        const double shade = std::min(1.0, count / 30.0);
        cv::rectangle(panel, cell, covered ? kCoveredFill * (0.55 + 0.45 * shade) : kTooFewFill, cv::FILLED);
        const cv::Rect outline(cell.x + 1, cell.y + 1, cell.width - 2, cell.height - 2);
        cv::rectangle(panel, covered ? outline : cell, covered ? kCoveredOutline : cv::Scalar(90, 90, 90),
                      covered ? 2 : 1);
        cv::putText(panel, std::to_string(count), cell.tl() + cv::Point(4, 16), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                    cv::Scalar(200, 200, 200), 1);
      }
    }
    for (const Vec2d& p : c.samples_px) {
      const cv::Point q(static_cast<int>((p.x + 0.5) / width * kPanelWidth),
                        static_cast<int>((p.y + 0.5) / height * kPanelHeight));
      cv::circle(panel, q, 1, cv::Scalar(80, 255, 80), cv::FILLED);
    }
    std::ostringstream title;
    title << c.name << "  " << c.frames_seen << " frames  " << std::fixed << std::setprecision(3) << c.rms_px << " px";
    cv::putText(canvas, title.str(), cv::Point(x0 + 4, 17), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(230, 230, 230), 1);
  }
  // The legend under the panels: what the colours and the numbers mean.
  const int legend_y = kMargin + kPanelHeight + 5;
  cv::rectangle(canvas, cv::Rect(4, legend_y, 12, 12), kCoveredFill, cv::FILLED);
  cv::putText(canvas, "covered (>= " + std::to_string(kCoveredRegionMinSamples) + " samples)", cv::Point(20, legend_y + 11),
              cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(220, 220, 220), 1);
  cv::rectangle(canvas, cv::Rect(180, legend_y, 12, 12), kTooFewFill, cv::FILLED);
  cv::putText(canvas, "too few; number: samples", cv::Point(196, legend_y + 11), cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(220, 220, 220), 1);
  std::vector<uint8_t> png;
  cv::imencode(".png", canvas, png);
  return png;
}

void CalibrationReport::Save(const std::filesystem::path& rig_path) const {
  std::filesystem::path json_path = rig_path, png_path = rig_path;
  json_path.replace_extension(".report.json");
  png_path.replace_extension(".coverage.png");
  WriteFileAtomically(json_path, ToJson());
  const std::vector<uint8_t> png = CoveragePng();
  WriteFileAtomically(png_path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace irmocap
