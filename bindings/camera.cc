#include "common.h"
#include "irmocap/camera/camera_model.h"
#include "irmocap/camera/rig.h"
#include "irmocap/geometry/rigid3.h"

namespace irmocap::bindings {

void BindCamera(py::module_& m) {
  py::class_<CameraModel>(m, "CameraModel",
                          "Pinhole + Brown-Conrady distortion (k1 k2 p1 p2 k3), exactly as OpenCV defines it.")
      .def(py::init([](int width, int height, double fx, double fy, double cx, double cy,
                       std::array<double, 5> distortion) {
             CameraModel model{width, height, fx, fy, cx, cy, distortion};
             model.Check();
             return model;
           }),
           py::arg("width"), py::arg("height"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"),
           py::arg("distortion") = std::array<double, 5>{})
      .def_readwrite("width", &CameraModel::width)
      .def_readwrite("height", &CameraModel::height)
      .def_readwrite("fx", &CameraModel::fx)
      .def_readwrite("fy", &CameraModel::fy)
      .def_readwrite("cx", &CameraModel::cx)
      .def_readwrite("cy", &CameraModel::cy)
      .def_readwrite("distortion", &CameraModel::distortion, "[k1, k2, p1, p2, k3]")
      .def(
          "project",
          [](const CameraModel& model, const py::object& points_in_cam) {
            std::vector<Vec2d> out;
            for (const Vec3d& p : ToVec3(points_in_cam, "points_in_cam")) out.push_back(model.Project(p));
            return ToArray(out);
          },
          py::arg("points_in_cam"), "(N, 3) camera-frame points (mm) -> (N, 2) pixels (NaN behind the camera)")
      .def(
          "undistort_pixels",
          [](const CameraModel& model, const py::object& pixels) {
            std::vector<Vec2d> out;
            for (const Vec2d& p : ToVec2(pixels, "pixels")) out.push_back(model.UndistortPixel(p));
            return ToArray(out);
          },
          py::arg("pixels"), "(N, 2) distorted pixels -> (N, 2) ideal pixels (distortion removed)")
      .def(
          "normalized_from_pixels",
          [](const CameraModel& model, const py::object& pixels) {
            std::vector<Vec2d> out;
            for (const Vec2d& p : ToVec2(pixels, "pixels")) out.push_back(model.NormalizedFromPixel(p));
            return ToArray(out);
          },
          py::arg("pixels"), "(N, 2) pixels -> (N, 2) undistorted normalized coordinates (x/z, y/z)")
      .def("__repr__", [](const CameraModel& c) {
        return "CameraModel(" + std::to_string(c.width) + "x" + std::to_string(c.height) +
               ", fx=" + std::to_string(c.fx) + ")";
      });

  py::class_<Camera>(m, "Camera", "A calibrated camera: name, model and pose cam_from_world (mm).")
      .def(py::init([](std::string name, CameraModel model, const py::object& rotation, const py::object& translation) {
             Camera camera{std::move(name), model, Rigid3{ArrayToMat(rotation), ToVec3Single(translation, "translation")}};
             return camera;
           }),
           py::arg("name"), py::arg("model"), py::arg("rotation"), py::arg("translation"),
           "rotation (3x3, row-major numpy) and translation (3,) map world to camera: x_cam = R x_world + t")
      .def_static(
          "look_at",
          [](std::string name, CameraModel model, const py::object& eye, const py::object& target,
             const py::object& up) {
            return Camera{std::move(name), model,
                          Rigid3::LookAt(ToVec3Single(eye, "eye"), ToVec3Single(target, "target"),
                                         ToVec3Single(up, "up"))};
          },
          py::arg("name"), py::arg("model"), py::arg("eye"), py::arg("target"), py::arg("up") = std::array<double, 3>{0, 0, 1},
          "A camera at `eye` (world mm) looking at `target`, with world `up` up in the image.")
      .def_readwrite("name", &Camera::name)
      .def_readwrite("model", &Camera::model)
      .def_property(
          "mask", [](const Camera& c) { return MaskToArray(c.mask); },
          [](Camera& c, const py::object& rects) {
            ImageMask mask = ArrayToMask(rects);
            mask.Check(c.model.width, c.model.height);  // std::invalid_argument -> ValueError
            c.mask = std::move(mask);
          },
          "pixels detection ignores (static reflections): (N, 4) int32 rectangles [x0, y0, x1, y1], inclusive")
      .def_property(
          "intrinsics_source", [](const Camera& c) { return std::string(ToString(c.intrinsics_source)); },
          [](Camera& c, const std::string& source) {
            if (source == "board") {
              c.intrinsics_source = IntrinsicsSource::kBoard;
            } else if (source == "wand") {
              c.intrinsics_source = IntrinsicsSource::kWand;
            } else if (source.empty()) {
              c.intrinsics_source = IntrinsicsSource::kUnknown;
            } else {
              throw std::invalid_argument("intrinsics_source must be 'board', 'wand' or '' (not recorded), got '" +
                                          source + "'");
            }
          },
          "where the intrinsics came from: 'board' (calibrate intrinsics), 'wand' (calibrate wand) or '' (not "
          "recorded); rig.toml's intrinsics_from")
      .def_property_readonly("masked_pixels", [](const Camera& c) { return c.mask.MaskedPixels(c.model.width, c.model.height); },
                             "pixels the mask covers (overlaps counted once)")
      .def_property_readonly("rotation", [](const Camera& c) { return MatToArray(c.cam_from_world.rotation); })
      .def_property_readonly("translation", [](const Camera& c) {
        return py::array_t<double>(3, &c.cam_from_world.translation.x);
      })
      .def_property_readonly("center", [](const Camera& c) {
        const Vec3d center = c.CenterInWorld();
        return py::array_t<double>(3, &center.x);
      }, "camera centre in world coordinates (mm)")
      .def(
          "project",
          [](const Camera& camera, const py::object& points_in_world) {
            std::vector<Vec2d> out;
            for (const Vec3d& p : ToVec3(points_in_world, "points_in_world")) out.push_back(camera.ProjectWorld(p));
            return ToArray(out);
          },
          py::arg("points_in_world"), "(N, 3) world points (mm) -> (N, 2) distorted pixels")
      .def("__repr__", [](const Camera& c) { return "Camera('" + c.name + "')"; });

  py::class_<Rig>(m, "Rig", "N calibrated cameras in one world frame; rig.toml (format irmocap.rig/1).")
      .def(py::init<std::vector<Camera>>(), py::arg("cameras"))
      .def_static("load", &Rig::Load, py::arg("path"), "Read rig.toml; FileError names the file, camera and key.")
      .def("save", &Rig::Save, py::arg("path"), "Write rig.toml atomically.")
      .def("to_toml", &Rig::ToToml)
      .def("__len__", &Rig::size)
      .def("__getitem__", [](const Rig& rig, const py::object& key) -> Camera {
        if (py::isinstance<py::str>(key)) {
          const auto index = rig.IndexOf(key.cast<std::string>());
          if (!index) throw py::key_error("no camera named '" + key.cast<std::string>() + "' in the rig");
          return rig[*index];
        }
        auto i = key.cast<py::ssize_t>();
        if (i < 0) i += static_cast<py::ssize_t>(rig.size());
        if (i < 0 || static_cast<size_t>(i) >= rig.size()) throw py::index_error("camera index out of range");
        return rig[static_cast<size_t>(i)];
      })
      .def_property_readonly("names", &Rig::Names)
      .def_property_readonly("cameras", &Rig::cameras)
      .def("__repr__", [](const Rig& rig) { return "Rig(" + std::to_string(rig.size()) + " cameras)"; });
}

}  // namespace irmocap::bindings
