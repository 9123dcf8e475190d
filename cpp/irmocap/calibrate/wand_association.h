#pragma once
// Which blob is which wand end, in every camera of every frame. A camera reports the two wand
// markers in image order; with (approximately) known camera poses the right pairing is the one
// whose triangulated ends reproject best. Frames where two pairings fit about equally well (the
// wand lies in an epipolar plane) are left out rather than guessed.
#include <array>
#include <cstdint>
#include <vector>

#include "irmocap/calibrate/wand_recording.h"
#include "irmocap/camera/rig.h"

namespace irmocap {

struct WandAssociationOptions {
  double max_rms_px = 3.0;        // a pairing fitting worse than this is not used
  double min_ambiguity_ratio = 3.0;  // the second-best pairing must fit this many times worse
  double min_ambiguity_gap_px = 1.0;  // ... and at least this many pixels worse
};

// One wand end (or the single marker) in one frame: the blob each camera saw of it.
struct AssociatedMarker {
  std::vector<int8_t> blob_of_camera;  // [camera] index into WandFrame::blobs_px[camera], -1 = unused
};

struct AssociatedFrame {
  size_t frame = 0;  // index into WandRecording::frames
  std::array<AssociatedMarker, 2> markers;  // markers_per_frame() of them are used
};

struct WandAssociation {
  std::vector<AssociatedFrame> frames;
  size_t ambiguous_frames = 0;  // left out: two pairings fit about equally well
  size_t poor_frames = 0;       // left out: no pairing fits within max_rms_px
};

// `posed[c]`: camera c has a usable pose in `cameras` (others are ignored). A frame is used when
// at least two posed cameras saw the wand; a camera whose blobs fit no pairing is dropped from
// that frame (then the others decide).
WandAssociation AssociateWandFrames(const std::vector<Camera>& cameras, const std::vector<bool>& posed,
                                    const WandRecording& recording, const WandAssociationOptions& options = {});

}  // namespace irmocap
