#pragma once
// A simulator of board images: what a camera with lens distortion sees of a chessboard held at a
// known pose. The ground truth for testing the intrinsic calibration.
//
// A pixel on an edge is the mean of samples_per_axis^2 sub-samples (an n-rooks pattern; pixels
// whose four corners fall on one colour take that colour without sampling); each sub-sample's
// pixel position is undistorted to a viewing ray (CameraModel::NormalizedFromPixel, exact at the
// pixel corners and interpolated inside a pixel), intersected with the board plane and coloured
// black, white (a square or the white margin) or background. Then optional
// Gaussian blur (the lens), additive Gaussian noise (the sensor) and rounding to 8 bits.
// Deterministic: the same inputs and seed give the same bytes.
#include <cstdint>

#include "irmocap/calibrate/calibration_board.h"
#include "irmocap/camera/camera_model.h"
#include "irmocap/geometry/rigid3.h"
#include "irmocap/source/frame.h"

namespace irmocap {

struct BoardRenderOptions {
  int samples_per_axis = 8;      // anti-aliasing: sub-samples per pixel along each axis
  double margin_mm = 25.0;       // white border around the squares (detectors need about one square)
  double black_level = 30.0;     // grey value of black squares
  double white_level = 220.0;    // grey value of white squares and margin
  double background_level = 90.0;  // everything off the board
  double blur_sigma_px = 1.0;    // Gaussian blur of a real lens; 0 = none (razor edges bias corner finders)
  double noise_sigma = 2.0;      // additive Gaussian noise, grey levels; 0 = none
  uint64_t seed = 1;             // noise seed

  // Throws std::invalid_argument naming the bad option.
  void Check() const;
};

// The board seen by `camera` with the board at `cam_from_board` (mm). An image of camera.width x
// camera.height; the board's back (camera behind the board plane) renders as background.
FrameBuffer RenderBoardImage(const CameraModel& camera, const Rigid3& cam_from_board, const CalibrationBoard& board,
                             const BoardRenderOptions& options = {});

}  // namespace irmocap
