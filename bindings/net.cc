// Python bindings of the net layer's common part: stream descriptions, the server base (start,
// stop, stats, publish) and the StreamModule that feeds servers from a session. Each protocol's
// server is bound in its own file (net_vmc.cc, ...).
#include <optional>

#include "common.h"
#include "irmocap/engine/stream_module.h"
#include "irmocap/net/stream_server.h"
#include "irmocap/util/check.h"

namespace irmocap::bindings {

namespace {

// A frame from Python keyword arguments (tests, scripts that stream their own data).
StreamFrame FrameFromPython(uint64_t frame_number, int64_t timestamp_ns, const py::object& rigid_bodies,
                            const py::object& markers_mm, const py::object& joints_mm, const py::object& joint_rotations,
                            const py::object& skeletons) {
  StreamFrame f;
  f.frame_number = frame_number;
  f.timestamp_ns = timestamp_ns;
  if (!rigid_bodies.is_none()) {
    int32_t id = 0;
    for (const py::handle& item : rigid_bodies) {
      auto t = item.cast<py::tuple>();
      if (t.size() != 3) throw py::value_error("rigid_bodies: each entry is (tracked, position_mm (3,), quaternion (w, x, y, z))");
      StreamRigidBody body;
      body.id = ++id;
      body.tracked = t[0].cast<bool>();
      body.position_mm = ToVec3Single(t[1], "position_mm");
      const auto q = t[2].cast<std::array<double, 4>>();
      body.rotation = glm::normalize(Quatd(q[0], q[1], q[2], q[3]));
      f.rigid_bodies.push_back(body);
    }
  }
  if (!markers_mm.is_none()) {
    for (const Vec3d& p : ToVec3(markers_mm, "markers_mm")) f.markers.push_back(StreamMarker{0, p});
  }
  // One skeleton from (20, 3) joints and (20, 4) quaternions; NaN joints are unknown.
  auto fill_skeleton = [](const py::object& joints_object, const py::object& rotations_object, StreamSkeleton* out) {
    const std::vector<Vec3d> joints = ToVec3(joints_object, "joints_mm");
    if (joints.size() != kNumJoints) throw py::value_error("joints_mm must be (20, 3) in JOINT_NAMES order");
    out->has_skeleton = true;
    std::vector<std::array<double, 4>> rotations(kNumJoints, {1.0, 0.0, 0.0, 0.0});
    if (!rotations_object.is_none()) rotations = rotations_object.cast<std::vector<std::array<double, 4>>>();
    if (rotations.size() != kNumJoints) throw py::value_error("joint_rotations must be (20, 4) quaternions (w, x, y, z)");
    for (size_t j = 0; j < kNumJoints; ++j) {
      out->joint_mm[j] = joints[j];
      out->joint_known[j] = std::isfinite(joints[j].x);
      const auto& q = rotations[j];
      out->joint_rotation[j] = glm::normalize(Quatd(q[0], q[1], q[2], q[3]));
    }
  };
  if (!joints_mm.is_none()) fill_skeleton(joints_mm, joint_rotations, &f);
  if (!skeletons.is_none()) {
    if (!joints_mm.is_none()) throw py::value_error("give either joints_mm (one skeleton) or skeletons, not both");
    size_t k = 0;
    for (const py::handle& item : skeletons) {
      if (k > 0) f.more_skeletons.emplace_back();
      StreamSkeleton* out = &f.skeleton(k++);
      if (item.is_none()) continue;  // not fitted in this frame
      auto t = item.cast<py::tuple>();
      if (t.size() != 2) throw py::value_error("skeletons: each entry is (joints_mm (20, 3), joint_rotations (20, 4)) or None");
      fill_skeleton(t[0], t[1], out);
    }
  }
  return f;
}

}  // namespace

void BindNet(py::module_& m) {
  py::class_<StreamDescription>(m, "StreamDescription", "What a stream names: rigid bodies, marker labels, the skeleton.")
      .def(py::init([](std::vector<std::string> rigid_bodies, std::vector<std::string> marker_labels,
                       std::string skeleton_name, const std::vector<std::vector<py::tuple>>& markers,
                       const std::optional<std::vector<std::string>>& skeletons) {
             StreamDescription d{std::move(rigid_bodies), std::move(marker_labels), std::move(skeleton_name), {}, {}};
             if (skeletons) {  // several actors: one skeleton per name (overrides skeleton_name)
               d.skeleton_name = skeletons->empty() ? "" : skeletons->front();
               if (skeletons->size() > 1) d.more_skeletons.assign(skeletons->begin() + 1, skeletons->end());
             }
             IRMOCAP_THROW_CHECK(markers.size() <= d.rigid_bodies.size())
                 << "rigid_body_markers lists " << markers.size() << " bodies but there are only " << d.rigid_bodies.size();
             for (const auto& body : markers) {
               auto& out = d.rigid_body_markers.emplace_back();
               for (const py::tuple& marker : body) {
                 if (marker.size() != 2) throw py::value_error("a rigid body marker is a (name, offset_mm) pair");
                 out.push_back(StreamBodyMarker{marker[0].cast<std::string>(), ToVec3Single(marker[1], "offset_mm")});
               }
             }
             return d;
           }),
           py::arg("rigid_bodies") = std::vector<std::string>{}, py::arg("marker_labels") = std::vector<std::string>{},
           py::arg("skeleton_name") = "actor",
           py::arg("rigid_body_markers") = std::vector<std::vector<py::tuple>>{}, py::kw_only(),
           py::arg("skeletons") = py::none(),
           "rigid_body_markers: per rigid body a list of (name, offset_mm) relative to the body's position, in its axes;\n"
           "skeletons: several actors, one skeleton per name (instead of skeleton_name; [] = none)")
      .def_readwrite("rigid_bodies", &StreamDescription::rigid_bodies)
      .def_readwrite("marker_labels", &StreamDescription::marker_labels)
      .def_readwrite("skeleton_name", &StreamDescription::skeleton_name, "empty: no skeleton (the first of skeleton_names)")
      .def_property_readonly("skeleton_names", &StreamDescription::SkeletonNames,
                             "every skeleton's name (one per actor), in order; empty: no skeleton")
      .def_property_readonly("rigid_body_markers", [](const StreamDescription& d) {
        py::list out;
        for (const auto& body : d.rigid_body_markers) {
          py::list b;
          for (const StreamBodyMarker& m : body) b.append(py::make_tuple(m.name, py::array_t<double>(3, &m.offset_mm.x)));
          out.append(b);
        }
        return out;
      }, "per rigid body: (name, offset_mm) of its markers, relative to the body's position in its axes");
  m.def("describe_stream",
        [](const std::vector<RigidModel>& models, bool has_skeleton, const std::optional<std::vector<std::string>>& skeletons) {
          return skeletons ? DescribeStream(models, *skeletons) : DescribeStream(models, has_skeleton);
        },
        py::arg("models"), py::arg("has_skeleton") = true, py::kw_only(), py::arg("skeletons") = py::none(),
        "The stream description of a session: its models' names (rigid body ids 1..N in this order) and a skeleton\n"
        "'actor' (has_skeleton), or one per name of `skeletons` (several actors). Session.stream_description gives\n"
        "a session's own.");

  py::class_<StreamServer, std::shared_ptr<StreamServer>>(
      m, "StreamServer",
      "Base of the streaming servers: start() binds (loopback unless told otherwise), stop(), stats.\n"
      "publish(...) hands a frame over without waiting; a slow client loses the oldest frames.")
      .def_property_readonly("name", &StreamServer::Name)
      .def("start", &StreamServer::Start)
      .def("stop", [](StreamServer& s) {
        py::gil_scoped_release release;
        s.Stop();
      })
      .def_property_readonly("running", &StreamServer::IsRunning)
      .def_property_readonly("description", &StreamServer::description)
      .def_property_readonly("stats", [](const StreamServer& s) {
        const StreamServerStats st = s.Stats();
        py::dict d;
        d["published"] = st.published;
        d["sent"] = st.sent;
        d["dropped"] = st.dropped;
        d["send_errors"] = st.send_errors;
        d["clients"] = st.clients ? py::object(py::int_(*st.clients)) : py::object(py::none());
        return d;
      }, "published, sent, dropped (frames the sender never got to), send_errors, and clients: connected\n"
         "now where the protocol knows them (VRPN, NatNet unicast), None where it cannot (multicast, VMC)")
      .def(
          "publish",
          [](StreamServer& s, uint64_t frame_number, int64_t timestamp_ns, const py::object& rigid_bodies,
             const py::object& markers_mm, const py::object& joints_mm, const py::object& joint_rotations,
             const py::object& skeletons) {
            const StreamFrame f = FrameFromPython(frame_number, timestamp_ns, rigid_bodies, markers_mm, joints_mm,
                                                  joint_rotations, skeletons);
            s.Publish(f);
          },
          py::arg("frame_number"), py::arg("timestamp_ns"), py::kw_only(), py::arg("rigid_bodies") = py::none(),
          py::arg("markers_mm") = py::none(), py::arg("joints_mm") = py::none(), py::arg("joint_rotations") = py::none(),
          py::arg("skeletons") = py::none(),
          "Publish one frame: rigid_bodies = [(tracked, position_mm, (w, x, y, z)), ...] in description order,\n"
          "markers_mm (N, 3), joints_mm (20, 3) and joint_rotations (20, 4) world_from_joint quaternions; several\n"
          "actors: skeletons = [(joints_mm, joint_rotations) or None, ...] in the description's skeleton order.")
      .def("__enter__", [](StreamServer& s) -> StreamServer& {
        s.Start();
        return s;
      })
      .def("__exit__", [](StreamServer& s, const py::object&, const py::object&, const py::object&) {
        py::gil_scoped_release release;
        s.Stop();
      });

  py::class_<StreamModule, Module, std::shared_ptr<StreamModule>>(
      m, "StreamModule",
      "Feeds streaming servers from a session: session.add_module(irmocap.StreamModule([server, ...])).\n"
      "Start the servers first; every frame's models, 3D markers and skeleton are published.")
      .def(py::init<std::vector<std::shared_ptr<StreamServer>>>(), py::arg("servers"))
      .def_property_readonly("servers", &StreamModule::servers);
}

}  // namespace irmocap::bindings
