// Marker sets (cpp/irmocap/skeleton/marker_set.h) and teaching from a labelled static trial.
#include "common.h"
#include "irmocap/skeleton/labelled_static.h"
#include "irmocap/skeleton/marker_set.h"
#include "irmocap/skeleton/range_of_motion.h"

namespace irmocap::bindings {

void BindMarkerSet(py::module_& m) {
  py::class_<MarkerSetModel>(m, "MarkerSetModel", "A rigid model of a marker set: its role and labels.")
      .def_readonly("name", &MarkerSetModel::name)
      .def_property_readonly("role", [](const MarkerSetModel& model) { return std::string(ModelRoleName(model.role)); })
      .def_readonly("markers", &MarkerSetModel::markers)
      .def_readonly("origin", &MarkerSetModel::origin)
      .def_readonly("left", &MarkerSetModel::left)
      .def_readonly("right", &MarkerSetModel::right)
      .def_readonly("loose", &MarkerSetModel::loose)
      .def("__repr__", [](const MarkerSetModel& model) {
        return "<MarkerSetModel " + model.name + " (" + std::string(ModelRoleName(model.role)) + "), " +
               std::to_string(model.markers.size()) + " markers>";
      });

  py::class_<MarkerSet>(m, "MarkerSet",
                        "A marker set (markerset.toml, format irmocap.markerset/1): which labels play which part.")
      .def_static("load", &MarkerSet::Load, py::arg("path"),
                  "Reads a markerset.toml; FileError naming the file and the line of what is wrong.")
      .def_static("parse", [](const std::string& text, const std::string& source) { return MarkerSet::Parse(text, source); },
                  py::arg("text"), py::arg("source") = "<text>", "The same from TOML text.")
      .def_static("builtin", &BuiltinMarkerSet, py::arg("name"), "A built-in set (builtin_marker_set_names()).")
      .def_static("choose",
                  [](const std::string& name_or_path, const std::vector<std::string>& labels) {
                    return ChooseMarkerSet(name_or_path, labels);
                  },
                  py::arg("name_or_path"), py::arg("labels"),
                  "A built-in set or family ('plug-in-gait': the variant the labels fit) or a file.")
      .def_readonly("name", &MarkerSet::name)
      .def_readonly("family", &MarkerSet::family)
      .def_readonly("description", &MarkerSet::description)
      .def_readonly("source", &MarkerSet::source)
      .def_readonly("markers", &MarkerSet::markers)
      .def_readonly("models", &MarkerSet::models)
      .def_property_readonly("joints",
                             [](const MarkerSet& set) {
                               py::dict joints;
                               for (size_t i = 0; i < kMarkerSetJoints.size(); ++i) {
                                 joints[py::str(std::string(JointName(kMarkerSetJoints[i])))] = set.joint_markers[i];
                               }
                               return joints;
                             },
                             "{joint: [its marker] or [the two whose centre it is]} (a cluster's point: its calibration markers)")
      .def_property_readonly("joint_clusters",
                             [](const MarkerSet& set) {
                               py::dict clusters;
                               for (size_t i = 0; i < kMarkerSetJoints.size(); ++i) {
                                 if (set.joint_cluster[i].empty()) continue;
                                 clusters[py::str(std::string(JointName(kMarkerSetJoints[i])))] = set.joint_cluster[i];
                               }
                               return clusters;
                             },
                             "{joint: the limb cluster (a 'segment' model) whose pose gives it}, for joints that are a cluster's point")
      .def("required_labels", &MarkerSet::RequiredLabels, "every model and joint marker")
      .def("other_markers", &MarkerSet::OtherMarkers, "known markers that are no joint's or model's (extras)")
      .def("missing_labels", [](const MarkerSet& set, const std::vector<std::string>& labels) {
             return set.MissingLabels(labels);
           }, py::arg("labels"))
      .def("__repr__", [](const MarkerSet& set) {
        return "<MarkerSet " + set.name + ": " + std::to_string(set.markers.size()) + " markers, " +
               std::to_string(set.models.size()) + " models>";
      });
  m.def("builtin_marker_set_names", &BuiltinMarkerSetNames);
  m.def("builtin_marker_set_text", [](const std::string& name) { return std::string(BuiltinMarkerSetText(name)); },
        py::arg("name"), "The built-in set's markerset.toml text (to copy and edit for another lab's set).");

  m.def(
      "teach_from_labelled_static",
      [](const MarkerSet& set, const std::vector<std::string>& labels, const py::object& points_mm,
         const py::object& up, const std::string& actor) {
        const std::vector<Vec3d> points = ToVec3(points_mm, "points_mm");
        LabelledStaticOptions options{.actor = actor};
        if (!up.is_none()) options.up = ToVec3Single(up, "up");
        TaughtActor taught;
        {
          py::gil_scoped_release release;
          taught = TeachFromLabelledStatic(set, labels, points, options);
        }
        py::dict out;
        out["models"] = taught.models;
        out["config"] = taught.config;
        out["notes"] = taught.notes;
        return out;
      },
      py::arg("marker_set"), py::arg("labels"), py::arg("points_mm"), py::arg("up") = py::none(),
      py::arg("actor") = "subject",
      "Subject calibration from one frame of a labelled static trial: the marker set's models and the\n"
      "actor's MocapConfig. points_mm (N, 3) world mm, labels[i] names row i (other labels ignored).\n"
      "up: the world's up (None: from the static, feet to head, snapped to an axis within 20 degrees).\n"
      "Returns {'models', 'config', 'notes'}; ValueError naming missing or invalid markers.");

  m.def(
      "learn_from_range_of_motion",
      [](const MarkerSet& set, const py::dict& taught_in, const std::vector<std::string>& labels,
         const py::object& frames_mm, double coverage, double margin_mm, size_t min_frames) {
        auto array = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(frames_mm);
        if (!array || array.ndim() != 3 || array.shape(2) != 3 || static_cast<size_t>(array.shape(1)) != labels.size())
          throw py::value_error("frames_mm must be an (F, N, 3) array in mm, N = len(labels)");
        const size_t num_frames = static_cast<size_t>(array.shape(0));
        std::vector<Vec3d> frames(num_frames * labels.size());
        const double* data = array.data();
        for (size_t i = 0; i < frames.size(); ++i) frames[i] = Vec3d(data[3 * i], data[3 * i + 1], data[3 * i + 2]);
        TaughtActor taught;
        taught.models = taught_in["models"].cast<std::vector<RigidModel>>();
        taught.config = taught_in["config"].cast<MocapConfig>();
        taught.notes = taught_in["notes"].cast<std::vector<std::string>>();
        RangeOfMotionOptions options;
        options.coverage = coverage;
        options.margin_mm = margin_mm;
        options.min_frames = min_frames;
        {
          py::gil_scoped_release release;
          LearnFromRangeOfMotion(set, labels, frames, num_frames, &taught, options);
        }
        py::dict out;
        out["models"] = taught.models;
        out["config"] = taught.config;
        out["notes"] = taught.notes;
        return out;
      },
      py::arg("marker_set"), py::arg("taught"), py::arg("labels"), py::arg("frames_mm"), py::arg("coverage") = 0.99,
      py::arg("margin_mm") = 3.0, py::arg("min_frames") = 20,
      "Subject calibration from a labelled range-of-motion trial, after teach_from_labelled_static:\n"
      "taught is its result (not changed); frames_mm (F, N, 3) world mm, labels[i] names column i,\n"
      "NaN or 0 0 0 a gap. Widens, where the trial goes beyond them, each limb segment's shell (to the\n"
      "range holding the coverage fraction of its samples, + margin_mm), each torso model's skin drift\n"
      "and each loose marker's slack; never narrows them. Returns {'models', 'config', 'notes'}.");
}

}  // namespace irmocap::bindings
