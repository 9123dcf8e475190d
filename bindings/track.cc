#include "common.h"
#include "irmocap/track/model_file.h"
#include "irmocap/track/model_recognizer.h"
#include "irmocap/track/model_teaching.h"

namespace irmocap::bindings {

namespace {
// A pose from Python: (rotation (3, 3), translation (3,)).
Rigid3 PoseArg(const py::object& rotation, const py::object& translation) {
  Rigid3 pose{ArrayToMat(rotation), ToVec3Single(translation, "translation")};
  if (!IsRotation(pose.rotation, 1e-6)) throw py::value_error("rotation must be a proper rotation matrix (orthonormal, det +1)");
  return pose;
}
}  // namespace

py::dict MatchesToDict(const std::vector<RigidModel>& models, const std::vector<ModelMatch>& matches) {
  py::dict out;
  for (size_t i = 0; i < matches.size() && i < models.size(); ++i) out[py::str(models[i].name)] = matches[i];
  return out;
}

void BindTrack(py::module_& m) {
  py::class_<RigidModel>(m, "RigidModel", "A rigid constellation of >= 3 markers (model frame, mm).")
      .def(py::init([](std::string name, const py::object& markers_mm, double tolerance_mm, int position_marker,
                       std::vector<std::string> marker_names, double max_tilt_deg, std::vector<double> marker_slack_mm,
                       double skin_drift_mm) {
             RigidModel model{std::move(name), ToVec3(markers_mm, "markers_mm"), tolerance_mm, position_marker,
                              std::move(marker_names), max_tilt_deg, std::move(marker_slack_mm), skin_drift_mm};
             model.Check();
             return model;
           }),
           py::arg("name"), py::arg("markers_mm"), py::arg("tolerance_mm") = 4.0, py::arg("position_marker") = -1,
           py::arg("marker_names") = std::vector<std::string>{}, py::arg("max_tilt_deg") = 180.0,
           py::arg("marker_slack_mm") = std::vector<double>{}, py::arg("skin_drift_mm") = 0.0,
           "position_marker: -1 = the centroid is the model's position, else that marker;\n"
           "marker_names: optional, one unique name per marker; max_tilt_deg: only poses whose local\n"
           "Y axis lies within this angle of world +Z (180 = any); marker_slack_mm: per marker, 0 =\n"
           "rigid, > 0 = loose (not used to find or pose the model; takes the nearest point this close);\n"
           "skin_drift_mm: 0 = a rigid body, > 0 = markers on skin that the tracker follows this far\n"
           "from their taught places")
      .def_readonly("marker_slack_mm", &RigidModel::marker_slack_mm)
      .def_readonly("max_tilt_deg", &RigidModel::max_tilt_deg)
      .def_readonly("skin_drift_mm", &RigidModel::skin_drift_mm)
      .def_readonly("marker_names", &RigidModel::marker_names)
      .def("__repr__", [](const RigidModel& model) {
        return "RigidModel('" + model.name + "', " + std::to_string(model.markers_mm.size()) + " markers)";
      })
      .def_readonly("name", &RigidModel::name)
      .def_property_readonly("markers_mm", [](const RigidModel& model) { return ToArray(model.markers_mm); })
      .def_readonly("tolerance_mm", &RigidModel::tolerance_mm)
      .def_readonly("position_marker", &RigidModel::position_marker);

  py::class_<ModelMatch>(m, "ModelMatch", "One model in one frame: found (or predicted), its pose and its markers.")
      .def_readonly("found", &ModelMatch::found)
      .def_readonly("predicted", &ModelMatch::predicted, "not seen: the pose is the tracker's prediction")
      .def_property_readonly("rotation", [](const ModelMatch& mm) { return MatToArray(mm.world_from_model.rotation); },
                             "world_from_model rotation (3, 3)")
      .def_property_readonly("translation",
                             [](const ModelMatch& mm) { return py::array_t<double>(3, &mm.world_from_model.translation.x); })
      .def_property_readonly("world_from_model", [](const ModelMatch& mm) { return PoseTuple(mm.world_from_model); },
                             "(rotation, translation)")
      .def_property_readonly("position_mm", [](const ModelMatch& mm) { return py::array_t<double>(3, &mm.position_mm.x); })
      .def_readonly("rms_mm", &ModelMatch::rms_mm)
      .def_readonly("num_matched", &ModelMatch::num_matched)
      .def_property_readonly(
          "point_of_marker",
          [](const ModelMatch& mm) {
            return py::array_t<int32_t>(static_cast<py::ssize_t>(mm.point_of_marker.size()), mm.point_of_marker.data());
          },
          "per model marker: the index of its point, -1 = hidden")
      .def_property_readonly("marker_in_world", [](const ModelMatch& mm) { return ToArray(mm.marker_in_world); },
                             "(M, 3): every model marker, hidden ones where the pose puts them")
      .def("__repr__", [](const ModelMatch& mm) {
        return std::string("ModelMatch(") + (mm.found ? "found" : mm.predicted ? "predicted" : "not found") + ", " +
               std::to_string(mm.num_matched) + " markers)";
      });

  py::class_<ModelRecognizer>(m, "ModelRecognizer",
                              "Finds rigid models among unlabeled 3D points by their inter-marker distances.")
      .def(py::init([](std::vector<RigidModel> models, bool track, double track_radius_mm, int max_track_gap_frames) {
             return std::make_unique<ModelRecognizer>(
                 std::move(models), ModelRecognizerOptions{.track = track, .track_radius_mm = track_radius_mm,
                                                           .max_track_gap_frames = max_track_gap_frames});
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
          "points_mm: (N, 3) world positions, frames in time order (tracking). Returns {model name:\n"
          "ModelMatch}.");

  m.def(
      "frame_from_markers",
      [](const py::object& origin, const py::object& x_toward, const py::object& xy_plane) {
        return PoseTuple(FrameFromMarkers(ToVec3Single(origin, "origin_mm"), ToVec3Single(x_toward, "x_toward_mm"),
                                          ToVec3Single(xy_plane, "xy_plane_mm")));
      },
      py::arg("origin_mm"), py::arg("x_toward_mm"), py::arg("xy_plane_mm"),
      "A model frame (rotation, translation) = world_from_model: origin, +X towards the second point, the\n"
      "third in the XY plane (+Y side). Body models: origin = back marker, x = a left marker, xy = origin + up.");
  m.def(
      "teach_model",
      [](std::string name, const py::object& markers_mm, const py::object& rotation, const py::object& translation,
         std::vector<std::string> marker_names, double tolerance_mm, int position_marker, double max_tilt_deg,
         std::vector<double> marker_slack_mm, double skin_drift_mm) {
        const std::vector<Vec3d> markers = ToVec3(markers_mm, "markers_mm");
        Rigid3 pose;
        if (rotation.is_none() != translation.is_none()) {
          throw py::value_error("give both rotation and translation (world_from_model), or neither");
        }
        if (rotation.is_none()) {
          if (markers.size() < 3) throw py::value_error("a model needs at least 3 markers");
          pose = FrameFromMarkers(markers[0], markers[1], markers[2]);  // origin marker 0, X to 1, plane of 2
        } else {
          pose = PoseArg(rotation, translation);
        }
        return TeachModel(std::move(name), markers, pose, std::move(marker_names),
                          TeachOptions{tolerance_mm, position_marker, max_tilt_deg, std::move(marker_slack_mm), skin_drift_mm});
      },
      py::arg("name"), py::arg("markers_mm"), py::arg("rotation") = py::none(), py::arg("translation") = py::none(),
      py::arg("marker_names") = std::vector<std::string>{}, py::arg("tolerance_mm") = 4.0, py::arg("position_marker") = -1,
      py::arg("max_tilt_deg") = 180.0, py::arg("marker_slack_mm") = std::vector<double>{},
      py::arg("skin_drift_mm") = 0.0,
      "Teach a model from markers seen in the world (N, 3). Its frame: world_from_model = (rotation,\n"
      "translation), or by default origin at marker 0, +X towards marker 1, marker 2 in the XY plane.");
  m.def(
      "add_marker",
      [](RigidModel model, const py::object& rotation, const py::object& translation, const py::object& marker_mm,
         const std::string& name, double slack_mm) {
        AddMarker(&model, PoseArg(rotation, translation), ToVec3Single(marker_mm, "marker_mm"), name, slack_mm);
        return model;
      },
      py::arg("model"), py::arg("rotation"), py::arg("translation"), py::arg("marker_mm"), py::arg("name") = "",
      py::arg("slack_mm") = 0.0,
      "The model with one more marker, seen at marker_mm while the model was at (rotation, translation).");
  m.def(
      "check_distinct",
      [](const RigidModel& model, const std::vector<RigidModel>& others) { return CheckDistinct(model, others); },
      py::arg("model"), py::arg("others") = std::vector<RigidModel>{},
        "Problems in words: symmetric layouts, markers shared with other models (empty list: none).");
  m.def("load_models", &LoadModels, py::arg("path"), "read models.toml (FileError names the model and the key)");
  m.def("save_models", &SaveModels, py::arg("path"), py::arg("models"), "write models.toml atomically");
}

}  // namespace irmocap::bindings
