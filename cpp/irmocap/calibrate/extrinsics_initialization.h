#pragma once
// Initial camera poses for the bundle adjustment, without luck: no random restarts, the same
// input gives the same poses.
//  1. The pair of cameras that saw the wand together most often: essential matrix (OpenCV,
//     RANSAC with its fixed seed) from the wand centres (the mean of the two blobs, close enough
//     to the projected centre for a start), which of the two blobs is which end from that
//     epipolar geometry, then the essential matrix again from both ends, and the relative pose.
//  2. The wand ends triangulated; the scale from the median wand length (single marker: the
//     first baseline is set to `nominal_baseline_mm`).
//  3. Every further camera, the one seeing most triangulated frames first: PnP from the wand
//     centres, the ends paired by reprojection, PnP again from both ends; more frames
//     triangulated.
//  4. When no camera left sees enough triangulated frames (a ring of cameras where each sees the
//     wand only with its neighbours, two volumes joined by a chain of overlaps), the graph of
//     camera pairs that saw the wand together: the pair of a placed and an unplaced camera with
//     the most shared frames (a maximum spanning tree grown from the first pair) gives the
//     unplaced camera's pose relative to the placed one as in 1., its baseline from the wand's
//     length; then 3. again. A camera with no such path is named with the camera it overlaps most.
#include <string>
#include <vector>

#include "irmocap/calibrate/wand_recording.h"
#include "irmocap/camera/rig.h"

namespace irmocap {

struct ExtrinsicsInitializationOptions {
  int min_shared_frames = 15;        // a pair / a new camera needs this many frames with the wand
  double centre_threshold_px = 8.0;  // RANSAC inlier threshold with wand centres (approximate points)
  double end_threshold_px = 2.0;     // RANSAC inlier threshold with the wand ends
  double nominal_baseline_mm = 1000.0;  // single marker: the scale is unknown until the reference frame
};

struct InitialExtrinsics {
  bool ok = false;
  std::vector<Camera> cameras;  // the recording's intrinsics; poses of posed cameras, camera `reference` at the origin
  std::vector<bool> posed;
  size_t reference = 0;       // the camera at the world origin
  std::vector<std::string> reasons;  // what failed, naming the cameras
};

InitialExtrinsics InitializeExtrinsics(const WandRecording& recording, const ExtrinsicsInitializationOptions& options = {});

}  // namespace irmocap
