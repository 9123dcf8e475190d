#pragma once
// A rig: N calibrated cameras in one world frame (mm, Z up), read from and written to rig.toml:
//   format = "irmocap.rig/1"
//   [[camera]] name, width, height, fx, fy, cx, cy, distortion = [k1 k2 p1 p2 k3],
//              rotation = 3x3 row-major cam_from_world, translation = cam_from_world (mm),
//              mask = [[x0, y0, x1, y1], ...] (optional: pixels detection ignores, image_mask.h)
//              intrinsics_from = "board" | "wand" (optional: where the intrinsics came from;
//              absent = not recorded, e.g. typed in from the lens' data sheet or an older file)
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "irmocap/camera/camera_model.h"
#include "irmocap/camera/image_mask.h"
#include "irmocap/geometry/rigid3.h"

namespace irmocap {

// Where a camera's intrinsics came from: `calibrate wand --intrinsics auto` refines the ones
// that did not come from a board.
enum class IntrinsicsSource { kUnknown, kBoard, kWand };
const char* ToString(IntrinsicsSource source);  // "", "board", "wand"

struct Camera {
  std::string name;
  CameraModel model;
  Rigid3 cam_from_world;
  ImageMask mask;  // static reflections detection ignores (empty: none)
  IntrinsicsSource intrinsics_source = IntrinsicsSource::kUnknown;

  Vec3d CenterInWorld() const { return cam_from_world.Inverse().translation; }
  Vec2d ProjectWorld(const Vec3d& point_in_world) const { return model.Project(cam_from_world * point_in_world); }
  // Depth along the optical axis (mm); <= 0 means behind the camera.
  double DepthOf(const Vec3d& point_in_world) const { return (cam_from_world * point_in_world).z; }
};

class Rig {
 public:
  Rig() = default;
  explicit Rig(std::vector<Camera> cameras);

  // Throws FileError naming the file, the camera and the bad or missing key.
  static Rig Load(const std::filesystem::path& path);
  // Atomic write (temp file + rename).
  void Save(const std::filesystem::path& path) const;
  std::string ToToml() const;

  size_t size() const { return cameras_.size(); }
  const Camera& operator[](size_t i) const { return cameras_.at(i); }
  Camera& operator[](size_t i) { return cameras_.at(i); }
  const std::vector<Camera>& cameras() const { return cameras_; }
  std::optional<size_t> IndexOf(const std::string& name) const;
  std::vector<std::string> Names() const;

 private:
  std::vector<Camera> cameras_;
};

}  // namespace irmocap
