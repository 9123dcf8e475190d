#pragma once
// Calibration data from a recorded session folder (ARCHITECTURE.md): every frame of every camera
// through the blob detector, the centroids kept per frame and camera. The session's rig.toml
// supplies only what calibration needs from it: camera names and intrinsics (its poses are
// what the calibration is about to find). Merged blobs (two markers run together) are left out.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "irmocap/calibrate/wand_recording.h"
#include "irmocap/detect/blob_detector.h"
#include "irmocap/source/replay_source.h"

namespace irmocap {

struct SessionBlobs {
  std::vector<std::string> camera_names;
  std::vector<CameraModel> intrinsics;
  std::vector<IntrinsicsSource> intrinsics_sources;  // from the session's rig.toml
  std::vector<std::vector<std::vector<Vec2d>>> blobs_px;  // [frame][camera], distorted centroids
};

// progress(frames_done, frames_total) is called after every frame (may be empty).
using ProgressCallback = std::function<void(uint64_t, uint64_t)>;

// Every frame set of a started ReplaySource of `folder`, in order, to `on_set`; progress after
// each. Throws FileError naming the folder when no frame arrives for 10 s.
void ForEachFrameSet(ReplaySource& source, const std::filesystem::path& folder,
                     const std::function<void(const FrameSet&)>& on_set, const ProgressCallback& progress);

// Throws FileError naming the folder or file that cannot be read.
SessionBlobs DetectSessionBlobs(const std::filesystem::path& folder, const BlobDetectorOptions& detector = {},
                                const ProgressCallback& progress = {});

// The session as a wand recording: `wand_length_mm` > 0 for a two-marker wand, 0 for a marker.
WandRecording WandRecordingFromBlobs(SessionBlobs blobs, double wand_length_mm);

}  // namespace irmocap
