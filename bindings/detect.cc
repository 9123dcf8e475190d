#include "common.h"
#include "irmocap/detect/blob_detector.h"
#include "irmocap/detect/image_filter.h"
#include "irmocap/detect/static_mask.h"

namespace irmocap::bindings {

// Columns of a per-camera 2D marker list, as numpy arrays.
py::dict Markers2DToDict(const std::vector<Marker2D>& markers) {
  const auto n = static_cast<py::ssize_t>(markers.size());
  py::array_t<double> pixel({n, py::ssize_t{2}}), undistorted({n, py::ssize_t{2}}), area(n), roundness(n), flux(n);
  py::array_t<bool> merged(n), split(n), truncated(n);
  py::array_t<double> uncertainty(n), cut_shift({n, py::ssize_t{2}});
  py::array_t<uint8_t> peak(n);
  for (py::ssize_t i = 0; i < n; ++i) {
    const Marker2D& m = markers[static_cast<size_t>(i)];
    pixel.mutable_at(i, 0) = m.pixel.x;
    pixel.mutable_at(i, 1) = m.pixel.y;
    undistorted.mutable_at(i, 0) = m.undistorted.x;
    undistorted.mutable_at(i, 1) = m.undistorted.y;
    area.mutable_at(i) = m.area_px;
    roundness.mutable_at(i) = m.roundness;
    flux.mutable_at(i) = m.flux;
    merged.mutable_at(i) = m.merged;
    split.mutable_at(i) = m.split;
    truncated.mutable_at(i) = m.truncated;
    uncertainty.mutable_at(i) = m.uncertainty_px;
    cut_shift.mutable_at(i, 0) = m.cut_shift_px.x;
    cut_shift.mutable_at(i, 1) = m.cut_shift_px.y;
    peak.mutable_at(i) = m.peak;
  }
  py::dict d;
  d["pixel"] = pixel;
  d["undistorted"] = undistorted;
  d["area_px"] = area;
  d["roundness"] = roundness;
  d["flux"] = flux;
  d["merged"] = merged;
  d["split"] = split;
  d["truncated"] = truncated;
  d["uncertainty_px"] = uncertainty;
  d["cut_shift_px"] = cut_shift;
  d["peak"] = peak;
  return d;
}

namespace {

ImageView ViewOf(const py::array_t<uint8_t, py::array::c_style>& image) {
  if (image.ndim() != 2) throw py::value_error("image must be a 2-D uint8 array (grey, H x W)");
  return ImageView{image.data(), static_cast<int>(image.shape(1)), static_cast<int>(image.shape(0)),
                   static_cast<int>(image.shape(1))};
}

}  // namespace

void BindDetect(py::module_& m) {
  py::class_<BlobDetectorOptions>(m, "BlobDetectorOptions", "Threshold, area and shape limits of the blob detector.")
      .def(py::init([](py::kwargs kwargs) {
        auto o = OptionsFromKwargs<BlobDetectorOptions>(kwargs, "BlobDetectorOptions");
        o.Check();
        return o;
      }))
      .def_readwrite("threshold", &BlobDetectorOptions::threshold)
      .def_readwrite("min_area_px", &BlobDetectorOptions::min_area_px)
      .def_readwrite("max_area_px", &BlobDetectorOptions::max_area_px)
      .def_readwrite("min_roundness", &BlobDetectorOptions::min_roundness)
      .def_readwrite("merged_roundness", &BlobDetectorOptions::merged_roundness)
      .def_readwrite("min_merged_area_px", &BlobDetectorOptions::min_merged_area_px)
      .def_readwrite("max_blobs", &BlobDetectorOptions::max_blobs)
      .def_readwrite("split_merged", &BlobDetectorOptions::split_merged,
                     "take merged blobs apart into their markers (flagged split)")
      .def_readwrite("max_markers_per_blob", &BlobDetectorOptions::max_markers_per_blob)
      .def_readwrite("crescents", &BlobDetectorOptions::crescents,
                     "a merged blob may be one marker partly behind a limb (off: touching markers look the same)");

  py::class_<BlobDetector>(m, "BlobDetector", "One-pass blob detector with intensity-weighted sub-pixel centroids.")
      .def(py::init<BlobDetectorOptions>(), py::arg("options") = BlobDetectorOptions{})
      .def(
          "detect",
          [](BlobDetector& detector, const py::array_t<uint8_t, py::array::c_style>& image, const CameraModel* camera) {
            const ImageView view = ViewOf(image);
            std::vector<Marker2D> markers;
            {
              py::gil_scoped_release release;
              detector.Detect(view, camera, &markers);
            }
            return Markers2DToDict(markers);
          },
          py::arg("image"), py::arg("camera") = nullptr,
          "Detect blobs in a (H, W) uint8 image. Returns a dict of arrays: pixel (N, 2), undistorted (N, 2),\n"
          "area_px, roundness, flux, peak, merged (bool: not split, no marker's position), split (bool: one marker\n"
          "of a blob of touching markers), truncated (bool: cut by the image edge), uncertainty_px, cut_shift_px (N, 2: of a merged\n"
          "blob that may be one cut disc, its centre is pixel +/- it; else 0). With `camera`, `undistorted` has distortion removed.")
      .def_property_readonly("options", &BlobDetector::options)
      .def_property(
          "mask", [](const BlobDetector& d) { return MaskToArray(d.mask()); },
          [](BlobDetector& d, const py::object& rects) { d.set_mask(ArrayToMask(rects)); },
          "pixels to ignore: (N, 4) rectangles [x0, y0, x1, y1] (Camera.mask); a blob beside them is centred on its whole disc")
      .def_property_readonly("stats", [](const BlobDetector& d) {
        const BlobDetectorStats& s = d.stats();
        py::dict out;
        out["frames"] = s.frames;
        out["rejected_area"] = s.rejected_area;
        out["rejected_shape"] = s.rejected_shape;
        out["merged"] = s.merged;
        out["split_blobs"] = s.split_blobs;
        out["split_markers"] = s.split_markers;
        out["slivers"] = s.slivers;
        out["truncated"] = s.truncated;
        out["uncentred"] = s.uncentred;
        out["beside_mask"] = s.beside_mask;
        out["clipped_frames"] = s.clipped_frames;
        return out;
      }, "counts since construction: frames, rejected_area, rejected_shape, merged, split_blobs, split_markers, slivers, truncated, uncentred, beside_mask, clipped_frames");

  py::class_<StaticMaskOptions>(m, "StaticMaskOptions", "How static bright regions are learnt from the empty volume.")
      .def(py::init([](py::kwargs kwargs) {
        auto o = OptionsFromKwargs<StaticMaskOptions>(kwargs, "StaticMaskOptions");
        o.Check();
        return o;
      }))
      .def_readwrite("threshold", &StaticMaskOptions::threshold, "the detector's threshold (grey level)")
      .def_readwrite("min_bright_fraction", &StaticMaskOptions::min_bright_fraction,
                     "a pixel bright in at least this fraction of the frames is static")
      .def_readwrite("margin_px", &StaticMaskOptions::margin_px, "static pixels grown by this many pixels")
      .def_readwrite("max_wander_px", &StaticMaskOptions::max_wander_px,
                     "a spot whose centre moves more than this is a marker held still: not masked")
      .def_readwrite("band_rows", &StaticMaskOptions::band_rows, "rows per masking rectangle");

  py::class_<StaticMaskResult>(m, "StaticMaskResult", "One camera's learnt mask and what it was learnt from.")
      .def_property_readonly("mask", [](const StaticMaskResult& r) { return MaskToArray(r.mask); },
                             "(N, 4) int32 rectangles [x0, y0, x1, y1]")
      .def_readonly("masked_pixels", &StaticMaskResult::masked_pixels)
      .def_readonly("frames", &StaticMaskResult::frames)
      .def_readonly("static_regions", &StaticMaskResult::static_regions)
      .def_readonly("moving_spots", &StaticMaskResult::moving_spots,
                    "spots bright in most frames whose centre wanders (markers held still): not masked")
      .def_property_readonly("empty", [](const StaticMaskResult& r) {
        py::array_t<bool> out(static_cast<py::ssize_t>(r.empty.size()));
        for (size_t i = 0; i < r.empty.size(); ++i) out.mutable_at(static_cast<py::ssize_t>(i)) = r.empty[i] != 0;
        return out;
      }, "per frame: every blob in it lies in a masked region (empty for a session's cameras)")
      .def_property_readonly("empty_frames", &StaticMaskResult::EmptyFrames);

  py::class_<StaticMaskLearner>(m, "StaticMaskLearner", "Learns one camera's static bright regions from frames of the empty volume.")
      .def(py::init<int, int, StaticMaskOptions>(), py::arg("width"), py::arg("height"),
           py::arg("options") = StaticMaskOptions{})
      .def(
          "add",
          [](StaticMaskLearner& learner, const py::array_t<uint8_t, py::array::c_style>& image) {
            const ImageView view = ViewOf(image);
            py::gil_scoped_release release;
            learner.Add(view);
          },
          py::arg("image"), "Count one (H, W) uint8 frame.")
      .def_property_readonly("frames", &StaticMaskLearner::frames)
      .def("finish", &StaticMaskLearner::Finish, py::call_guard<py::gil_scoped_release>(), "The mask learnt so far.");

  py::class_<ImageFilterOptions>(m, "ImageFilterOptions", "Background suppression and contrast of the image filter.")
      .def(py::init([](py::kwargs kwargs) {
        auto o = OptionsFromKwargs<ImageFilterOptions>(kwargs, "ImageFilterOptions");
        o.Check();
        return o;
      }))
      .def_readwrite("background_strength", &ImageFilterOptions::background_strength)
      .def_readwrite("offset", &ImageFilterOptions::offset)
      .def_readwrite("gain", &ImageFilterOptions::gain)
      .def_readwrite("background_dilate_px", &ImageFilterOptions::background_dilate_px);
}

}  // namespace irmocap::bindings
