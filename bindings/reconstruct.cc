#include "common.h"
#include "irmocap/reconstruct/reconstructor.h"
#include "irmocap/reconstruct/triangulate.h"

namespace irmocap::bindings {

// Reconstruction -> dict of numpy columns (positions (N, 3), error_px, status, group, num_views)
// plus `views`: per marker a list of (camera, index, residual_px).
py::dict ReconstructionToDict(const Reconstruction& r) {
  const auto n = static_cast<py::ssize_t>(r.markers.size());
  py::array_t<double> positions({n, py::ssize_t{3}}), error(n);
  py::array_t<uint8_t> status(n);
  py::array_t<int32_t> group(n), num_views(n);
  py::list views;
  for (py::ssize_t i = 0; i < n; ++i) {
    const Marker3D& m = r.markers[static_cast<size_t>(i)];
    for (int k = 0; k < 3; ++k) positions.mutable_at(i, k) = m.position[k];
    error.mutable_at(i) = m.reprojection_error_px;
    status.mutable_at(i) = static_cast<uint8_t>(m.status);
    group.mutable_at(i) = m.group;
    num_views.mutable_at(i) = m.num_views;
    py::list v;
    for (const MarkerView& view : r.ViewsOf(m)) v.append(py::make_tuple(view.camera, view.index, view.residual_px));
    views.append(v);
  }
  py::dict d;
  d["positions"] = positions;
  d["error_px"] = error;
  d["status"] = status;
  d["group"] = group;
  d["num_views"] = num_views;
  d["views"] = views;
  return d;
}

void BindReconstruct(py::module_& m) {
  m.attr("MARKER_CONFIRMED") = static_cast<int>(MarkerStatus::kConfirmed);
  m.attr("MARKER_AMBIGUOUS") = static_cast<int>(MarkerStatus::kAmbiguous);
  m.attr("MARKER_PREDICTED") = static_cast<int>(MarkerStatus::kPredicted);

  py::class_<ReconstructorOptions>(m, "ReconstructorOptions", "Epipolar matching and ghost resolution settings.")
      .def(py::init([](py::kwargs kwargs) {
        auto o = OptionsFromKwargs<ReconstructorOptions>(kwargs, "ReconstructorOptions");
        o.Check();
        return o;
      }))
      .def_readwrite("epipolar_tolerance_px", &ReconstructorOptions::epipolar_tolerance_px)
      .def_readwrite("reprojection_tolerance_px", &ReconstructorOptions::reprojection_tolerance_px)
      .def_readwrite("ghost_margin_px", &ReconstructorOptions::ghost_margin_px)
      .def_readwrite("min_depth_mm", &ReconstructorOptions::min_depth_mm)
      .def_readwrite("max_depth_mm", &ReconstructorOptions::max_depth_mm)
      .def_readwrite("use_volume", &ReconstructorOptions::use_volume)
      .def_property(
          "volume_min_mm", [](const ReconstructorOptions& o) { return std::array<double, 3>{o.volume_min_mm.x, o.volume_min_mm.y, o.volume_min_mm.z}; },
          [](ReconstructorOptions& o, const py::object& v) { o.volume_min_mm = ToVec3Single(v, "volume_min_mm"); })
      .def_property(
          "volume_max_mm", [](const ReconstructorOptions& o) { return std::array<double, 3>{o.volume_max_mm.x, o.volume_max_mm.y, o.volume_max_mm.z}; },
          [](ReconstructorOptions& o, const py::object& v) { o.volume_max_mm = ToVec3Single(v, "volume_max_mm"); });

  py::class_<Reconstructor>(m, "Reconstructor", "Epipolar correspondence, ghost candidates and N-view triangulation.")
      .def(py::init<Rig, ReconstructorOptions>(), py::arg("rig"), py::arg("options") = ReconstructorOptions{})
      .def(
          "reconstruct",
          [](Reconstructor& reconstructor, const py::list& points_px, const py::object& uncertainty_px) {
            std::vector<std::vector<Vec2d>> points;
            for (const auto& item : points_px) points.push_back(ToVec2(item, "points_px[camera]"));
            std::vector<std::vector<double>> uncertainty;
            if (!uncertainty_px.is_none()) {
              for (const auto& item : uncertainty_px.cast<py::list>())
                uncertainty.push_back(py::cast<std::vector<double>>(py::array_t<double>::ensure(item).attr("ravel")().attr("tolist")()));
            }
            Reconstruction out;
            {
              py::gil_scoped_release release;
              reconstructor.Reconstruct(points, &out, {}, {}, uncertainty);
            }
            return ReconstructionToDict(out);
          },
          py::arg("points_px"), py::arg("uncertainty_px") = py::none(),
          "points_px: per camera an (N, 2) array of ideal (undistorted) pixels; uncertainty_px (optional): per camera\n"
          "each point's stated uncertainty (a split marker's), which widens its epipolar tolerance and lowers its weight. Returns a dict: positions (N, 3) mm,\n"
          "error_px, status (MARKER_CONFIRMED / MARKER_AMBIGUOUS / MARKER_PREDICTED: continued along one camera's ray), group, num_views, views.");

  m.def(
      "triangulate",
      [](const Rig& rig, const std::vector<size_t>& cameras, const py::object& undistorted_px) {
        const std::vector<Vec2d> pixels = ToVec2(undistorted_px, "undistorted_px");
        if (pixels.size() != cameras.size()) throw py::value_error("need one pixel per camera index");
        std::vector<Observation> observations;
        for (size_t i = 0; i < cameras.size(); ++i) {
          if (cameras[i] >= rig.size()) throw py::index_error("camera index out of range");
          observations.push_back({&rig[cameras[i]], pixels[i]});
        }
        const TriangulationResult t = Triangulate(observations);
        if (!t.ok) throw py::value_error("triangulation failed: degenerate rays or a point behind a camera");
        return py::make_tuple(py::array_t<double>(3, &t.point.x), t.rms_error_px);
      },
      py::arg("rig"), py::arg("cameras"), py::arg("undistorted_px"),
      "Triangulate one point from ideal pixels in the given cameras: (position (3,), rms_error_px).");
}

}  // namespace irmocap::bindings
