#pragma once
// Shared helpers for the per-layer binding files (bindings/<layer>.cc).
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstring>
#include <memory>
#include <vector>

#include "irmocap/camera/image_mask.h"
#include "irmocap/geometry/rigid3.h"
#include "irmocap/geometry/types.h"
#include "irmocap/track/rigid_model.h"

namespace irmocap::bindings {

namespace py = pybind11;

// Sets the Python error `type` with a C++ message: messages quote what a file held, which need
// not be UTF-8 (pybind11's own translation would raise UnicodeDecodeError instead); invalid bytes
// become U+FFFD.
inline void SetErrorReplacingInvalidUtf8(PyObject* type, const char* what) {
  PyObject* message = PyUnicode_DecodeUTF8(what, static_cast<Py_ssize_t>(std::strlen(what)), "replace");
  if (message == nullptr) {  // cannot happen with "replace" short of memory
    PyErr_SetString(type, "(a C++ error whose message could not be decoded)");
    return;
  }
  PyErr_SetObject(type, message);
  Py_DECREF(message);
}


void BindCamera(py::module_& m);
void BindSource(py::module_& m);
void BindAravis(py::module_& m);  // source: live Aravis cameras (source_aravis.cc)
void BindDetect(py::module_& m);
void BindReconstruct(py::module_& m);
void BindIntrinsics(py::module_& m);  // calibrate: board images and intrinsics (intrinsics.cc)
void BindTrack(py::module_& m);
void BindSkeleton(py::module_& m);
void BindMarkerSet(py::module_& m);  // skeleton: marker sets, labelled statics (marker_set.cc)
void BindEngine(py::module_& m);
void BindRecord(py::module_& m);  // engine: irmocap.Recording (record.cc)
void BindDds(py::module_& m);  // dds: camera nodes (dds.cc)
void BindIo(py::module_& m);
void BindCalibrate(py::module_& m);
void BindPoseRefinement(py::module_& m);  // calibrate: `calibrate refine` (calibrate_refine.cc)
void BindNet(py::module_& m);
void BindVmc(py::module_& m);
void BindNatNet(py::module_& m);
void BindVrpn(py::module_& m);

// (N, 2) / (N, 3) float64 arrays from and to vectors of GLM vectors.
inline py::array_t<double> ToArray(const std::vector<Vec2d>& points) {
  py::array_t<double> out({static_cast<py::ssize_t>(points.size()), py::ssize_t{2}});
  auto a = out.mutable_unchecked<2>();
  for (size_t i = 0; i < points.size(); ++i) {
    a(static_cast<py::ssize_t>(i), 0) = points[i].x;
    a(static_cast<py::ssize_t>(i), 1) = points[i].y;
  }
  return out;
}
inline py::array_t<double> ToArray(const std::vector<Vec3d>& points) {
  py::array_t<double> out({static_cast<py::ssize_t>(points.size()), py::ssize_t{3}});
  auto a = out.mutable_unchecked<2>();
  for (size_t i = 0; i < points.size(); ++i)
    for (int k = 0; k < 3; ++k) a(static_cast<py::ssize_t>(i), k) = points[i][k];
  return out;
}
inline std::vector<Vec2d> ToVec2(const py::handle& object, const char* what) {
  auto array = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!array || array.ndim() != 2 || (array.shape(1) != 2 && array.shape(0) != 0)) {
    throw py::value_error(std::string(what) + " must be an (N, 2) array of pixel coordinates");
  }
  std::vector<Vec2d> out(static_cast<size_t>(array.shape(0)));
  auto a = array.unchecked<2>();
  for (py::ssize_t i = 0; i < array.shape(0); ++i) out[static_cast<size_t>(i)] = Vec2d(a(i, 0), a(i, 1));
  return out;
}
inline std::vector<Vec3d> ToVec3(const py::handle& object, const char* what) {
  auto array = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!array || array.ndim() != 2 || (array.shape(1) != 3 && array.shape(0) != 0)) {
    throw py::value_error(std::string(what) + " must be an (N, 3) array of positions in mm");
  }
  std::vector<Vec3d> out(static_cast<size_t>(array.shape(0)));
  auto a = array.unchecked<2>();
  for (py::ssize_t i = 0; i < array.shape(0); ++i) out[static_cast<size_t>(i)] = Vec3d(a(i, 0), a(i, 1), a(i, 2));
  return out;
}
inline Vec3d ToVec3Single(const py::handle& object, const char* what) {
  auto array = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!array || array.size() != 3) throw py::value_error(std::string(what) + " must have 3 values");
  const double* d = array.data();
  return Vec3d(d[0], d[1], d[2]);
}
inline py::array_t<double> MatToArray(const Mat3d& m) {  // row-major numpy (3, 3)
  py::array_t<double> out({py::ssize_t{3}, py::ssize_t{3}});
  auto a = out.mutable_unchecked<2>();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) a(r, c) = m[c][r];
  return out;
}
inline Mat3d ArrayToMat(const py::handle& object) {
  auto array = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!array || array.ndim() != 2 || array.shape(0) != 3 || array.shape(1) != 3) {
    throw py::value_error("rotation must be a 3x3 array");
  }
  Mat3d m;
  auto a = array.unchecked<2>();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m[c][r] = a(r, c);
  return m;
}

// A mask for Python: (N, 4) int32 rows [x0, y0, x1, y1], inclusive pixel rectangles.
inline py::array_t<int32_t> MaskToArray(const ImageMask& mask) {
  py::array_t<int32_t> out({static_cast<py::ssize_t>(mask.size()), py::ssize_t{4}});
  auto a = out.mutable_unchecked<2>();
  for (size_t i = 0; i < mask.size(); ++i) {
    const MaskRect& r = mask.rects()[i];
    const auto row = static_cast<py::ssize_t>(i);
    a(row, 0) = r.x0, a(row, 1) = r.y0, a(row, 2) = r.x1, a(row, 3) = r.y1;
  }
  return out;
}
inline ImageMask ArrayToMask(const py::handle& object) {
  auto array = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!array || array.ndim() != 2 || (array.shape(1) != 4 && array.shape(0) != 0)) {
    throw py::value_error("a mask must be an (N, 4) array of pixel rectangles [x0, y0, x1, y1]");
  }
  if (static_cast<size_t>(array.shape(0)) > ImageMask::kMaxRects) {
    throw py::value_error("a mask has at most " + std::to_string(ImageMask::kMaxRects) + " rectangles");
  }
  std::vector<MaskRect> rects;
  auto a = array.unchecked<2>();
  for (py::ssize_t i = 0; i < array.shape(0); ++i) {
    for (int k = 0; k < 4; ++k)
      if (a(i, k) < 0 || a(i, k) > (1 << 20)) throw py::value_error("mask rectangle #" + std::to_string(i) + " has a coordinate out of range");
    rects.push_back({static_cast<int>(a(i, 0)), static_cast<int>(a(i, 1)), static_cast<int>(a(i, 2)), static_cast<int>(a(i, 3))});
  }
  return ImageMask(std::move(rects));
}

// A pose for Python: (rotation (3, 3) row-major, translation (3,) mm).
inline py::tuple PoseTuple(const Rigid3& pose) {
  return py::make_tuple(MatToArray(pose.rotation), py::array_t<double>(3, &pose.translation.x));
}

// {model name: {found, rotation, translation, position_mm, rms_mm, num_matched, point_of_marker,
// marker_in_world}} for one frame's matches (defined in track.cc).
py::dict MatchesToDict(const std::vector<RigidModel>& models, const std::vector<ModelMatch>& matches);

// Options structs from keyword arguments: Options(threshold=30, ...). Unknown names are a
// TypeError naming the option (a typo must not pass silently).
template <typename Options>
Options OptionsFromKwargs(const py::kwargs& kwargs, const char* type_name) {
  Options options;
  py::object self = py::cast(options);
  for (auto item : kwargs) {
    if (!py::hasattr(self, item.first)) {
      throw py::type_error(std::string(type_name) + " has no option '" + item.first.cast<std::string>() + "'");
    }
    py::setattr(self, item.first, item.second);
  }
  return self.cast<Options>();
}

// A Python object that may be released from any thread: its last reference is dropped
// with the GIL held.
inline std::shared_ptr<py::object> GilSafe(py::object object) {
  return std::shared_ptr<py::object>(new py::object(std::move(object)), [](py::object* o) {
    py::gil_scoped_acquire gil;
    delete o;
  });
}

}  // namespace irmocap::bindings
