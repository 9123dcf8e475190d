// Python binding of the NatNet 4.1 server (OptiTrack's protocol).
#include "common.h"
#include "irmocap/net/natnet_server.h"

namespace irmocap::bindings {

void BindNatNet(py::module_& m) {
  py::class_<NatNetServer, StreamServer, std::shared_ptr<NatNetServer>>(
      m, "NatNetServer",
      "NatNet 4.1 server for OptiTrack clients: requests on command_port, frames from data_port to the\n"
      "multicast group (multicast_group=None: unicast to every client that connected and keeps sending\n"
      "keep-alives). Rigid bodies, labelled markers, marker sets (one per rigid body and skeleton, and\n"
      "'all'; a label 'set:name' belongs to that set) and the 20-bone skeleton. Metres; up_axis='y'\n"
      "(NatNet's default) sends (x, z, -y) of irmocap's Z-up world, 'z' sends it unchanged.\n"
      "Binds local_ip (loopback) unless told otherwise; garbage requests are refused and counted.")
      .def(py::init([](const StreamDescription& description, const std::string& local_ip, uint16_t command_port,
                       uint16_t data_port, const std::optional<std::string>& multicast_group, const std::string& up_axis,
                       bool skeleton_local, double marker_size_mm, size_t max_clients, double client_timeout_s,
                       const std::string& application_name, size_t queue_frames) {
             NatNetOptions o;
             o.local_ip = local_ip;
             o.command_port = command_port;
             o.data_port = data_port;
             o.multicast_group = multicast_group.value_or("");
             if (up_axis == "y" || up_axis == "Y") {
               o.up_axis = natnet::UpAxis::kY;
             } else if (up_axis == "z" || up_axis == "Z") {
               o.up_axis = natnet::UpAxis::kZ;
             } else {
               throw py::value_error("up_axis must be 'y' (NatNet's default) or 'z', not '" + up_axis + "'");
             }
             o.skeleton_local = skeleton_local;
             o.marker_size_mm = marker_size_mm;
             o.max_clients = max_clients;
             o.client_timeout_s = client_timeout_s;
             o.application_name = application_name;
             o.queue_frames = queue_frames;
             return std::make_shared<NatNetServer>(description, o);
           }),
           py::arg("description"), py::kw_only(), py::arg("local_ip") = "127.0.0.1", py::arg("command_port") = 1510,
           py::arg("data_port") = 1511, py::arg("multicast_group") = std::optional<std::string>("239.255.42.99"),
           py::arg("up_axis") = "y", py::arg("skeleton_local") = true, py::arg("marker_size_mm") = 14.0,
           py::arg("max_clients") = 16, py::arg("client_timeout_s") = 5.0, py::arg("application_name") = "irmocap",
           py::arg("queue_frames") = 4)
      .def_property_readonly("command_port", &NatNetServer::CommandPort, "bound command port (0 before start)")
      .def_property_readonly("data_port", &NatNetServer::DataPort, "bound data port (0 before start)")
      .def_property_readonly("natnet_stats", [](const NatNetServer& s) {
        const NatNetStats st = s.NatNetStatistics();
        py::dict d;
        d["requests"] = st.requests;
        d["bad_requests"] = st.bad_requests;
        d["clients"] = st.clients;
        d["clients_timed_out"] = st.clients_timed_out;
        d["clients_refused"] = st.clients_refused;
        d["unanswered"] = st.unanswered;
        d["datagrams_sent"] = st.datagrams_sent;
        d["send_failures"] = st.send_failures;
        d["markers_left_out"] = st.markers_left_out;
        d["last_error"] = st.last_error;
        return d;
      }, "protocol counters: requests, bad_requests (refused), clients, clients_timed_out, ..., last_error");
}

}  // namespace irmocap::bindings
