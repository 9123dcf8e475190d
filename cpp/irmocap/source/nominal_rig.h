#pragma once
// A placeholder rig for live cameras that have not been calibrated yet (e.g. recording the wand
// wave that will calibrate them): the cameras of a ring studio (ring_rig.h, 2.5 m around the
// volume, 2.2 m high, looking at its centre) with nominal intrinsics, fx = fy = 0.8 * width
// (about 64 degrees across), the principal point in the image centre and no distortion. A session
// recorded with it carries it as rig.toml; `irmocap calibrate` replaces it with the real one.
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/source/frame_source.h"

namespace irmocap {

Rig NominalRig(const std::vector<CameraStream>& cameras);

}  // namespace irmocap
