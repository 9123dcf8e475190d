#pragma once
// What a calibration tells its user: per camera how much it saw, where in its image and how
// well it fits; the wand's measured length; and, when the result is weak or failed, the reason
// in words with what to do. Written next to the rig as JSON and a coverage image (PNG).
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "irmocap/calibrate/bundle_adjustment.h"
#include "irmocap/calibrate/wand_recording.h"

namespace irmocap {

// The image is split into thirds each way: 3 x 3 regions, row-major from the top left.
constexpr int kCoverageColumns = 3;
constexpr int kCoverageRows = 3;
using CoverageGrid = std::array<int, kCoverageColumns * kCoverageRows>;
// A region counts as covered from this many used observations on: coverage_fraction, the
// coverage image's outlined cells and the studio wizard's live count all use it.
constexpr int kCoveredRegionMinSamples = 3;

struct CameraCalibrationQuality {
  std::string name;
  size_t frames_seen = 0;    // frames where it saw the wand (exactly its markers)
  size_t observations = 0;   // marker observations used in the final adjustment
  size_t outliers = 0;       // observations rejected as outliers
  double rms_px = 0.0;       // reprojection RMS of the used observations
  CoverageGrid coverage{};   // used observations per image region
  std::vector<Vec2d> samples_px;  // the used observations (for the coverage image)
  // Fraction of the 9 regions holding at least kCoveredRegionMinSamples observations.
  double coverage_fraction = 0.0;
  // Intrinsics: estimated by this calibration (focal length, principal point, k1, k2; fy/fx held
  // unless uncertainty.aspect_refined) or held as given, before and after, and how well the
  // data determined them.
  bool intrinsics_refined = false;
  IntrinsicsSource intrinsics_source = IntrinsicsSource::kUnknown;  // of the calibrated rig's entry
  CameraModel intrinsics_before, intrinsics_after;
  IntrinsicsUncertainty uncertainty;
  bool intrinsics_determined = true;  // false: refined, but corner_sd_px above the limit
  // How well the wave determined its pose, jointly with every other camera's (the expected error
  // of its centre and rotation relative to the rig as a whole, EstimatePoseUncertainty).
  PoseUncertainty pose_uncertainty;
  bool pose_determined = true;  // false: pose_uncertainty above the limits
};

struct WandLengthStats {
  size_t frames = 0;
  double mean_mm = 0.0, sd_mm = 0.0, rms_error_mm = 0.0, max_error_mm = 0.0;
};

enum class CalibrationStatus { kGood, kWeak, kFailed };
const char* ToString(CalibrationStatus status);

struct CalibrationReport {
  CalibrationStatus status = CalibrationStatus::kFailed;
  std::vector<std::string> reasons;  // failures and warnings, in words, each with what to do
  std::vector<CameraCalibrationQuality> cameras;
  double wand_length_mm = 0.0;  // nominal (0: single marker)
  WandLengthStats wand;         // measured by triangulating every used frame with the final rig
  size_t frames_total = 0, frames_used = 0, frames_ambiguous = 0, frames_poor = 0;
  BundleAdjustmentSummary adjustment;
  double time_s = 0.0;
  std::vector<Vec2d> image_sizes;  // per camera (width, height), for the coverage image

  std::string ToJson() const;
  // rig.toml -> rig.report.json and rig.coverage.png beside it (atomic writes).
  void Save(const std::filesystem::path& rig_path) const;
  // The coverage image: one panel per camera, its used samples as dots over the 3 x 3 regions.
  std::vector<uint8_t> CoveragePng() const;
};

// Region counts from pixel samples.
CoverageGrid CoverageOf(const std::vector<Vec2d>& samples_px, int width, int height);

// A sentence for a camera whose samples miss part of its view, e.g.
// "cam2 saw the wand in 14 frames, all in its top-left corner: wave the wand through the right
// side and the bottom of its view"; nothing when at least `min_regions` of the 9 regions have
// `min_samples_per_region` samples. Where the samples lie is judged from their 5th and 95th
// percentiles across and down the image.
std::optional<std::string> DescribeWeakCoverage(const std::string& camera_name, size_t frames,
                                                const std::vector<Vec2d>& samples_px, int width, int height,
                                                int min_regions = 6,
                                                int min_samples_per_region = kCoveredRegionMinSamples);

}  // namespace irmocap
