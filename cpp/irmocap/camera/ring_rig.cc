#include "irmocap/camera/ring_rig.h"

#include <cmath>
#include <numbers>
#include <string>

#include "irmocap/util/check.h"

namespace irmocap {

Rig RingRig(int num_cameras, const RingRigOptions& o) {
  IRMOCAP_THROW_CHECK(num_cameras >= 1) << "RingRig: num_cameras must be at least 1";
  IRMOCAP_THROW_CHECK(o.radius_mm > 0) << "RingRig: radius_mm must be > 0";
  const double step_deg = o.step_deg > 0.0 ? o.step_deg : (num_cameras == 2 ? 90.0 : 360.0 / num_cameras);
  std::vector<Camera> cameras;
  for (int i = 0; i < num_cameras; ++i) {
    // Start in front of the volume (+X), like the thesis' cameras, and go round.
    const double angle = (i * step_deg - 0.5 * (num_cameras == 2 ? step_deg : 0.0)) * std::numbers::pi / 180.0;
    const Vec3d eye(o.target_mm.x + o.radius_mm * std::cos(angle), o.target_mm.y + o.radius_mm * std::sin(angle),
                    o.height_mm);
    Camera camera;
    camera.name = "cam" + std::to_string(i);
    camera.model = CameraModel{o.width, o.height, o.focal_px, o.focal_px, 0.5 * (o.width - 1), 0.5 * (o.height - 1),
                               o.distortion};
    camera.cam_from_world = Rigid3::LookAt(eye, o.target_mm, Vec3d(0, 0, 1));
    cameras.push_back(camera);
  }
  return Rig(std::move(cameras));
}

}  // namespace irmocap
