#pragma once
// `irmocap mask`: each camera's static bright regions learnt from a recorded session of the
// empty volume (StaticMaskLearner per camera), for the rig to carry (Camera::mask).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "irmocap/calibrate/session_blobs.h"
#include "irmocap/camera/rig.h"
#include "irmocap/detect/static_mask.h"

namespace irmocap {

struct SessionMask {
  Rig rig;                                  // the session's rig, each camera with its learnt mask
  std::vector<StaticMaskResult> cameras;    // per camera of `rig` (without the per-frame flags)
  uint64_t frames = 0;                      // frame sets read
  uint64_t empty_frames = 0;                // of those, every camera's blobs in masked regions
  // `rig` with these masks, matched by camera name. Throws std::invalid_argument naming a camera
  // of the session that `rig` lacks or whose image size differs.
  Rig ApplyTo(const Rig& rig) const;
};

// Throws FileError naming the folder when it is not a session, holds no frames, or fewer than
// `min_empty_frames` frame sets show the empty volume (bright spots move in the others).
SessionMask LearnSessionMask(const std::filesystem::path& folder, const StaticMaskOptions& options = {},
                             uint64_t min_empty_frames = 25, const ProgressCallback& progress = {});

}  // namespace irmocap
