#pragma once
// Intrinsic calibration of one camera from images of a chessboard (SYSTEM.md §3: "lens distortion
// and sensor intrinsics: semi-automatic, once per camera"): focal lengths, principal point and
// Brown-Conrady distortion [k1 k2 p1 p2 k3], exactly the model of CameraModel.
//
// Per image: find the board's inner corners (OpenCV), measure how sharp its edges are, and reject
// the image if the board is missing, blurred, too small, or a near copy of an image already used.
// Then cv::calibrateCamera on the usable views; views whose reprojection RMS is far above the
// median are dropped as outliers and the calibration runs again. Finally the corners are found
// again in rectified views of each board and the calibration runs once more (refinement_passes).
// A set of views that cannot fix the focal length (all boards nearly fronto-parallel) or that is
// too small gives ok = false with the reasons in words. Bad parameters throw std::invalid_argument.
#include <cstddef>
#include <string>
#include <vector>

#include "irmocap/calibrate/calibration_board.h"
#include "irmocap/camera/camera_model.h"
#include "irmocap/geometry/rigid3.h"
#include "irmocap/source/frame.h"

namespace irmocap {

// Measured on the 20 rendered VGA views of tests/cpp/calibrate (blur 1 px, noise 2 grey levels,
// k1 = -0.25) without the refinement pass: classic, focal length 0.015 % off and undistorted
// corners within 0.044 px, 0.1 s for all views; sector-based, 0.19 % and 0.15 px, 3.5 s. After
// one refinement pass (which finds the corners with cv::cornerSubPix) both reach about 0.04 px.
enum class BoardDetector {
  kClassic,      // cv::findChessboardCorners + cv::cornerSubPix (the default)
  kSectorBased,  // cv::findChessboardCornersSB: sub-pixel corners from a localized Radon transform
};

struct IntrinsicsOptions {
  BoardDetector detector = BoardDetector::kClassic;
  // Distortion terms to hold at zero: k3 (often unneeded for moderate lenses, and it extrapolates
  // badly towards the image corners) and the tangential p1, p2.
  bool fix_k3 = false;
  bool fix_tangential = false;
  // After the first calibration, find the corners again in rectified (fronto-parallel,
  // distortion-free) views of each board and calibrate again, this many times; 0 = off.
  // Measured on six rendered 20-view sets (tests/cpp/calibrate): the worst undistortion error over
  // the board corners was 0.017-0.108 px without and 0.024-0.056 px with one pass; more passes
  // change little.
  int refinement_passes = 1;

  // Rejection of single views.
  // Blurred: mean black-to-white edge width (10 % to 90 %, cv::estimateChessboardSharpness) above
  // this. A sharp lens gives about 3 px (Gaussian blur sigma 1 px: 3.2 px; sigma 1.5 px: 4.4 px).
  double max_edge_width_px = 5.0;
  double min_board_area_fraction = 0.01;  // too small: the corners' bounding quad covers less of the image
  double duplicate_corner_px = 3.0;  // a view whose corners all lie within this of a used view's is a copy
  // Rejection of outlier views after the first calibration: per-view RMS above
  // outlier_factor x median and above outlier_min_rms_px.
  double outlier_factor = 3.0;
  double outlier_min_rms_px = 0.3;

  // The set as a whole.
  int min_views = 5;          // fewer usable views: ok = false
  double min_tilt_deg = 10.0;  // largest board tilt below this: focal length unobservable, ok = false
  double min_coverage = 0.5;   // corners cover less of a 4 x 4 grid of image cells: a warning

  // Throws std::invalid_argument naming the bad option.
  void Check() const;
};

enum class ViewStatus {
  kUsed,       // the view is part of the calibration
  kNotFound,   // the board was not found
  kBlurred,    // board found, edges too soft
  kTooSmall,   // board found, covers too little of the image
  kDuplicate,  // nearly the same view as one already used
  kOutlier,    // reprojection error far above the other views'
  kWrongSize,  // the image size differs from the first image's
};
const char* ToString(ViewStatus status);

struct IntrinsicsView {
  ViewStatus status = ViewStatus::kNotFound;
  std::string reason;        // why the view is not used, and what to do; empty when used
  bool found = false;        // the board was detected
  std::vector<Vec2d> corners_px;  // detected corners, CalibrationBoard order (empty if not found)
  double edge_width_px = 0.0;     // sharpness: mean edge width (0 if not measured, NaN if not measurable)
  double area_fraction = 0.0;     // image fraction covered by the board's corners
  // From the last calibration that included the view (kUsed: the final one; kOutlier: the one
  // that found it an outlier):
  double rms_px = 0.0;       // reprojection RMS of this view's corners
  Rigid3 cam_from_board;     // board pose (mm)
  double tilt_deg = 0.0;     // angle between the board normal and the optical axis
};

struct IntrinsicsResult {
  bool ok = false;
  CameraModel camera_model;  // the calibration (meaningful when ok)
  double rms_px = 0.0;       // reprojection RMS over all corners of all used views
  int num_used_views = 0;
  std::vector<IntrinsicsView> views;  // one per input image, same order
  std::vector<std::string> errors;    // why ok is false, with what to do
  std::vector<std::string> warnings;  // ok, but worth improving

  // A few lines for people: the model, the errors, the warnings and one line per rejected view.
  std::string Summary() const;
};

// Calibrates from 8-bit grey images of `board`, all the same size. See the file comment.
IntrinsicsResult CalibrateIntrinsics(const std::vector<ImageView>& images, const CalibrationBoard& board,
                                     const IntrinsicsOptions& options = {});

}  // namespace irmocap
