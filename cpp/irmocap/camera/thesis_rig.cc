#include "irmocap/camera/thesis_rig.h"

#include <cmath>
#include <random>
#include <string>

#include "irmocap/util/check.h"

namespace irmocap {

Rig ThesisRig(int num_cameras, const ThesisRigOptions& o) {
  IRMOCAP_THROW_CHECK(num_cameras >= 1) << "ThesisRig: num_cameras must be at least 1";
  std::vector<Camera> cameras;
  const Vec3d& t = o.target_mm;
  for (int i = 0; i < num_cameras; ++i) {
    const double spread = num_cameras == 1 ? 0.0 : static_cast<double>(i) / (num_cameras - 1) - 0.5;
    Vec3d eye;
    if (num_cameras <= 2) {
      eye = Vec3d(t.x + o.distance_mm, t.y + spread * o.baseline_mm, o.height_mm);
    } else {
      eye = Vec3d(t.x + o.distance_mm - std::abs(spread) * 1200.0, t.y + spread * 3000.0,
                  o.height_mm + ((i % 2) ? 500.0 : -300.0));
    }
    Camera camera;
    camera.name = "cam" + std::to_string(i);
    camera.model = CameraModel{o.width, o.height, o.focal_px, o.focal_px, 0.5 * (o.width - 1), 0.5 * (o.height - 1),
                               o.distortion};
    camera.cam_from_world = Rigid3::LookAt(eye, t, Vec3d(0, 0, 1));
    cameras.push_back(camera);
  }
  return Rig(std::move(cameras));
}

std::vector<Vec3d> RandomMarkersInVolume(int count, uint64_t seed, double half_size_mm, const Vec3d& center_mm) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-half_size_mm, half_size_mm);
  std::vector<Vec3d> markers;
  for (int i = 0; i < count; ++i) markers.push_back(center_mm + Vec3d(u(rng), u(rng), u(rng)));
  return markers;
}

}  // namespace irmocap
