#pragma once
// `irmocap mask` and the studio's mask step: each camera's static bright regions learnt from
// frame sets of the empty volume (StaticMaskLearner per camera), for the rig to carry
// (Camera::mask). A frame set is empty when every camera's blobs lie in masked regions.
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

// Learns the masks of every camera of a rig, one frame set at a time.
class RigMaskLearner {
 public:
  RigMaskLearner(Rig rig, StaticMaskOptions options = {});  // throws std::invalid_argument on bad options

  // One frame set: an image per rig camera (an empty view: the camera delivered none, and the
  // set is not known to be empty). Throws std::invalid_argument for an image of the wrong size.
  void Add(const std::vector<ImageView>& images);
  uint64_t frames() const { return sets_; }

  // Throws std::invalid_argument when no frame was added, fewer than `min_empty_frames` sets
  // show the empty volume, or a camera's mask would need more than ImageMask::kMaxRects.
  SessionMask Finish(uint64_t min_empty_frames = 25) const;

 private:
  Rig rig_;
  std::vector<StaticMaskLearner> learners_;
  std::vector<std::vector<uint64_t>> set_of_frame_;  // per camera: learner frame -> frame set
  uint64_t sets_ = 0;
};

// A recorded session through RigMaskLearner. Throws FileError naming the folder when it is not
// a session, holds no frames, or fewer than `min_empty_frames` frame sets show the empty volume.
SessionMask LearnSessionMask(const std::filesystem::path& folder, const StaticMaskOptions& options = {},
                             uint64_t min_empty_frames = 25, const ProgressCallback& progress = {});

}  // namespace irmocap
