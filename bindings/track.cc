#include "common.h"
#include "irmocap/track/model_recognizer.h"

namespace irmocap::bindings {

void BindTrack(py::module_& m) {
  py::class_<RigidModel>(m, "RigidModel", "A rigid constellation of >= 3 markers (model frame, mm).")
      .def(py::init([](std::string name, const py::object& markers_mm, double tolerance_mm, int position_marker) {
             RigidModel model{std::move(name), ToVec3(markers_mm, "markers_mm"), tolerance_mm, position_marker};
             model.Check();
             return model;
           }),
           py::arg("name"), py::arg("markers_mm"), py::arg("tolerance_mm") = 4.0, py::arg("position_marker") = -1,
           "position_marker: -1 = the centroid is the model's position, else that marker")
      .def_readonly("name", &RigidModel::name)
      .def_property_readonly("markers_mm", [](const RigidModel& model) { return ToArray(model.markers_mm); })
      .def_readonly("tolerance_mm", &RigidModel::tolerance_mm)
      .def_readonly("position_marker", &RigidModel::position_marker);

  py::class_<ModelRecognizer>(m, "ModelRecognizer",
                              "Finds rigid models among unlabeled 3D points by their inter-marker distances.")
      .def(py::init<std::vector<RigidModel>>(), py::arg("models"))
      .def(
          "recognize",
          [](ModelRecognizer& recognizer, const py::object& points_mm) {
            const std::vector<Vec3d> points = ToVec3(points_mm, "points_mm");
            std::vector<ModelMatch> matches;
            {
              py::gil_scoped_release release;
              recognizer.Recognize(points, &matches);
            }
            py::dict out;
            for (size_t i = 0; i < matches.size(); ++i) {
              const ModelMatch& match = matches[i];
              py::dict d;
              d["found"] = match.found;
              if (match.found) {
                d["rotation"] = MatToArray(match.world_from_model.rotation);
                d["translation"] = py::array_t<double>(3, &match.world_from_model.translation.x);
                d["position_mm"] = py::array_t<double>(3, &match.position_mm.x);
                d["rms_mm"] = match.rms_mm;
                d["num_matched"] = match.num_matched;
                d["point_of_marker"] = py::array_t<int32_t>(static_cast<py::ssize_t>(match.point_of_marker.size()),
                                                            match.point_of_marker.data());
                d["marker_in_world"] = ToArray(match.marker_in_world);
              }
              out[py::str(recognizer.models()[i].name)] = d;
            }
            return out;
          },
          py::arg("points_mm"),
          "points_mm: (N, 3) world positions. Returns {model name: {found, rotation, translation\n"
          "(world_from_model), position_mm, rms_mm, num_matched, point_of_marker (-1 hidden),\n"
          "marker_in_world}}.");
}

}  // namespace irmocap::bindings
