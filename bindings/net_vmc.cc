// Python binding of the VMC (OSC) server.
#include "common.h"
#include "irmocap/net/vmc_server.h"

namespace irmocap::bindings {

void BindVmc(py::module_& m) {
  py::class_<VmcServer, StreamServer, std::shared_ptr<VmcServer>>(
      m, "VmcServer",
      "VMC protocol (OSC over UDP) to an avatar application at host:port: per frame a bundle with\n"
      "/VMC/Ext/OK, /VMC/Ext/T, /irmocap/frame (frame number, mid-exposure ns), /VMC/Ext/Root/Pos,\n"
      "/VMC/Ext/Bone/Pos per humanoid bone (local, metres, Unity axes) and /VMC/Ext/Tra/Pos per tracked model.")
      .def(py::init([](const StreamDescription& description, const std::string& host, uint16_t port,
                       const std::string& local_host, size_t queue_frames) {
             VmcServerOptions o;
             o.target = UdpEndpoint{host, port};
             o.local_host = local_host;
             o.queue_frames = queue_frames;
             return std::make_shared<VmcServer>(description, o);
           }),
           py::arg("description"), py::kw_only(), py::arg("host") = "127.0.0.1", py::arg("port") = 39539,
           py::arg("local_host") = "127.0.0.1", py::arg("queue_frames") = 4);
}

}  // namespace irmocap::bindings
