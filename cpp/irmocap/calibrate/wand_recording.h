#pragma once
// What a calibration wave leaves behind: per frame, the 2D marker centroids each camera saw.
// A single marker (the thesis' method, SYSTEM.md §3) gives one centroid per camera and frame;
// a two-marker wand of known length gives two (which is which is not known: the calibration
// works it out). A camera that saw anything else in a frame (nothing, one wand end, glints)
// contributes no observation for that frame.
#include <cstdint>
#include <string>
#include <vector>

#include "irmocap/camera/camera_model.h"
#include "irmocap/camera/rig.h"
#include "irmocap/geometry/types.h"

namespace irmocap {

struct WandFrame {
  uint64_t frame_index = 0;
  std::vector<std::vector<Vec2d>> blobs_px;  // [camera] distorted pixel centroids seen in this frame
};

struct WandRecording {
  std::vector<std::string> camera_names;
  std::vector<CameraModel> intrinsics;  // per camera: image size, focal length, principal point, distortion
  // Per camera, where those intrinsics came from (the session's rig.toml), or empty: not recorded.
  std::vector<IntrinsicsSource> intrinsics_sources;
  // Distance between the two wand markers; 0 = single-marker recording (scale then comes from
  // the reference frame).
  double wand_length_mm = 0.0;
  std::vector<WandFrame> frames;

  size_t num_cameras() const { return camera_names.size(); }
  int markers_per_frame() const { return wand_length_mm > 0.0 ? 2 : 1; }
  // True if camera `camera` saw exactly the wand's markers in frame `frame`.
  bool Usable(size_t frame, size_t camera) const {
    return frames[frame].blobs_px[camera].size() == static_cast<size_t>(markers_per_frame());
  }
  // Throws std::invalid_argument naming what is inconsistent (sizes, names, intrinsics).
  void Check() const;
};

}  // namespace irmocap
