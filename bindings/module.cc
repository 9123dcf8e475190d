// PYBIND11_MODULE(_core): one Bind<Layer>() per layer, mirroring cpp/irmocap/<layer>/.
#include "common.h"
#include "irmocap/util/check.h"
#include "irmocap/version.h"

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
  m.doc() = "irmocap engine (C++): cameras, sources, detection, reconstruction, pipeline";
  m.attr("__version__") = IRMOCAP_VERSION_STRING;
  // A file that cannot be used (missing, malformed, inconsistent): a ValueError subclass.
  static py::exception<irmocap::FileError> file_error(m, "FileError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const irmocap::FileError& e) {
      py::set_error(file_error, e.what());
    }
  });
  irmocap::bindings::BindCamera(m);
  irmocap::bindings::BindSource(m);
  irmocap::bindings::BindAravis(m);
  irmocap::bindings::BindDetect(m);
  irmocap::bindings::BindReconstruct(m);
  irmocap::bindings::BindTrack(m);
  irmocap::bindings::BindSkeleton(m);
  irmocap::bindings::BindEngine(m);
  irmocap::bindings::BindRecord(m);
  irmocap::bindings::BindIo(m);
  irmocap::bindings::BindCalibrate(m);
  irmocap::bindings::BindIntrinsics(m);
  irmocap::bindings::BindNet(m);
  irmocap::bindings::BindVmc(m);
  irmocap::bindings::BindNatNet(m);
  irmocap::bindings::BindVrpn(m);
}
