#include "common.h"
#include "irmocap/detect/blob_detector.h"
#include "irmocap/detect/image_filter.h"

namespace irmocap::bindings {

// Columns of a per-camera 2D marker list, as numpy arrays.
py::dict Markers2DToDict(const std::vector<Marker2D>& markers) {
  const auto n = static_cast<py::ssize_t>(markers.size());
  py::array_t<double> pixel({n, py::ssize_t{2}}), undistorted({n, py::ssize_t{2}}), area(n), roundness(n), flux(n);
  py::array_t<bool> merged(n), split(n), truncated(n);
  py::array_t<double> uncertainty(n);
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
          "of a blob of touching markers), truncated (bool: cut by the image edge), uncertainty_px. With `camera`, `undistorted` has distortion removed.")
      .def_property_readonly("options", &BlobDetector::options);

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
