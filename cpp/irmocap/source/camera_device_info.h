#pragma once
// A camera found on this machine by a live backend, as `irmocap cameras` lists it. Each backend
// has its own lister (ListAravisCameras(); V4L2 devices get one beside it); `source_id` is what
// goes into a source spec ("aravis:<source_id>,...").
#include <string>

namespace irmocap {

struct CameraDeviceInfo {
  std::string backend;    // "aravis", ...
  std::string source_id;  // the id to open it by (Aravis: the serial number when it has one)
  std::string device_id;  // the backend's own device id (Aravis: "Vendor-Model-Serial")
  std::string vendor;
  std::string model;
  std::string serial;
  std::string address;    // IP address (GigE Vision), bus address (USB3 Vision), device path
  std::string protocol;   // "GigEVision", "USB3Vision", ...
};

}  // namespace irmocap
