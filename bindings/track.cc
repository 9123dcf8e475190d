#include "common.h"
#include "irmocap/track/model_recognizer.h"

namespace irmocap::bindings {

py::dict MatchesToDict(const std::vector<RigidModel>& models, const std::vector<ModelMatch>& matches) {
  py::dict out;
  for (size_t i = 0; i < matches.size() && i < models.size(); ++i) {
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
    out[py::str(models[i].name)] = d;
  }
  return out;
}

void BindTrack(py::module_& m) {
  py::class_<RigidModel>(m, "RigidModel", "A rigid constellation of >= 3 markers (model frame, mm).")
      .def(py::init([](std::string name, const py::object& markers_mm, double tolerance_mm, int position_marker,
                       std::vector<std::string> marker_names, double max_tilt_deg, std::vector<double> marker_slack_mm) {
             RigidModel model{std::move(name), ToVec3(markers_mm, "markers_mm"), tolerance_mm, position_marker,
                              std::move(marker_names), max_tilt_deg, std::move(marker_slack_mm)};
             model.Check();
             return model;
           }),
           py::arg("name"), py::arg("markers_mm"), py::arg("tolerance_mm") = 4.0, py::arg("position_marker") = -1,
           py::arg("marker_names") = std::vector<std::string>{}, py::arg("max_tilt_deg") = 180.0,
           py::arg("marker_slack_mm") = std::vector<double>{},
           "position_marker: -1 = the centroid is the model's position, else that marker;\n"
           "marker_names: optional, one unique name per marker; max_tilt_deg: only poses whose local\n"
           "Y axis lies within this angle of world +Z (180 = any); marker_slack_mm: per marker, 0 =\n"
           "rigid, > 0 = loose (not used to find or pose the model; takes the nearest point this close)")
      .def_readonly("marker_slack_mm", &RigidModel::marker_slack_mm)
      .def_readonly("max_tilt_deg", &RigidModel::max_tilt_deg)
      .def_readonly("marker_names", &RigidModel::marker_names)
      .def("__repr__", [](const RigidModel& model) {
        return "RigidModel('" + model.name + "', " + std::to_string(model.markers_mm.size()) + " markers)";
      })
      .def_readonly("name", &RigidModel::name)
      .def_property_readonly("markers_mm", [](const RigidModel& model) { return ToArray(model.markers_mm); })
      .def_readonly("tolerance_mm", &RigidModel::tolerance_mm)
      .def_readonly("position_marker", &RigidModel::position_marker);

  py::class_<ModelRecognizer>(m, "ModelRecognizer",
                              "Finds rigid models among unlabeled 3D points by their inter-marker distances.")
      .def(py::init([](std::vector<RigidModel> models, bool track, double track_radius_mm, int max_track_gap_frames) {
             return std::make_unique<ModelRecognizer>(
                 std::move(models), ModelRecognizerOptions{track, track_radius_mm, max_track_gap_frames});
           }),
           py::arg("models"), py::arg("track") = true, py::arg("track_radius_mm") = 50.0,
           py::arg("max_track_gap_frames") = 10,
           "track: look for each model where its last poses predict it first (keeps identity, no\n"
           "flips); feed frames in time order and call reset_tracking() between takes.")
      .def("reset_tracking", &ModelRecognizer::ResetTracking)
      .def_property_readonly("tracked_hits", &ModelRecognizer::tracked_hits,
                             "frames in which the prediction alone found a model")
      .def(
          "recognize",
          [](ModelRecognizer& recognizer, const py::object& points_mm) {
            const std::vector<Vec3d> points = ToVec3(points_mm, "points_mm");
            std::vector<ModelMatch> matches;
            {
              py::gil_scoped_release release;
              recognizer.Recognize(points, &matches);
            }
            return MatchesToDict(recognizer.models(), matches);
          },
          py::arg("points_mm"),
          "points_mm: (N, 3) world positions. Returns {model name: {found, rotation, translation\n"
          "(world_from_model), position_mm, rms_mm, num_matched, point_of_marker (-1 hidden),\n"
          "marker_in_world}}.");
}

}  // namespace irmocap::bindings
