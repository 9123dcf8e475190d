#pragma once
// Extrinsic calibration from a waved wand or single marker (SYSTEM.md §3):
// initialization (extrinsics_initialization.h) -> which blob is which wand end
// (wand_association.h) -> robust bundle adjustment (bundle_adjustment.h): a first pass under a
// Huber loss, outliers rejected, a second pass -> quality report (calibration_report.h).
// With intrinsics refined the adjustment is staged: poses with the given intrinsics first, then
// the intrinsics too, the ends paired again with them, then the robust pass.
// The rig comes out in the frame of the reference camera; put it into the room frame with
// reference_frame.h. Deterministic: the same recording gives the same rig, bit for bit.
#include <array>
#include <vector>

#include "irmocap/calibrate/bundle_adjustment.h"
#include "irmocap/calibrate/calibration_report.h"
#include "irmocap/calibrate/extrinsics_initialization.h"
#include "irmocap/calibrate/wand_association.h"
#include "irmocap/calibrate/wand_recording.h"
#include "irmocap/camera/rig.h"

namespace irmocap {

// Which cameras' intrinsics the wand adjustment estimates (focal length, principal point, k1, k2):
// none (kFixed: as adjustment.refine_intrinsics* say, by default none), every camera's (kRefine),
// or those whose intrinsics did not come from a board (kAuto: WandRecording::intrinsics_sources
// other than kBoard; every camera's when the sources are not recorded).
enum class IntrinsicsMode { kFixed, kRefine, kAuto };
const char* ToString(IntrinsicsMode mode);

struct WandCalibrationOptions {
  IntrinsicsMode intrinsics = IntrinsicsMode::kFixed;
  ExtrinsicsInitializationOptions initialization;
  WandAssociationOptions association;
  BundleAdjustmentOptions adjustment;  // fixed_camera is set to the initialization's reference
  // After the first pass an observation is an outlier beyond max(this, 5 robust sigmas).
  double outlier_threshold_px = 1.5;
  size_t min_frames_per_camera = 30;  // fewer: the calibration fails, naming the camera
  int min_coverage_regions = 6;       // of the 9 image regions; fewer: a warning
  double max_rms_px = 1.0;            // a camera fitting worse is reported as weak
  double max_wand_error_mm = 2.0;     // a wand length RMS error above this is reported as weak
  // A refined camera whose lens model is less certain than this at its image corners
  // (IntrinsicsUncertainty::corner_sd_px) is reported as weak, with where to wave.
  double max_corner_sd_px = 0.3;
  // A camera whose pose the wave determines worse than this (the expected error of its centre or
  // its rotation relative to the rig as a whole, PoseUncertainty) is reported as weak, with how
  // much longer to wave. The errors that add up along a chain of narrow overlaps (a ring) are in it.
  double max_centre_error_mm = 0.5;
  double max_rotation_error_deg = 0.025;
  void Check() const;  // throws std::invalid_argument
};

struct WandCalibrationResult {
  bool ok = false;  // false: `rig` is not usable; report.reasons say why
  Rig rig;          // in the frame of camera report.reference (at the origin)
  size_t reference = 0;
  CalibrationReport report;
  // The wand ends (or the marker) of every used frame, from the adjustment (rig frame).
  std::vector<size_t> frames;
  std::vector<std::array<Vec3d, 2>> ends;
};

// The per-camera flags `options` give for `recording` (BundleAdjustmentOptions::refine_intrinsics_of_camera).
std::vector<bool> CamerasToRefine(const WandRecording& recording, const WandCalibrationOptions& options);

WandCalibrationResult CalibrateWand(const WandRecording& recording, const WandCalibrationOptions& options = {});

// Measures the wand's length in every frame with a given rig: triangulates both ends with
// all cameras that saw them. Used by the report and by the accuracy check.
struct WandMeasurement {
  std::vector<size_t> frames;
  std::vector<std::array<Vec3d, 2>> ends;
  std::vector<double> length_mm;
  std::vector<double> rms_px;  // reprojection RMS of the two ends
  // Per camera: observations used and the sum of their squared reprojection errors (pixels).
  std::vector<size_t> camera_observations;
  std::vector<double> camera_sum_sq_px;
};
WandMeasurement MeasureWand(const Rig& rig, const WandRecording& recording, const WandAssociationOptions& options = {});

WandLengthStats LengthStats(const std::vector<double>& length_mm, double nominal_mm);

}  // namespace irmocap
