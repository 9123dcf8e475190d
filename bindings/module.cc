// PYBIND11_MODULE(_core): one Bind<Layer>() per layer, mirroring cpp/irmocap/<layer>/.
#include "common.h"
#include "irmocap/util/build_features.h"
#include "irmocap/util/check.h"
#include "irmocap/version.h"

#include <new>
#include <stdexcept>

namespace py = pybind11;
using irmocap::bindings::SetErrorReplacingInvalidUtf8;

PYBIND11_MODULE(_core, m) {
  m.doc() = "irmocap engine (C++): cameras, sources, detection, reconstruction, pipeline";
  m.attr("__version__") = IRMOCAP_VERSION_STRING;
  m.def(
      "build_features",
      [] {
        py::dict out;
        for (const irmocap::BuildFeature& f : irmocap::BuildFeatures()) {
          py::dict d;
          d["enabled"] = f.enabled;
          d["description"] = f.description;
          out[py::str(f.name)] = d;
        }
        return out;
      },
      "the optional engines of this build: {'aravis' | 'dds' | 'libdeflate': {'enabled': bool, 'description': str}}\n"
      "(chosen at configure time, IRMOCAP_WITH_<NAME>; `irmocap --version` prints them)");
  // The standard exceptions as pybind11 maps them, with the message decoded leniently. Registered
  // first, so tried after every specific translator (those registered later come first).
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const py::error_already_set&) {
      throw;  // a Python error already: pybind11 restores it
    } catch (const py::builtin_exception&) {
      throw;  // py::value_error and friends: pybind11 sets them
    } catch (const std::bad_alloc& e) {
      SetErrorReplacingInvalidUtf8(PyExc_MemoryError, e.what());
    } catch (const std::domain_error& e) {
      SetErrorReplacingInvalidUtf8(PyExc_ValueError, e.what());
    } catch (const std::invalid_argument& e) {
      SetErrorReplacingInvalidUtf8(PyExc_ValueError, e.what());
    } catch (const std::length_error& e) {
      SetErrorReplacingInvalidUtf8(PyExc_ValueError, e.what());
    } catch (const std::out_of_range& e) {
      SetErrorReplacingInvalidUtf8(PyExc_IndexError, e.what());
    } catch (const std::range_error& e) {
      SetErrorReplacingInvalidUtf8(PyExc_ValueError, e.what());
    } catch (const std::overflow_error& e) {
      SetErrorReplacingInvalidUtf8(PyExc_OverflowError, e.what());
    } catch (const std::exception& e) {
      SetErrorReplacingInvalidUtf8(PyExc_RuntimeError, e.what());
    }
  });
  // A file that cannot be used (missing, malformed, inconsistent): a ValueError subclass.
  static py::exception<irmocap::FileError> file_error(m, "FileError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const irmocap::FileError& e) {
      SetErrorReplacingInvalidUtf8(file_error.ptr(), e.what());
    }
  });
  irmocap::bindings::BindCamera(m);
  irmocap::bindings::BindSource(m);
  irmocap::bindings::BindAravis(m);
  irmocap::bindings::BindDetect(m);
  irmocap::bindings::BindReconstruct(m);
  irmocap::bindings::BindTrack(m);
  irmocap::bindings::BindSkeleton(m);
  irmocap::bindings::BindMarkerSet(m);
  irmocap::bindings::BindEngine(m);
  irmocap::bindings::BindRecord(m);
  irmocap::bindings::BindDds(m);
  irmocap::bindings::BindIo(m);
  irmocap::bindings::BindCalibrate(m);
  irmocap::bindings::BindPoseRefinement(m);
  irmocap::bindings::BindIntrinsics(m);
  irmocap::bindings::BindNet(m);
  irmocap::bindings::BindVmc(m);
  irmocap::bindings::BindNatNet(m);
  irmocap::bindings::BindVrpn(m);
}
