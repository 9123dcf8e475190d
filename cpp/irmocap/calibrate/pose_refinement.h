#pragma once
// Continuous calibration (issue 19, item 4): a camera that moved (a bump, a loose mount) gets its
// new pose from an ordinary take, no wand. The cameras that did not move hold the world and its
// scale: they reconstruct the take's markers, the moved camera's blobs are matched to those
// markers' projections, and a bundle adjustment with every other camera fixed moves only it (and
// the markers). Which camera moved comes from the drift monitor (camera_drift.h), which also says
// from which frame on the camera stood in its new place; or the caller names it.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "irmocap/calibrate/bundle_adjustment.h"
#include "irmocap/calibrate/session_blobs.h"
#include "irmocap/camera/rig.h"
#include "irmocap/detect/blob_detector.h"
#include "irmocap/reconstruct/camera_drift.h"
#include "irmocap/reconstruct/reconstructor.h"

namespace irmocap {

struct PoseRefinementOptions {
  // Cameras to re-estimate (names); empty: those the drift monitor names during the take, from
  // the frame it names the last of them on. Named here: every frame is used (the camera moved
  // before the take began).
  std::vector<std::string> cameras;
  BlobDetectorOptions detector;
  ReconstructorOptions reconstructor;  // of the fixed cameras' markers
  CameraDriftOptions drift;
  // A moved camera's blob is matched to a marker's projection within this radius (a bump of up
  // to ~1 degree), and only if no other blob is within twice the distance; after the first
  // adjustment the match is made again within `rematch_px`.
  double search_px = 12.0;
  double rematch_px = 2.0;
  size_t max_points = 20000;  // markers used at most (frames taken evenly)
  double huber_px = 1.0;
  void Check() const;  // throws std::invalid_argument
};

struct RefinedCamera {
  std::string name;
  Rigid3 before, after;  // cam_from_world
  double moved_mm = 0.0;     // centre
  double turned_deg = 0.0;
  size_t observations = 0;
  double rms_before_px = 0.0, rms_after_px = 0.0;  // its observations' reprojection error
};

struct PoseRefinementResult {
  Rig rig;                               // the input rig with the refined poses
  std::vector<RefinedCamera> cameras;    // the re-estimated ones
  bool named_by_drift = false;           // false: the caller named them
  uint64_t from_frame = 0;               // the first frame used
  double from_s = 0.0;
  uint64_t frames = 0, frames_used = 0;  // in the take, with markers used
  size_t points = 0;
  BundleAdjustmentSummary adjustment;
};

// Throws FileError (the session cannot be read, the rig does not match its cameras) or
// std::invalid_argument (fewer than 3 cameras, no camera moved, nothing to re-estimate from),
// each naming what is wrong and what to do.
PoseRefinementResult RefineCameraPoses(const std::filesystem::path& session, const Rig& rig,
                                       const PoseRefinementOptions& options = {},
                                       const ProgressCallback& progress = {});

}  // namespace irmocap
