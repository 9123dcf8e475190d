#pragma once
// 3D positions of markers that do not move (an L-frame on the floor, a point shown for the
// 4-point procedure), measured over many frames: each camera's blobs are averaged over the
// frames first (static blobs, matched to the first frame's by nearest neighbour), then the
// averages are reconstructed once. Averaging N frames cuts the centroid noise by sqrt(N).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "irmocap/camera/rig.h"

namespace irmocap {

struct StaticCandidate {
  Vec3d position_mm{0.0};
  bool confirmed = false;  // false: a ghost candidate that rivals others for the same blobs
  std::vector<std::pair<uint16_t, uint32_t>> views;  // (camera, blob index in the averaged list)
};

struct StaticMarkers {
  bool ok = false;               // exactly `expected` confirmed markers
  std::vector<Vec3d> points_mm;  // the confirmed markers, rig frame
  // Every candidate, ghosts included, for callers that know the markers' shape (an L-frame
  // seen by two near-parallel cameras can leave its markers ambiguous).
  std::vector<StaticCandidate> candidates;
  std::vector<std::string> reasons;
};

// blobs_px[frame][camera]: distorted centroids. Frames where a camera saw a different number of
// blobs than `expected` are skipped for that camera; `match_radius_px` bounds how far a blob may
// be from its first-frame position (the markers must not move).
StaticMarkers MeasureStaticMarkers(const Rig& rig, const std::vector<std::vector<std::vector<Vec2d>>>& blobs_px,
                                   int expected, double match_radius_px = 3.0);

}  // namespace irmocap
