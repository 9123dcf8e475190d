#include <cmath>

#include "common.h"
#include "irmocap/source/session_writer.h"
#include "irmocap/source/synthetic.h"
#include "irmocap/camera/ring_rig.h"
#include "irmocap/camera/thesis_rig.h"

namespace irmocap::bindings {
namespace {

SyntheticScene SceneFromArrays(const py::object& positions_mm, double fps, const py::object& occluders,
                               std::vector<std::string> marker_names) {
  auto positions = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(positions_mm);
  if (!positions || positions.ndim() != 3 || positions.shape(2) != 3) {
    throw py::value_error("positions_mm must be a (frames, markers, 3) array in mm (NaN = absent)");
  }
  SyntheticScene scene;
  scene.fps = fps;
  scene.marker_names = std::move(marker_names);
  auto p = positions.unchecked<3>();
  scene.markers_in_world.resize(static_cast<size_t>(positions.shape(0)));
  for (py::ssize_t f = 0; f < positions.shape(0); ++f) {
    auto& frame = scene.markers_in_world[static_cast<size_t>(f)];
    for (py::ssize_t i = 0; i < positions.shape(1); ++i) frame.emplace_back(p(f, i, 0), p(f, i, 1), p(f, i, 2));
  }
  if (!occluders.is_none()) {
    auto caps = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(occluders);
    if (!caps || caps.ndim() != 3 || caps.shape(2) != 7 || caps.shape(0) != positions.shape(0)) {
      throw py::value_error("occluders must be a (frames, capsules, 7) array: p0 xyz, p1 xyz, radius_mm per capsule");
    }
    auto c = caps.unchecked<3>();
    scene.occluders.resize(static_cast<size_t>(caps.shape(0)));
    for (py::ssize_t f = 0; f < caps.shape(0); ++f) {
      for (py::ssize_t k = 0; k < caps.shape(1); ++k) {
        const double radius = c(f, k, 6);
        if (!(radius > 0.0) || !std::isfinite(radius)) continue;
        scene.occluders[static_cast<size_t>(f)].push_back(
            {Vec3d(c(f, k, 0), c(f, k, 1), c(f, k, 2)), Vec3d(c(f, k, 3), c(f, k, 4), c(f, k, 5)), radius});
      }
    }
  }
  scene.Check();
  return scene;
}

}  // namespace

void BindSource(py::module_& m) {
  py::class_<SourceOptions>(m, "SourceOptions", "Frame pool and queue sizes of a source.")
      .def(py::init<>())
      .def_readwrite("pool_size", &SourceOptions::pool_size, "frame sets in the pool (bounds frames in flight)")
      .def_readwrite("queue_size", &SourceOptions::queue_size, "decoded frame sets waiting for the pipeline")
      .def_readwrite("paced", &SourceOptions::paced)
      .def_readwrite("speed", &SourceOptions::speed);

  py::class_<SyntheticOptions>(m, "SyntheticOptions", "Simulator settings (marker size, blur, noise, glints, drops; real-image effects: partial occlusion, motion blur, "
                                                   "saturation (marker_peak > 255), bloom, strobes, hot pixels, vignetting).")
      .def(py::init([](py::kwargs kwargs) {
        auto o = OptionsFromKwargs<SyntheticOptions>(kwargs, "SyntheticOptions");
        o.Check();
        return o;
      }))
      .def_readwrite("marker_diameter_mm", &SyntheticOptions::marker_diameter_mm)
      .def_readwrite("psf_sigma_px", &SyntheticOptions::psf_sigma_px)
      .def_readwrite("marker_peak", &SyntheticOptions::marker_peak)
      .def_readwrite("marker_peak_jitter", &SyntheticOptions::marker_peak_jitter)
      .def_readwrite("background_level", &SyntheticOptions::background_level)
      .def_readwrite("read_noise_sigma", &SyntheticOptions::read_noise_sigma)
      .def_readwrite("shot_noise_gain", &SyntheticOptions::shot_noise_gain)
      .def_readwrite("glints_per_camera", &SyntheticOptions::glints_per_camera)
      .def_readwrite("drop_probability", &SyntheticOptions::drop_probability)
      .def_readwrite("seed", &SyntheticOptions::seed)
      .def_readwrite("partial_occlusion", &SyntheticOptions::partial_occlusion,
                     "the body proxy hides the part of a disc behind it (crescents), not only whole markers")
      .def_readwrite("exposure_s", &SyntheticOptions::exposure_s, "motion blur over the exposure (IR mocap: 0.00025-0.001)")
      .def_readwrite("bloom_fraction", &SyntheticOptions::bloom_fraction, "halo around every blob, fraction of its peak (~0.1)")
      .def_readwrite("bloom_sigma_px", &SyntheticOptions::bloom_sigma_px)
      .def_readwrite("strobes_per_camera", &SyntheticOptions::strobes_per_camera, "other cameras' strobe rings in view")
      .def_readwrite("hot_pixels_per_camera", &SyntheticOptions::hot_pixels_per_camera)
      .def_readwrite("vignetting", &SyntheticOptions::vignetting, "brightness lost at the image corners (~0.3)");

  m.def(
      "thesis_rig",
      [](int num_cameras, double focal_px, double baseline_mm, double distance_mm, double height_mm,
         const py::object& target_mm, int width, int height, std::array<double, 5> distortion) {
        ThesisRigOptions o;
        o.focal_px = focal_px;
        o.baseline_mm = baseline_mm;
        o.distance_mm = distance_mm;
        o.height_mm = height_mm;
        o.target_mm = ToVec3Single(target_mm, "target_mm");
        o.width = width;
        o.height = height;
        o.distortion = distortion;
        return ThesisRig(num_cameras, o);
      },
      py::arg("num_cameras") = 2, py::kw_only(), py::arg("focal_px") = 620.0, py::arg("baseline_mm") = 1600.0,
      py::arg("distance_mm") = 3500.0, py::arg("height_mm") = 1300.0,
      py::arg("target_mm") = std::array<double, 3>{0.0, 0.0, 1000.0}, py::arg("width") = 640, py::arg("height") = 480,
      py::arg("distortion") = std::array<double, 5>{},
      "VGA cameras in front of the volume (world Z up), facing -X towards target_mm. Two cameras give the\n"
      "thesis' layout: nearly parallel, side by side baseline_mm apart, the actor facing them. More\n"
      "cameras spread over a 3 m wide arc at two heights.");

  m.def(
      "ring_rig",
      [](int num_cameras, double radius_mm, double height_mm, const py::object& target_mm, double step_deg,
         double focal_px, int width, int height, std::array<double, 5> distortion) {
        RingRigOptions o;
        o.radius_mm = radius_mm;
        o.height_mm = height_mm;
        o.target_mm = ToVec3Single(target_mm, "target_mm");
        o.step_deg = step_deg;
        o.focal_px = focal_px;
        o.width = width;
        o.height = height;
        o.distortion = distortion;
        return RingRig(num_cameras, o);
      },
      py::arg("num_cameras") = 4, py::kw_only(), py::arg("radius_mm") = 2500.0, py::arg("height_mm") = 2200.0,
      py::arg("target_mm") = std::array<double, 3>{0.0, 0.0, 1000.0}, py::arg("step_deg") = 0.0,
      py::arg("focal_px") = 620.0, py::arg("width") = 640, py::arg("height") = 480,
      py::arg("distortion") = std::array<double, 5>{},
      "A studio rig: cameras on a ring of radius_mm around target_mm, mounted at height_mm and looking at it\n"
      "(step_deg apart; 0 = evenly round the circle, two cameras 90 degrees apart).");

  m.def(
      "render_session",
      [](const std::filesystem::path& folder, const Rig& rig, const py::object& positions_mm, double fps,
         const SyntheticOptions& options, const py::object& occluders, std::vector<std::string> marker_names,
         const std::string& storage, bool overwrite, const std::optional<Rig>& moved_rig, size_t moved_from_frame) {
        SyntheticScene scene = SceneFromArrays(positions_mm, fps, occluders, std::move(marker_names));
        SessionWriterOptions writer;
        if (storage == "png") {
          writer.storage = ImageStorage::kPng;
        } else if (storage == "ffv1") {
          writer.storage = ImageStorage::kFfv1;
        } else {
          throw py::value_error("storage must be 'png' or 'ffv1', got '" + storage + "'");
        }
        writer.overwrite = overwrite;
        if (moved_rig && moved_rig->Names() != rig.Names())
          throw py::value_error("moved_rig must have the same cameras as rig, in the same order");
        py::gil_scoped_release release;
        WriteSyntheticSession(folder, rig, scene, options, writer, moved_rig ? *moved_rig : rig,
                              moved_rig ? moved_from_frame : scene.markers_in_world.size());
      },
      py::arg("folder"), py::arg("rig"), py::arg("positions_mm"), py::arg("fps"),
      py::arg("options") = SyntheticOptions{}, py::arg("occluders") = py::none(),
      py::arg("marker_names") = std::vector<std::string>{}, py::arg("storage") = "png", py::arg("overwrite") = false,
      py::arg("moved_rig") = py::none(), py::arg("moved_from_frame") = 0,
      "Render a recorded session folder with the simulator, with ground truth in <folder>/truth/.\n"
      "positions_mm: (frames, markers, 3), NaN = absent. occluders: (frames, capsules, 7) body proxy.\n"
      "moved_rig: the frames from moved_from_frame on are rendered with it (a camera bumped mid-take);\n"
      "rig.toml stays `rig`.");

  m.def(
      "render_frame",
      [](const Rig& rig, const py::object& markers_mm, const SyntheticOptions& options, uint64_t frame_index,
         const py::object& occluders) {
        SyntheticRenderer renderer(rig, options);
        std::vector<FrameBuffer> images;
        std::vector<FrameBuffer*> targets;
        for (const Camera& c : rig.cameras()) images.emplace_back(c.model.width, c.model.height);
        for (auto& image : images) targets.push_back(&image);
        const std::vector<Vec3d> markers = ToVec3(markers_mm, "markers_mm");
        std::vector<Capsule> capsules;
        if (!occluders.is_none()) {
          auto caps = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(occluders);
          if (!caps || caps.ndim() != 2 || caps.shape(1) != 7) throw py::value_error("occluders must be (K, 7)");
          auto c = caps.unchecked<2>();
          for (py::ssize_t k = 0; k < caps.shape(0); ++k)
            capsules.push_back({Vec3d(c(k, 0), c(k, 1), c(k, 2)), Vec3d(c(k, 3), c(k, 4), c(k, 5)), c(k, 6)});
        }
        std::vector<std::vector<BlobTruth>> truth;
        {
          py::gil_scoped_release release;
          renderer.Render(frame_index, markers, capsules, targets, &truth);
        }
        py::list out_images, out_truth;
        for (size_t c = 0; c < images.size(); ++c) {
          py::array_t<uint8_t> image({images[c].height, images[c].width});
          std::copy(images[c].pixels.begin(), images[c].pixels.end(), image.mutable_data());
          out_images.append(image);
          const auto n = static_cast<py::ssize_t>(truth[c].size());
          py::array_t<int> marker(n), state(n), nearest(n);
          py::array_t<double> pixel({n, py::ssize_t{2}}), radius(n), depth(n), gap(n);
          for (py::ssize_t i = 0; i < n; ++i) {
            const BlobTruth& t = truth[c][static_cast<size_t>(i)];
            marker.mutable_at(i) = t.marker;
            state.mutable_at(i) = static_cast<int>(t.state);
            nearest.mutable_at(i) = t.nearest_marker;
            pixel.mutable_at(i, 0) = t.pixel.x;
            pixel.mutable_at(i, 1) = t.pixel.y;
            radius.mutable_at(i) = t.radius_px;
            depth.mutable_at(i) = t.depth_mm;
            gap.mutable_at(i) = t.min_gap_px;
          }
          py::dict d;
          d["marker"] = marker;
          d["pixel"] = pixel;
          d["radius_px"] = radius;
          d["depth_mm"] = depth;
          d["state"] = state;
          d["min_gap_px"] = gap;
          d["nearest_marker"] = nearest;
          out_truth.append(d);
        }
        return py::make_tuple(out_images, out_truth);
      },
      py::arg("rig"), py::arg("markers_mm"), py::arg("options") = SyntheticOptions{}, py::arg("frame_index") = 0,
      py::arg("occluders") = py::none(),
      "Render one frame: (list of (H, W) uint8 images, list of per-camera truth dicts).\n"
      "truth state codes: 0 visible, 1 occluded_by_body, 2 hidden_by_marker, 3 dropped, 4 outside_image, 5 absent.");
}

}  // namespace irmocap::bindings
