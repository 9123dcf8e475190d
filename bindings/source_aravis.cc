// Live cameras through Aravis: listing, the in-process fake camera, source events.
#include "common.h"
#include "irmocap/source/camera_device_info.h"
#include "irmocap/source/source_event.h"
#include "irmocap/util/build_config.h"
#if IRMOCAP_WITH_ARAVIS
#include "irmocap/source/aravis_source.h"
#endif

namespace irmocap::bindings {

void BindAravis(py::module_& m) {
  static py::exception<CameraLostError> camera_lost(m, "CameraLostError", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const CameraLostError& e) {
      SetErrorReplacingInvalidUtf8(camera_lost.ptr(), e.what());
    }
  });

  py::class_<CameraDeviceInfo>(m, "CameraDeviceInfo", "A camera found on this machine (see list_aravis_cameras).")
      .def_readonly("backend", &CameraDeviceInfo::backend, "'aravis', ...")
      .def_readonly("source_id", &CameraDeviceInfo::source_id, "the id for a source spec: 'aravis:<source_id>,...'")
      .def_readonly("device_id", &CameraDeviceInfo::device_id)
      .def_readonly("vendor", &CameraDeviceInfo::vendor)
      .def_readonly("model", &CameraDeviceInfo::model)
      .def_readonly("serial", &CameraDeviceInfo::serial)
      .def_readonly("address", &CameraDeviceInfo::address, "IP (GigE Vision) or bus address (USB3 Vision)")
      .def_readonly("protocol", &CameraDeviceInfo::protocol)
      .def("__repr__", [](const CameraDeviceInfo& c) {
        return "CameraDeviceInfo(" + c.backend + " " + c.source_id + ": " + c.vendor + " " + c.model + " at " + c.address +
               ")";
      });

#if IRMOCAP_WITH_ARAVIS
  m.def(
      "list_aravis_cameras",
      [] {
        py::gil_scoped_release release;
        return ListAravisCameras();
      },
      "GigE Vision and USB3 Vision cameras Aravis finds (about 1 s: GigE discovery waits for answers).\n"
      "Open them with Session(source='aravis:<source_id>,<source_id>', rig=...).");
  m.def("enable_aravis_fake_interface", &EnableAravisFakeInterface,
        "Adds Aravis' in-process fake camera (id 'Fake_1', no network) to the cameras found: for tests and demos.");
#else  // the same names, saying what is missing (build_features() tells what a build has)
  constexpr const char* kNoAravis =
      "this irmocap was built without Aravis (IRMOCAP_WITH_ARAVIS=OFF or libaravis-dev missing): install "
      "libaravis-dev and rebuild to use GigE Vision / USB3 Vision cameras";
  m.def("list_aravis_cameras", []() -> std::vector<CameraDeviceInfo> { throw std::runtime_error(kNoAravis); },
        "Not in this build (built without Aravis): raises RuntimeError.");
  m.def("enable_aravis_fake_interface", [] { throw std::runtime_error(kNoAravis); },
        "Not in this build (built without Aravis): raises RuntimeError.");
#endif

  py::enum_<SourceEventKind>(m, "SourceEventKind")
      .value("CAMERA_LOST", SourceEventKind::kCameraLost)
      .value("CAMERA_RECOVERED", SourceEventKind::kCameraRecovered)
      .value("INCOMPLETE_SET", SourceEventKind::kIncompleteSet)
      .value("LATE_FRAME", SourceEventKind::kLateFrame)
      .value("FRAME_DROPPED", SourceEventKind::kFrameDropped)
      .value("FRAME_CORRUPT", SourceEventKind::kFrameCorrupt);

  py::class_<SourceEvent>(m, "SourceEvent", "Something a live source reports beside its frames (camera lost, ...).")
      .def_readonly("kind", &SourceEvent::kind)
      .def_readonly("camera", &SourceEvent::camera, "camera index in the source's order")
      .def_readonly("camera_name", &SourceEvent::camera_name)
      .def_readonly("host_time_ns", &SourceEvent::host_time_ns, "steady clock (time.monotonic_ns()) when noticed")
      .def_readonly("message", &SourceEvent::message)
      .def("__repr__", [](const SourceEvent& e) {
        return std::string("SourceEvent(") + ToString(e.kind) + ", " + e.camera_name + ": " + e.message + ")";
      });
}

}  // namespace irmocap::bindings
