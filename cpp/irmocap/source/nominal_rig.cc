#include "irmocap/source/nominal_rig.h"

#include "irmocap/camera/ring_rig.h"
#include "irmocap/util/check.h"

namespace irmocap {

Rig NominalRig(const std::vector<CameraStream>& cameras) {
  IRMOCAP_THROW_CHECK(!cameras.empty()) << "NominalRig: no cameras";
  const Rig ring = RingRig(static_cast<int>(cameras.size()));
  std::vector<Camera> out;
  for (size_t i = 0; i < cameras.size(); ++i) {
    Camera camera = ring[i];
    const CameraStream& stream = cameras[i];
    IRMOCAP_THROW_CHECK(stream.width > 0 && stream.height > 0) << "NominalRig: camera '" << stream.name << "' has no size";
    camera.name = stream.name;
    const double f = 0.8 * stream.width;
    camera.model = CameraModel{stream.width, stream.height, f, f, 0.5 * (stream.width - 1), 0.5 * (stream.height - 1), {}};
    out.push_back(camera);
  }
  return Rig(std::move(out));
}

}  // namespace irmocap
