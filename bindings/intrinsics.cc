// Intrinsic calibration from board images (cpp/irmocap/calibrate/: calibration_board, board_renderer,
// intrinsics, image_files).
#include <string>

#include "common.h"
#include "irmocap/calibrate/board_renderer.h"
#include "irmocap/calibrate/calibration_board.h"
#include "irmocap/calibrate/image_files.h"
#include "irmocap/calibrate/intrinsics.h"
#include "irmocap/geometry/rigid3.h"

namespace irmocap::bindings {
namespace {

// A pose from Python: a (rotation (3, 3), translation (3,)) pair, as everywhere in the bindings.
Rigid3 PoseFromPair(const py::object& pose, const char* what) {
  if (!py::isinstance<py::sequence>(pose) || py::len(pose) != 2) {
    throw py::value_error(std::string(what) + " must be a (rotation (3, 3), translation (3,)) pair");
  }
  auto pair = pose.cast<py::sequence>();
  Rigid3 out{ArrayToMat(pair[0]), ToVec3Single(pair[1], "translation")};
  if (!IsRotation(out.rotation, 1e-6)) {
    throw py::value_error(std::string(what) + ": rotation must be a proper rotation matrix (orthonormal, det +1)");
  }
  return out;
}

py::array_t<uint8_t> ImageArray(const FrameBuffer& image) {
  py::array_t<uint8_t> out({image.height, image.width});
  std::copy(image.pixels.begin(), image.pixels.end(), out.mutable_data());
  return out;
}

}  // namespace

void BindIntrinsics(py::module_& m) {
  py::class_<CalibrationBoard>(m, "CalibrationBoard",
                               "A printed chessboard: inner corners per row and column, square size in mm.\n"
                               "Board frame: origin at the first inner corner, x along a row, y along a column.")
      .def(py::init([](int inner_corners_x, int inner_corners_y, double square_mm) {
             CalibrationBoard board{inner_corners_x, inner_corners_y, square_mm};
             board.Check();
             return board;
           }),
           py::arg("inner_corners_x") = 9, py::arg("inner_corners_y") = 6, py::arg("square_mm") = 25.0)
      .def_readwrite("inner_corners_x", &CalibrationBoard::inner_corners_x)
      .def_readwrite("inner_corners_y", &CalibrationBoard::inner_corners_y)
      .def_readwrite("square_mm", &CalibrationBoard::square_mm)
      .def_property_readonly("num_corners", &CalibrationBoard::NumCorners)
      .def("corners_in_board", [](const CalibrationBoard& b) { return ToArray(b.CornersInBoard()); },
           "(N, 3) inner corners in the board frame (mm, z = 0), row by row as the detector returns them")
      .def("__repr__", [](const CalibrationBoard& b) {
        return "CalibrationBoard(" + std::to_string(b.inner_corners_x) + " x " + std::to_string(b.inner_corners_y) +
               " inner corners, square_mm=" + std::to_string(b.square_mm) + ")";
      });

  py::class_<BoardRenderOptions>(m, "BoardRenderOptions", "Simulated board images: anti-aliasing, margin, grey levels, blur, noise.")
      .def(py::init([](py::kwargs kwargs) {
        auto o = OptionsFromKwargs<BoardRenderOptions>(kwargs, "BoardRenderOptions");
        o.Check();
        return o;
      }))
      .def_readwrite("samples_per_axis", &BoardRenderOptions::samples_per_axis)
      .def_readwrite("margin_mm", &BoardRenderOptions::margin_mm)
      .def_readwrite("black_level", &BoardRenderOptions::black_level)
      .def_readwrite("white_level", &BoardRenderOptions::white_level)
      .def_readwrite("background_level", &BoardRenderOptions::background_level)
      .def_readwrite("blur_sigma_px", &BoardRenderOptions::blur_sigma_px)
      .def_readwrite("noise_sigma", &BoardRenderOptions::noise_sigma)
      .def_readwrite("seed", &BoardRenderOptions::seed);

  m.def(
      "render_board_image",
      [](const CameraModel& camera_model, const py::object& cam_from_board, const CalibrationBoard& board,
         const py::kwargs& options) {
        const BoardRenderOptions o = OptionsFromKwargs<BoardRenderOptions>(options, "BoardRenderOptions");
        const Rigid3 pose = PoseFromPair(cam_from_board, "cam_from_board");
        FrameBuffer image;
        {
          py::gil_scoped_release release;
          image = RenderBoardImage(camera_model, pose, board, o);
        }
        return ImageArray(image);
      },
      py::arg("camera_model"), py::arg("cam_from_board"), py::arg("board"),
      "The board seen through `camera_model` (with its distortion) at cam_from_board = (rotation (3, 3),\n"
      "translation (3,) mm): a (H, W) uint8 image. Keyword options as in BoardRenderOptions\n"
      "(samples_per_axis, margin_mm, black_level, white_level, background_level, blur_sigma_px,\n"
      "noise_sigma, seed). Deterministic for a seed.");

  py::enum_<BoardDetector>(m, "BoardDetector")
      .value("CLASSIC", BoardDetector::kClassic, "cv::findChessboardCorners + cv::cornerSubPix (default)")
      .value("SECTOR_BASED", BoardDetector::kSectorBased, "cv::findChessboardCornersSB");

  py::enum_<ViewStatus>(m, "ViewStatus")
      .value("USED", ViewStatus::kUsed)
      .value("NOT_FOUND", ViewStatus::kNotFound)
      .value("BLURRED", ViewStatus::kBlurred)
      .value("TOO_SMALL", ViewStatus::kTooSmall)
      .value("DUPLICATE", ViewStatus::kDuplicate)
      .value("OUTLIER", ViewStatus::kOutlier)
      .value("WRONG_SIZE", ViewStatus::kWrongSize);

  py::class_<IntrinsicsOptions>(m, "IntrinsicsOptions", "Detector, fixed distortion terms and view rejection limits.")
      .def(py::init([](py::kwargs kwargs) {
        auto o = OptionsFromKwargs<IntrinsicsOptions>(kwargs, "IntrinsicsOptions");
        o.Check();
        return o;
      }))
      .def_readwrite("detector", &IntrinsicsOptions::detector)
      .def_readwrite("fix_k3", &IntrinsicsOptions::fix_k3)
      .def_readwrite("fix_tangential", &IntrinsicsOptions::fix_tangential)
      .def_readwrite("refinement_passes", &IntrinsicsOptions::refinement_passes,
                     "corner re-detections in rectified board views, each followed by a calibration (0 = off)")
      .def_readwrite("max_edge_width_px", &IntrinsicsOptions::max_edge_width_px,
                     "blurred above this mean black-to-white edge width (px)")
      .def_readwrite("min_board_area_fraction", &IntrinsicsOptions::min_board_area_fraction)
      .def_readwrite("duplicate_corner_px", &IntrinsicsOptions::duplicate_corner_px)
      .def_readwrite("outlier_factor", &IntrinsicsOptions::outlier_factor)
      .def_readwrite("outlier_min_rms_px", &IntrinsicsOptions::outlier_min_rms_px)
      .def_readwrite("min_views", &IntrinsicsOptions::min_views)
      .def_readwrite("min_tilt_deg", &IntrinsicsOptions::min_tilt_deg)
      .def_readwrite("min_coverage", &IntrinsicsOptions::min_coverage);

  py::class_<IntrinsicsView>(m, "IntrinsicsView", "What became of one calibration image.")
      .def_readonly("status", &IntrinsicsView::status)
      .def_readonly("reason", &IntrinsicsView::reason, "why the view is not used and what to do ('' when used)")
      .def_readonly("found", &IntrinsicsView::found)
      .def_property_readonly("corners_px", [](const IntrinsicsView& v) { return ToArray(v.corners_px); },
                             "(N, 2) detected corners, board order (empty if not found)")
      .def_readonly("edge_width_px", &IntrinsicsView::edge_width_px)
      .def_readonly("area_fraction", &IntrinsicsView::area_fraction)
      .def_readonly("rms_px", &IntrinsicsView::rms_px)
      .def_property_readonly("cam_from_board", [](const IntrinsicsView& v) { return PoseTuple(v.cam_from_board); },
                             "(rotation (3, 3), translation (3,) mm)")
      .def_readonly("tilt_deg", &IntrinsicsView::tilt_deg)
      .def("__repr__", [](const IntrinsicsView& v) {
        return std::string("IntrinsicsView(") + ToString(v.status) + (v.reason.empty() ? "" : ": " + v.reason) + ")";
      });

  py::class_<IntrinsicsResult>(m, "IntrinsicsResult", "A camera's intrinsics with per-image and total reprojection error.")
      .def_readonly("ok", &IntrinsicsResult::ok)
      .def_readonly("camera_model", &IntrinsicsResult::camera_model)
      .def_readonly("rms_px", &IntrinsicsResult::rms_px)
      .def_readonly("num_used_views", &IntrinsicsResult::num_used_views)
      .def_readonly("views", &IntrinsicsResult::views)
      .def_readonly("errors", &IntrinsicsResult::errors)
      .def_readonly("warnings", &IntrinsicsResult::warnings)
      .def("summary", &IntrinsicsResult::Summary)
      .def("__repr__", [](const IntrinsicsResult& r) {
        return "IntrinsicsResult(ok=" + std::string(r.ok ? "True" : "False") + ", " + std::to_string(r.num_used_views) +
               " of " + std::to_string(r.views.size()) + " views, rms_px=" + std::to_string(r.rms_px) + ")";
      });

  m.def(
      "calibrate_intrinsics",
      [](const py::sequence& images, const CalibrationBoard& board, const py::kwargs& options) {
        const IntrinsicsOptions o = OptionsFromKwargs<IntrinsicsOptions>(options, "IntrinsicsOptions");
        std::vector<py::array> arrays;  // keep the pixels alive while the GIL is released
        std::vector<ImageView> views;
        for (size_t i = 0; i < py::len(images); ++i) {
          py::object item = images[i];
          auto array = py::array::ensure(item);
          if (!array || array.ndim() != 2 || !array.dtype().is(py::dtype::of<uint8_t>())) {
            throw py::value_error("images[" + std::to_string(i) + "] must be a 2-D uint8 array (grey, H x W), got " +
                                  (array ? std::string(py::str(array.dtype())) + " with " + std::to_string(array.ndim()) + " dims"
                                         : std::string(py::str(py::type::of(item)))));
          }
          auto contiguous = py::array_t<uint8_t, py::array::c_style>::ensure(array);
          views.push_back(ImageView{contiguous.data(), static_cast<int>(contiguous.shape(1)),
                                    static_cast<int>(contiguous.shape(0)), static_cast<int>(contiguous.shape(1))});
          arrays.push_back(std::move(contiguous));
        }
        py::gil_scoped_release release;
        return CalibrateIntrinsics(views, board, o);
      },
      py::arg("images"), py::arg("board"),
      "Calibrate one camera from (H, W) uint8 images of `board`. Keyword options as in IntrinsicsOptions.\n"
      "Returns an IntrinsicsResult: ok, camera_model, rms_px, views (status, reason, rms_px per image),\n"
      "errors and warnings in words. Bad options raise ValueError.");

  m.def("list_image_files", &ListImageFiles, py::arg("folder"),
        "The image files of a folder (.png .jpg .bmp .tif .pgm), sorted; FileError if none.");
  m.def(
      "read_grey_images",
      [](const std::vector<std::filesystem::path>& paths) {
        std::vector<FrameBuffer> images;
        {
          py::gil_scoped_release release;
          images = ReadGreyImages(paths);
        }
        py::list out;
        for (const FrameBuffer& image : images) out.append(ImageArray(image));
        return out;
      },
      py::arg("paths"), "Read image files as (H, W) uint8 grey arrays; FileError names a missing or unreadable file.");
  m.def(
      "write_grey_image",
      [](const std::filesystem::path& path, const py::array_t<uint8_t, py::array::c_style>& image) {
        if (image.ndim() != 2) throw py::value_error("image must be a 2-D uint8 array (grey, H x W)");
        WriteGreyImage(path, ImageView{image.data(), static_cast<int>(image.shape(1)), static_cast<int>(image.shape(0)),
                                       static_cast<int>(image.shape(1))});
      },
      py::arg("path"), py::arg("image"), "Write a (H, W) uint8 image (format from the extension, e.g. .png).");
  m.def(
      "encode_grey_image",
      [](const py::array_t<uint8_t, py::array::c_style>& image, const std::string& format, int quality) {
        if (image.ndim() != 2) throw py::value_error("image must be a 2-D uint8 array (grey, H x W)");
        const ImageView view{image.data(), static_cast<int>(image.shape(1)), static_cast<int>(image.shape(0)),
                             static_cast<int>(image.shape(1))};
        std::vector<uint8_t> bytes;
        {
          py::gil_scoped_release release;
          bytes = EncodeGreyImage(view, format, quality);
        }
        return py::bytes(reinterpret_cast<const char*>(bytes.data()), bytes.size());
      },
      py::arg("image"), py::arg("format") = ".jpg", py::arg("quality") = 80,
      "Encode a (H, W) uint8 image in memory as JPEG (quality 1-100) or PNG; returns the file's bytes.");
}

}  // namespace irmocap::bindings
