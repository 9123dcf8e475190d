#include "irmocap/calibrate/intrinsics.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "irmocap/util/check.h"

namespace irmocap {

void IntrinsicsOptions::Check() const {
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  IRMOCAP_THROW_CHECK(positive(max_edge_width_px)) << "max_edge_width_px must be > 0, got " << max_edge_width_px;
  IRMOCAP_THROW_CHECK(std::isfinite(min_board_area_fraction) && min_board_area_fraction >= 0.0 &&
                      min_board_area_fraction < 1.0)
      << "min_board_area_fraction must be in [0, 1), got " << min_board_area_fraction;
  IRMOCAP_THROW_CHECK(std::isfinite(duplicate_corner_px) && duplicate_corner_px >= 0.0)
      << "duplicate_corner_px must be >= 0 (0 = keep every view), got " << duplicate_corner_px;
  IRMOCAP_THROW_CHECK(std::isfinite(outlier_factor) && outlier_factor > 1.0)
      << "outlier_factor must be > 1 (a multiple of the median view error), got " << outlier_factor;
  IRMOCAP_THROW_CHECK(std::isfinite(outlier_min_rms_px) && outlier_min_rms_px >= 0.0)
      << "outlier_min_rms_px must be >= 0, got " << outlier_min_rms_px;
  IRMOCAP_THROW_CHECK(refinement_passes >= 0 && refinement_passes <= 10)
      << "refinement_passes must be in [0, 10] (0 = off), got " << refinement_passes;
  IRMOCAP_THROW_CHECK(min_views >= 3) << "min_views must be >= 3 (fewer views cannot fix 9 intrinsic parameters), got "
                                      << min_views;
  IRMOCAP_THROW_CHECK(std::isfinite(min_tilt_deg) && min_tilt_deg >= 0.0 && min_tilt_deg < 90.0)
      << "min_tilt_deg must be in [0, 90), got " << min_tilt_deg;
  IRMOCAP_THROW_CHECK(std::isfinite(min_coverage) && min_coverage >= 0.0 && min_coverage <= 1.0)
      << "min_coverage must be in [0, 1], got " << min_coverage;
}

const char* ToString(ViewStatus status) {
  switch (status) {
    case ViewStatus::kUsed: return "used";
    case ViewStatus::kNotFound: return "not_found";
    case ViewStatus::kBlurred: return "blurred";
    case ViewStatus::kTooSmall: return "too_small";
    case ViewStatus::kDuplicate: return "duplicate";
    case ViewStatus::kOutlier: return "outlier";
    case ViewStatus::kWrongSize: return "wrong_size";
  }
  return "unknown";
}

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

cv::Mat MatOf(const ImageView& image) {
  // OpenCV only reads it; the const_cast is the price of cv::Mat having no const view.
  return cv::Mat(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data), static_cast<size_t>(image.stride));
}

// Smallest distance between neighbouring corners, pixels: sets the sub-pixel search window.
double MinCornerSpacingPx(const std::vector<cv::Point2f>& corners, const CalibrationBoard& board) {
  double spacing = 1e9;
  for (int r = 0; r < board.inner_corners_y; ++r)
    for (int c = 0; c < board.inner_corners_x; ++c) {
      const cv::Point2f p = corners[static_cast<size_t>(r * board.inner_corners_x + c)];
      if (c + 1 < board.inner_corners_x)
        spacing = std::min(spacing, cv::norm(p - corners[static_cast<size_t>(r * board.inner_corners_x + c + 1)]));
      if (r + 1 < board.inner_corners_y)
        spacing = std::min(spacing, cv::norm(p - corners[static_cast<size_t>((r + 1) * board.inner_corners_x + c)]));
    }
  return spacing;
}

bool DetectCorners(const cv::Mat& image, const CalibrationBoard& board, BoardDetector detector,
                   std::vector<cv::Point2f>* corners) {
  const cv::Size pattern(board.inner_corners_x, board.inner_corners_y);
  corners->clear();
  if (detector == BoardDetector::kSectorBased) {
    return cv::findChessboardCornersSB(image, pattern, *corners,
                                       cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY | cv::CALIB_CB_NORMALIZE_IMAGE) &&
           corners->size() == static_cast<size_t>(board.NumCorners());
  }
  if (!cv::findChessboardCorners(image, pattern, *corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE) ||
      corners->size() != static_cast<size_t>(board.NumCorners())) {
    return false;
  }
  // The window must stay inside the corner's four squares: under half the corner spacing.
  const int half = std::clamp(static_cast<int>(0.4 * MinCornerSpacingPx(*corners, board)), 2, 11);
  cv::cornerSubPix(image, *corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-4));
  return true;
}

// Area of the quadrilateral through the four outer corners, pixels^2.
double BoardAreaPx(const std::vector<Vec2d>& corners, const CalibrationBoard& board) {
  const int nx = board.inner_corners_x, n = board.NumCorners();
  const Vec2d quad[4] = {corners[0], corners[static_cast<size_t>(nx - 1)], corners[static_cast<size_t>(n - 1)],
                         corners[static_cast<size_t>(n - nx)]};
  double twice = 0.0;
  for (int i = 0; i < 4; ++i) twice += quad[i].x * quad[(i + 1) % 4].y - quad[(i + 1) % 4].x * quad[i].y;
  return 0.5 * std::abs(twice);
}

// Largest corner distance between two views, also comparing with b read backwards (the detector
// may number a board from either end).
double MaxCornerDistancePx(const std::vector<Vec2d>& a, const std::vector<Vec2d>& b) {
  double forward = 0.0, backward = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    forward = std::max(forward, glm::length(a[i] - b[i]));
    backward = std::max(backward, glm::length(a[i] - b[b.size() - 1 - i]));
  }
  return std::min(forward, backward);
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

std::string Fixed(double value, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << value;
  return s.str();
}

struct Calibration {
  bool ok = false;
  std::string error;
  CameraModel model;
  std::vector<Rigid3> cam_from_board;  // per calibrated view
};

Calibration RunCalibrateCamera(const std::vector<const IntrinsicsView*>& views, const CalibrationBoard& board,
                               int width, int height, const IntrinsicsOptions& options) {
  std::vector<cv::Point3f> object;
  for (const Vec3d& p : board.CornersInBoard())
    object.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z));
  std::vector<std::vector<cv::Point3f>> object_points(views.size(), object);
  std::vector<std::vector<cv::Point2f>> image_points;
  for (const IntrinsicsView* view : views) {
    auto& points = image_points.emplace_back();
    for (const Vec2d& p : view->corners_px) points.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
  }
  int flags = 0;
  if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
  if (options.fix_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  cv::Mat camera_matrix, dist_coeffs;
  std::vector<cv::Mat> rvecs, tvecs;
  Calibration out;
  try {
    cv::calibrateCamera(object_points, image_points, cv::Size(width, height), camera_matrix, dist_coeffs, rvecs, tvecs,
                        flags, cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12));
  } catch (const cv::Exception& e) {
    out.error = StrCat("the calibration failed (OpenCV: ", e.err,
                       "): take more views with the board at different positions and tilts");
    return out;
  }
  camera_matrix.convertTo(camera_matrix, CV_64F);
  dist_coeffs.convertTo(dist_coeffs, CV_64F);
  CameraModel& model = out.model;
  model.width = width;
  model.height = height;
  model.fx = camera_matrix.at<double>(0, 0);
  model.fy = camera_matrix.at<double>(1, 1);
  model.cx = camera_matrix.at<double>(0, 2);
  model.cy = camera_matrix.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) model.distortion[static_cast<size_t>(i)] = dist_coeffs.at<double>(i);
  bool finite = std::isfinite(model.fx) && std::isfinite(model.fy) && model.fx > 0.0 && model.fy > 0.0 &&
                std::isfinite(model.cx) && std::isfinite(model.cy);
  for (double d : model.distortion) finite = finite && std::isfinite(d);
  if (!finite) {
    out.error = "the calibration diverged (non-finite or negative focal length): take more views with the board at "
                "different positions and tilts";
    return out;
  }
  for (size_t v = 0; v < views.size(); ++v) {
    cv::Mat rotation;
    cv::Rodrigues(rvecs[v], rotation);
    rotation.convertTo(rotation, CV_64F);
    Rigid3 pose;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) pose.rotation[c][r] = rotation.at<double>(r, c);
      pose.translation[r] = tvecs[v].at<double>(r);
    }
    out.cam_from_board.push_back(pose);
  }
  out.ok = true;
  return out;
}

// Reprojection RMS of one view's corners through `model` at `cam_from_board`, pixels.
double ViewRmsPx(const CameraModel& model, const Rigid3& cam_from_board, const std::vector<Vec3d>& corners_in_board,
                 const std::vector<Vec2d>& corners_px, double* sum_squared) {
  double sum = 0.0;
  for (size_t i = 0; i < corners_px.size(); ++i) {
    const Vec2d d = model.Project(cam_from_board * corners_in_board[i]) - corners_px[i];
    sum += glm::dot(d, d);
  }
  *sum_squared += sum;
  return std::sqrt(sum / static_cast<double>(corners_px.size()));
}

// Corner refinement in a rectified view (after Datta, Kim and Kanade 2009): warp the image onto
// the board plane with the current model and pose, so that the squares are straight, square and
// free of lens distortion; find the corners there with cv::cornerSubPix, where its assumption of
// straight edges through the corner holds; and map them back through the same warp. The warp
// used to build the view is the one used to map back, so errors of the current model do not bias
// the result; they only make the rectified squares slightly imperfect.
void RefineCornersInRectifiedView(const cv::Mat& image, const CameraModel& model, const Rigid3& cam_from_board,
                                  const CalibrationBoard& board, std::vector<Vec2d>* corners_px) {
  constexpr int kPxPerSquare = 40;
  const double px_per_mm = kPxPerSquare / board.square_mm;
  const double offset = 0.5 * kPxPerSquare - 0.5;  // rectified pixel of the board origin
  const int width = board.inner_corners_x * kPxPerSquare, height = board.inner_corners_y * kPxPerSquare;
  const auto board_from_rectified = [&](double u, double v) {
    return Vec3d((u - offset) / px_per_mm, (v - offset) / px_per_mm, 0.0);
  };
  cv::Mat map_x(height, width, CV_32FC1), map_y(height, width, CV_32FC1);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const Vec2d p = model.Project(cam_from_board * board_from_rectified(u, v));
      map_x.at<float>(v, u) = static_cast<float>(p.x);
      map_y.at<float>(v, u) = static_cast<float>(p.y);
    }
  cv::Mat rectified;
  cv::remap(image, rectified, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_REPLICATE);
  const std::vector<Vec3d> corners_in_board = board.CornersInBoard();
  std::vector<cv::Point2f> found;
  for (const Vec3d& q : corners_in_board) {
    found.emplace_back(static_cast<float>(q.x * px_per_mm + offset), static_cast<float>(q.y * px_per_mm + offset));
  }
  const std::vector<cv::Point2f> start = found;
  cv::cornerSubPix(rectified, found, cv::Size(12, 12), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-4));
  std::vector<Vec2d> refined;
  for (size_t i = 0; i < found.size(); ++i) {
    // A corner that moved by a tenth of a square was not where the model put it: keep them all.
    if (!(cv::norm(found[i] - start[i]) < 0.1 * kPxPerSquare)) return;
    refined.push_back(model.Project(cam_from_board * board_from_rectified(found[i].x, found[i].y)));
  }
  *corners_px = std::move(refined);
}

}  // namespace

IntrinsicsResult CalibrateIntrinsics(const std::vector<ImageView>& images, const CalibrationBoard& board,
                                     const IntrinsicsOptions& options) {
  board.Check();
  options.Check();
  for (size_t i = 0; i < images.size(); ++i) {
    const ImageView& image = images[i];
    IRMOCAP_THROW_CHECK(!image.empty() && image.width > 0 && image.height > 0 && image.stride >= image.width)
        << "image " << i << " is empty or has a bad size (" << image.width << "x" << image.height << ", stride "
        << image.stride << ")";
  }
  IntrinsicsResult result;
  result.views.resize(images.size());
  const int width = images.empty() ? 0 : images[0].width, height = images.empty() ? 0 : images[0].height;
  const cv::Size pattern(board.inner_corners_x, board.inner_corners_y);

  // 1. Detect and judge each view on its own.
  std::vector<size_t> candidates;
  for (size_t i = 0; i < images.size(); ++i) {
    IntrinsicsView& view = result.views[i];
    const ImageView& image = images[i];
    if (image.width != width || image.height != height) {
      view.status = ViewStatus::kWrongSize;
      view.reason = StrCat("image ", i, " is ", image.width, "x", image.height, " but image 0 is ", width, "x", height,
                           ": calibrate one camera at one resolution");
      continue;
    }
    const cv::Mat mat = MatOf(image);
    std::vector<cv::Point2f> corners;
    if (!DetectCorners(mat, board, options.detector, &corners)) {
      view.status = ViewStatus::kNotFound;
      view.reason = StrCat("image ", i, ": the board (", board.inner_corners_x, " x ", board.inner_corners_y,
                           " inner corners) was not found: show the whole board with its white border, check the "
                           "corner counts, and avoid glare and motion blur");
      continue;
    }
    view.found = true;
    for (const cv::Point2f& p : corners) view.corners_px.emplace_back(p.x, p.y);
    view.area_fraction = BoardAreaPx(view.corners_px, board) / (static_cast<double>(width) * height);
    if (view.area_fraction < options.min_board_area_fraction) {
      view.status = ViewStatus::kTooSmall;
      view.reason = StrCat("image ", i, ": the board covers only ", Fixed(100.0 * view.area_fraction, 2),
                           " % of the image (< ", Fixed(100.0 * options.min_board_area_fraction, 2),
                           " %): bring it closer or use a larger board");
      continue;
    }
    // OpenCV answers 9999 when the squares are too small to measure an edge profile: then the
    // sharpness is unknown (NaN) and the reprojection error has to judge the view.
    const double edge_width_px = cv::estimateChessboardSharpness(mat, pattern, corners)[0];
    view.edge_width_px = std::isfinite(edge_width_px) && edge_width_px < 1000.0 ? edge_width_px : std::nan("");
    if (view.edge_width_px > options.max_edge_width_px) {
      view.status = ViewStatus::kBlurred;
      view.reason = StrCat("image ", i, ": the board is blurred (edge width ", Fixed(view.edge_width_px, 2), " px > ",
                           Fixed(options.max_edge_width_px, 2),
                           " px): hold the board still, focus the lens, or shorten the exposure");
      continue;
    }
    bool duplicate = false;
    for (size_t used : candidates) {
      const double distance = MaxCornerDistancePx(view.corners_px, result.views[used].corners_px);
      if (distance < options.duplicate_corner_px) {
        view.status = ViewStatus::kDuplicate;
        view.reason = StrCat("image ", i, ": nearly the same view as image ", used, " (all corners within ",
                             Fixed(distance, 2), " px): move or tilt the board between images");
        duplicate = true;
        break;
      }
    }
    if (duplicate) continue;
    view.status = ViewStatus::kUsed;
    candidates.push_back(i);
  }

  const auto too_few = [&](size_t usable) {
    result.errors.push_back(StrCat("only ", usable, " usable view", usable == 1 ? "" : "s", " of ", images.size(),
                                   " (need at least ", options.min_views,
                                   "): take more images with the whole board sharp and in view, at different "
                                   "positions and tilts"));
  };
  if (candidates.size() < static_cast<size_t>(options.min_views)) {
    too_few(candidates.size());
    return result;
  }

  // 2. Calibrate; drop views far worse than the median and calibrate again.
  const std::vector<Vec3d> corners_in_board = board.CornersInBoard();
  Calibration calibration;
  std::vector<double> rms;
  const auto calibrate = [&]() {
    std::vector<const IntrinsicsView*> views;
    for (size_t i : candidates) views.push_back(&result.views[i]);
    calibration = RunCalibrateCamera(views, board, width, height, options);
    if (!calibration.ok) {
      result.errors.push_back(calibration.error);
      return false;
    }
    double sum_squared = 0.0;
    rms.clear();
    for (size_t k = 0; k < candidates.size(); ++k) {
      IntrinsicsView& view = result.views[candidates[k]];
      view.cam_from_board = calibration.cam_from_board[k];
      const Vec3d normal = view.cam_from_board.rotation * Vec3d(0.0, 0.0, 1.0);
      view.tilt_deg = std::acos(std::min(1.0, std::abs(normal.z))) * kRadToDeg;
      view.rms_px = ViewRmsPx(calibration.model, view.cam_from_board, corners_in_board, view.corners_px, &sum_squared);
      rms.push_back(view.rms_px);
    }
    result.rms_px = std::sqrt(sum_squared / static_cast<double>(candidates.size() * corners_in_board.size()));
    return true;
  };
  for (int round = 0;; ++round) {
    if (!calibrate()) return result;
    if (round == 3) break;  // outliers of outliers: stop, the median is robust enough by now
    const double median = Median(rms);
    const double limit = std::max(options.outlier_factor * median, options.outlier_min_rms_px);
    std::vector<size_t> kept;
    for (size_t k = 0; k < candidates.size(); ++k) {
      IntrinsicsView& view = result.views[candidates[k]];
      if (view.rms_px <= limit) {
        kept.push_back(candidates[k]);
        continue;
      }
      view.status = ViewStatus::kOutlier;
      view.reason = StrCat("image ", candidates[k], ": reprojection error ", Fixed(view.rms_px, 3), " px is more than ",
                           Fixed(options.outlier_factor, 1), " x the median ", Fixed(median, 3),
                           " px: the board may be bent, moving or misdetected; retake the image");
    }
    if (kept.size() == candidates.size()) break;
    candidates = std::move(kept);
    if (candidates.size() < static_cast<size_t>(options.min_views)) {
      too_few(candidates.size());
      return result;
    }
  }
  // Then find the corners again in fronto-parallel, distortion-free views of each board made with
  // this calibration, and calibrate again.
  for (int pass = 0; pass < options.refinement_passes; ++pass) {
    for (size_t i : candidates) {
      IntrinsicsView& view = result.views[i];
      RefineCornersInRectifiedView(MatOf(images[i]), calibration.model, view.cam_from_board, board, &view.corners_px);
    }
    if (!calibrate()) return result;
  }

  // 3. Judge the set: perspective (tilt) fixes the focal length; corners near the image edges fix
  // the distortion there.
  double max_tilt_deg = 0.0;
  bool covered[4][4] = {};
  for (size_t i : candidates) {
    const IntrinsicsView& view = result.views[i];
    max_tilt_deg = std::max(max_tilt_deg, view.tilt_deg);
    for (const Vec2d& p : view.corners_px) {
      const int cx = std::clamp(static_cast<int>(4.0 * (p.x + 0.5) / width), 0, 3);
      const int cy = std::clamp(static_cast<int>(4.0 * (p.y + 0.5) / height), 0, 3);
      covered[cy][cx] = true;
    }
  }
  result.camera_model = calibration.model;
  result.num_used_views = static_cast<int>(candidates.size());
  if (max_tilt_deg < options.min_tilt_deg) {
    result.errors.push_back(StrCat(
        "the board is nearly fronto-parallel in every view (largest tilt ", Fixed(max_tilt_deg, 1), " deg < ",
        Fixed(options.min_tilt_deg, 1),
        " deg): the focal length cannot be told apart from the distance; tilt the board by 20 to 45 degrees towards "
        "the camera in several images, left, right, up and down"));
    return result;
  }
  int cells = 0;
  for (const auto& row : covered)
    for (bool c : row) cells += c ? 1 : 0;
  if (cells < options.min_coverage * 16.0) {
    result.warnings.push_back(StrCat("the board's corners reach only ", cells,
                                     " of 16 image regions (4 x 4): distortion elsewhere is extrapolated; show the "
                                     "board near the image edges and corners too"));
  }
  result.ok = true;
  return result;
}

std::string IntrinsicsResult::Summary() const {
  std::ostringstream s;
  if (ok) {
    const CameraModel& c = camera_model;
    s << "intrinsics from " << num_used_views << " of " << views.size() << " views, RMS " << Fixed(rms_px, 3)
      << " px: " << c.width << "x" << c.height << " fx " << Fixed(c.fx, 2) << " fy " << Fixed(c.fy, 2) << " cx "
      << Fixed(c.cx, 2) << " cy " << Fixed(c.cy, 2) << " k1 k2 p1 p2 k3";
    for (double d : c.distortion) s << " " << d;
    s << "\n";
  } else {
    s << "intrinsic calibration failed\n";
  }
  for (const std::string& e : errors) s << "error: " << e << "\n";
  for (const std::string& w : warnings) s << "warning: " << w << "\n";
  for (const IntrinsicsView& v : views)
    if (v.status != ViewStatus::kUsed) s << "rejected: " << v.reason << "\n";
  return s.str();
}

}  // namespace irmocap
