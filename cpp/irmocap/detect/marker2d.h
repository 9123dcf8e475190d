#pragma once
#include <cstdint>

#include "irmocap/geometry/types.h"

namespace irmocap {

// One detected blob in one camera image.
struct Marker2D {
  Vec2d pixel{0.0};        // intensity-weighted centroid, distorted image (pixel centres at integers)
  Vec2d undistorted{0.0};  // the same point with lens distortion removed (ideal pixel)
  double area_px = 0.0;    // foreground pixels
  double flux = 0.0;       // sum of (grey - threshold + 1) over the blob
  double roundness = 1.0;  // sqrt(minor / major second moment): 1 = circle
  uint8_t peak = 0;        // brightest pixel
  bool merged = false;     // no one marker's position: markers run together that no split explains, or a sliver
                           // the mask cuts that cannot be recentred; not used for 3D
  bool split = false;      // one marker of a blob of touching markers, taken apart (BlobSplitter)
  bool truncated = false;  // the image edge or a limb in front cuts the blob: centred on the mirror window of its visible part
  double uncertainty_px = 0.0;  // 1-sigma estimate of the centre's error (0: an isolated blob's, ~0.02 px); of a merged
                                // blob, see MayBeOneCutDisc
  Vec2d cut_shift_px{0.0};  // of a blob that may be one cut disc: its centre is pixel + or - this (along the blob's
                            // narrow axis, the cut-disc model's shift; distorted pixels); zero: not known

  // A merged blob that may be one marker a limb cuts, its centre on an unknown side of the centroid
  // (`pixel`) by about uncertainty_px (at pixel +/- cut_shift_px when that is known); or two touching markers.
  // Not a confirmed marker's position.
  bool MayBeOneCutDisc() const { return merged && !truncated && uncertainty_px > 0.0; }
};

}  // namespace irmocap
