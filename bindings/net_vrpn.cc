// Python binding of the VRPN tracker server.
#include "common.h"
#include "irmocap/net/vrpn_server.h"

namespace irmocap::bindings {

void BindVrpn(py::module_& m) {
  py::class_<VrpnServer, StreamServer, std::shared_ptr<VrpnServer>>(
      m, "VrpnServer",
      "VRPN tracker server (TCP, plus UDP connection requests, on host:port; loopback unless told otherwise).\n"
      "Devices: one tracker per rigid model (name = model name, sensor 0), one for the skeleton (name =\n"
      "description.skeleton_name, sensor = joint index in JOINT_NAMES order) and 'irmocap', whose\n"
      "'irmocap frame' message carries the frame number and mid-exposure ns before each frame's poses.\n"
      "Positions in metres, irmocap's world axes (Z up), quaternions (x, y, z, w) on the wire; the\n"
      "message time is the mid-exposure time. Only tracked bodies and known joints are sent.\n"
      "call_back: whom a UDP connection request may make the server connect to: 'loopback' (requests from\n"
      "this machine; the default), 'any', or 'none' (direct TCP clients only). max_handshakes_per_address:\n"
      "connections from one address not yet past the cookie; more replace the oldest.\n"
      "client_stats: connected/accepted/disconnected/dropped clients, evicted handshakes, refused call-backs,\n"
      "protocol errors, the last error.")
      .def(py::init([](const StreamDescription& description, const std::string& host, uint16_t port,
                       size_t client_buffer_bytes, int stuck_client_timeout_ms, int handshake_timeout_ms,
                       int max_clients, const std::string& call_back, int max_handshakes_per_address) {
             VrpnServerOptions o;
             if (call_back == "none") o.call_back = VrpnCallBack::kNone;
             else if (call_back == "loopback") o.call_back = VrpnCallBack::kLoopback;
             else if (call_back == "any") o.call_back = VrpnCallBack::kAny;
             else throw py::value_error("call_back must be 'none', 'loopback' or 'any', got '" + call_back + "'");
             o.max_handshakes_per_address = max_handshakes_per_address;
             o.host = host;
             o.port = port;
             o.client_buffer_bytes = client_buffer_bytes;
             o.stuck_client_timeout_ms = stuck_client_timeout_ms;
             o.handshake_timeout_ms = handshake_timeout_ms;
             o.max_clients = max_clients;
             return std::make_shared<VrpnServer>(description, o);
           }),
           py::arg("description"), py::kw_only(), py::arg("host") = "127.0.0.1", py::arg("port") = 3883,
           py::arg("client_buffer_bytes") = 256 * 1024, py::arg("stuck_client_timeout_ms") = 2000,
           py::arg("handshake_timeout_ms") = 3000, py::arg("max_clients") = 32, py::arg("call_back") = "loopback",
           py::arg("max_handshakes_per_address") = 4)
      .def_property_readonly("port", &VrpnServer::Port, "the port in use (the chosen one when port=0)")
      .def_property_readonly("device_names", &VrpnServer::sender_names,
                             "VRPN device names: rigid models, the skeleton, 'irmocap'")
      .def_property_readonly("client_stats", [](const VrpnServer& s) {
        const VrpnServerStats st = s.ClientStats();
        py::dict d;
        d["clients_connected"] = st.clients_connected;
        d["clients_accepted"] = st.clients_accepted;
        d["clients_disconnected"] = st.clients_disconnected;
        d["clients_dropped"] = st.clients_dropped;
        d["handshakes_evicted"] = st.handshakes_evicted;
        d["call_backs_refused"] = st.call_backs_refused;
        d["protocol_errors"] = st.protocol_errors;
        d["frames_skipped_for_slow_clients"] = st.frames_skipped_for_slow_clients;
        d["messages_sent"] = st.messages_sent;
        d["last_error"] = st.last_error;
        return d;
      });
}

}  // namespace irmocap::bindings
