#include <chrono>

#include "common.h"
#include "irmocap/engine/raw_capture.h"
#include "irmocap/engine/c3d_export.h"
#include "irmocap/engine/trajectory_export.h"
#include "irmocap/skeleton/mocap_config.h"
#include "irmocap/engine/session.h"
#include "irmocap/engine/stream_module.h"
#include "irmocap/util/build_config.h"
#if IRMOCAP_WITH_ARAVIS
#include "irmocap/source/aravis_source.h"
#endif

namespace irmocap::bindings {

py::dict Markers2DToDict(const std::vector<Marker2D>& markers);
py::dict ReconstructionToDict(const Reconstruction& r);
py::dict DriftStatusToDict(const RigDriftStatus& status, const Rig& rig);

namespace {

// Zero-copy, read-only view of a camera image; the array keeps the frame set (pooled buffer) alive.
py::object ImageArray(const std::shared_ptr<const FrameSet>& frames, size_t camera) {  // None: no image
  if (!frames || camera >= frames->frames.size() || frames->frames[camera].image.empty()) return py::none();
  const ImageView& view = frames->frames[camera].image;
  auto* keep = new std::shared_ptr<const FrameSet>(frames);
  py::capsule owner(keep, [](void* p) { delete static_cast<std::shared_ptr<const FrameSet>*>(p); });
  py::array array(py::dtype::of<uint8_t>(), {view.height, view.width}, {view.stride, 1}, view.data, owner);
  py::detail::array_proxy(array.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return array;
}

// A Python subclass of irmocap.Module; Process runs on the pipeline thread with the GIL held.
class PyModule : public Module {
 public:
  std::string Name() const override { PYBIND11_OVERRIDE_PURE_NAME(std::string, Module, "name", Name); }
  void Configure(const ModuleSetup& setup) override {
    py::gil_scoped_acquire gil;
    py::function override = py::get_override(static_cast<const Module*>(this), "configure");
    if (override) override(py::cast(setup.rig, py::return_value_policy::copy), setup.nominal_fps);
  }
  void Reset() override {
    py::gil_scoped_acquire gil;
    py::function override = py::get_override(static_cast<const Module*>(this), "reset");
    if (override) override();
  }
  void Process(FrameContext& frame) override {
    py::gil_scoped_acquire gil;
    py::function override = py::get_override(static_cast<const Module*>(this), "process");
    if (!override) throw std::runtime_error("Module subclass must define process(self, frame)");
    try {
      override(py::cast(&frame, py::return_value_policy::reference));
    } catch (py::error_already_set& e) {
      throw std::runtime_error(e.what());  // becomes a kModuleError event
    }
  }
};

// Owns the C++ session; stops it with the GIL released (threads may be waiting for the GIL).
class PySession {
 public:
  explicit PySession(SessionOptions options) : session_(std::make_unique<Session>(std::move(options))) {}
  ~PySession() { Close(); }
  Session& get() {
    if (!session_) throw py::value_error("the session is closed");
    return *session_;
  }
  void Close() {
    py::gil_scoped_release release;
    session_.reset();
  }
  std::vector<std::shared_ptr<py::object>> keep_alive;  // Python modules and callbacks
  bool started = false;

 private:
  std::unique_ptr<Session> session_;
};

py::dict DriftCameraToDict(const CameraDriftStatus& c, const std::string& name) {
  py::dict d;
  d["name"] = name;
  d["state"] = ToString(c.state);
  d["shift_px"] = c.shift_px;
  d["significance"] = c.significance;
  d["rest_significance"] = c.rest_significance;
  d["baseline_rms_px"] = c.baseline_rms_px;
  d["rms_px"] = c.window_rms_px;
  d["samples"] = c.samples;
  d["drifted_at_s"] = c.drifted_at_ns >= 0 ? py::cast(c.drifted_at_ns * 1e-9) : py::none();
  return d;
}

}  // namespace

// RigDriftStatus as a dict (camera names from `rig`).
py::dict DriftStatusToDict(const RigDriftStatus& status, const Rig& rig) {
  py::list cameras;
  for (size_t c = 0; c < status.cameras.size() && c < rig.size(); ++c)
    cameras.append(DriftCameraToDict(status.cameras[c], rig[c].name));
  py::dict d;
  d["cameras"] = cameras;
  d["pair_only"] = status.pair_only;
  d["pair"] = DriftCameraToDict(status.pair, rig.size() >= 2 ? rig[0].name + "+" + rig[1].name : "");
  d["inconsistent"] = status.inconsistent;
  d["inconsistent_at_s"] = status.inconsistent_at_ns >= 0 ? py::cast(status.inconsistent_at_ns * 1e-9) : py::none();
  return d;
}

void BindEngine(py::module_& m) {
  py::enum_<EventKind>(m, "EventKind")
      .value("CAMERA_DROPPED", EventKind::kCameraDropped)
      .value("MODULE_ERROR", EventKind::kModuleError)
      .value("WARNING", EventKind::kWarning)
      .value("CAMERA_DRIFT", EventKind::kCameraDrift);

  py::class_<FrameContext, std::shared_ptr<FrameContext>>(
      m, "FrameContext", "Everything the pipeline knows about one frame set: images, 2D and 3D markers, timings.")
      .def_readonly("index", &FrameContext::index)
      .def_property_readonly("timestamps_ns",
                             [](const FrameContext& fc) { return py::array_t<int64_t>(static_cast<py::ssize_t>(fc.timestamps_ns.size()), fc.timestamps_ns.data()); },
                             "mid-exposure time per camera (ns)")
      .def_property_readonly("num_cameras", &FrameContext::NumCameras)
      .def_property_readonly("cameras_present", [](const FrameContext& fc) {
        std::vector<bool> present(fc.NumCameras(), false);
        for (size_t c = 0; fc.frames && c < present.size() && c < fc.frames->frames.size(); ++c)
          present[c] = fc.frames->frames[c].valid;
        return present;
      }, "per camera: True if it delivered an image (or a camera node its blobs) for this set (False: dropped or\n"
         "lost; image(c) is None)")
      .def_property_readonly("device_frame_ids", [](const FrameContext& fc) {
        std::vector<uint64_t> ids(fc.NumCameras(), 0);
        for (size_t c = 0; fc.frames && c < ids.size() && c < fc.frames->frames.size(); ++c)
          ids[c] = fc.frames->frames[c].device_frame_id;
        return ids;
      }, "per camera the camera's own frame id (live cameras; 0 for replay and missing cameras)")
      .def("image", [](const FrameContext& fc, size_t camera) { return ImageArray(fc.frames, camera); },
           py::arg("camera"), "camera image as a read-only (H, W) uint8 array (zero-copy); None when the camera delivered none")
      .def_property_readonly("images", [](const FrameContext& fc) {
        py::list images;
        for (size_t c = 0; c < fc.NumCameras(); ++c) images.append(ImageArray(fc.frames, c));
        return images;
      })
      .def_property_readonly("markers2d", [](const FrameContext& fc) {
        py::list out;
        for (const auto& list : fc.markers2d) {
          std::vector<Vec2d> pixels;
          for (const Marker2D& marker : list) pixels.push_back(marker.pixel);
          out.append(ToArray(pixels));
        }
        return out;
      }, "per camera an (N, 2) float64 array of blob centroids (distorted pixels)")
      .def("blobs", [](const FrameContext& fc, size_t camera) {
        if (camera >= fc.markers2d.size()) throw py::index_error("camera index out of range");
        return Markers2DToDict(fc.markers2d[camera]);
      }, py::arg("camera"), "all detector columns of one camera (pixel, undistorted, area_px, roundness, merged, ...)")
      .def_property_readonly("markers3d", [](const FrameContext& fc) {
        std::vector<Vec3d> points;
        for (const Marker3D& marker : fc.reconstruction.markers) points.push_back(marker.position);
        return ToArray(points);
      }, "(N, 3) float64 world positions (mm) of every 3D marker, confirmed and ghost candidates")
      .def_property_readonly("confirmed3d", [](const FrameContext& fc) {
        std::vector<Vec3d> points;
        for (const Marker3D& marker : fc.reconstruction.markers)
          if (marker.status == MarkerStatus::kConfirmed) points.push_back(marker.position);
        return ToArray(points);
      }, "(K, 3) positions of the markers geometry confirmed (no ghost candidates)")
      .def_property_readonly("reconstruction", [](const FrameContext& fc) { return ReconstructionToDict(fc.reconstruction); },
                             "markers3d with status, group, error and views (see Reconstructor.reconstruct)")
      .def_property_readonly("models", [](const FrameContext& fc) {
        py::dict d;
        if (!fc.model_definitions) return d;
        for (size_t i = 0; i < fc.models.size() && i < fc.model_definitions->size(); ++i)
          d[py::str((*fc.model_definitions)[i].name)] = fc.models[i];
        return d;
      }, "{model name: ModelMatch} (empty without models); point indices refer to markers3d")
      .def_property_readonly("free_markers", [](const FrameContext& fc) {
        return py::array_t<int32_t>(static_cast<py::ssize_t>(fc.free_markers.size()), fc.free_markers.data());
      }, "indices into markers3d of the markers no model claims")
      .def_property_readonly("skeleton", [](const FrameContext& fc) -> py::object {
        return fc.has_skeleton ? py::cast(fc.skeleton.skeleton) : py::none();
      }, "the actor's Skeleton (fc.skeleton['l_wrist'], .is_complete), or None without an actor; with several\n"
         "actors (Session(actors=...)) the first actor's")
      .def_property_readonly("skeleton_fit", [](const FrameContext& fc) -> py::object {
        return fc.has_skeleton ? py::cast(fc.skeleton) : py::none();
      }, "the SkeletonFit: status, which marker became which joint, ...; with several actors the first actor's")
      .def_property_readonly("skeletons", [](const FrameContext& fc) {
        py::dict d;
        if (fc.actor_names) {
          for (size_t a = 0; a < fc.skeletons.size() && a < fc.actor_names->size(); ++a)
            d[py::str((*fc.actor_names)[a])] = fc.skeletons[a].skeleton;
        } else if (fc.has_skeleton) {
          d["actor"] = fc.skeleton.skeleton;
        }
        return d;
      }, "{actor name: Skeleton} in the actors' order (Session(actors=...)); a session of one actor given by\n"
         "mocap= has one, named 'actor'; empty without an actor")
      .def_property_readonly("skeleton_fits", [](const FrameContext& fc) {
        py::dict d;
        if (fc.actor_names) {
          for (size_t a = 0; a < fc.skeletons.size() && a < fc.actor_names->size(); ++a)
            d[py::str((*fc.actor_names)[a])] = fc.skeletons[a];
        } else if (fc.has_skeleton) {
          d["actor"] = fc.skeleton;
        }
        return d;
      }, "{actor name: SkeletonFit}, as skeletons; point indices refer to markers3d, none in two actors' fits")
      .def_property_readonly("timings_ms", [](const FrameContext& fc) {
        py::dict d;
        for (size_t i = 0; i < fc.module_ns.size(); ++i) {
          const std::string name = fc.module_names && i < fc.module_names->size() ? (*fc.module_names)[i] : std::to_string(i);
          d[py::str(name)] = fc.module_ns[i] * 1e-6;
        }
        return d;
      }, "per-module processing time of this frame (ms)")
      .def_property_readonly("pipeline_ms", [](const FrameContext& fc) { return fc.pipeline_ns * 1e-6; })
      .def_property_readonly("latency_ms", [](const FrameContext& fc) {
        return (fc.processed_host_ns - fc.delivered_host_ns) * 1e-6;
      }, "from the source handing over the frame set to the end of the pipeline (ms)")
      .def_property_readonly("capture_to_result_ms", [](const FrameContext& fc) -> py::object {
        int64_t last_ns = 0;
        if (fc.frames)
          for (size_t c = 0; c < fc.frames->frames.size(); ++c)
            if (fc.Delivered(c)) last_ns = std::max(last_ns, fc.frames->frames[c].captured_host_ns);
        if (last_ns == 0) return py::none();
        return py::float_((fc.processed_host_ns - last_ns) * 1e-6);
      }, "from the set's last camera frame being captured (steady clock; a camera node's host) to the end of\n"
         "the pipeline (ms); None when no camera delivered")
      .def_property_readonly("events", [](const FrameContext& fc) {
        py::list out;
        for (const Event& e : fc.events) out.append(py::make_tuple(e.kind, e.camera, e.message));
        return out;
      })
      .def("add_event", [](FrameContext& fc, const std::string& message) {
        fc.events.push_back({EventKind::kWarning, -1, message});
      }, py::arg("message"), "record a warning for this frame (from a module)")
      .def("__repr__", [](const FrameContext& fc) {
        return "FrameContext(index=" + std::to_string(fc.index) + ", markers3d=" +
               std::to_string(fc.reconstruction.markers.size()) + ")";
      });

  py::class_<Module, PyModule, std::shared_ptr<Module>>(
      m, "Module",
      "Subclass and define name(self) -> str and process(self, frame: FrameContext); optionally\n"
      "configure(self, rig, nominal_fps) and reset(self) (after a seek). process runs on the pipeline thread\n"
      "for every frame, in order.\n"
      "Do not keep `frame` beyond the call; copy what you need.")
      .def(py::init<>())
      .def("name", &Module::Name);

  py::class_<RawCaptureModule, Module, std::shared_ptr<RawCaptureModule>>(
      m, "RawCapture",
      "The thesis' RAW capture: add it to a session (session.add_module(capture)), then start(path, count).\n"
      "Records (one skeleton per frame) are collected in memory up to count (at most `capacity`, what the\n"
      "memory budget holds) and written in one go on the capture's own thread: the pipeline never waits.\n"
      "A failed write keeps the records: write_to(another_path).")
      .def(py::init<size_t>(), py::arg("memory_budget_bytes") = RawCaptureModule::kDefaultBudgetBytes)
      .def_property_readonly("capacity", &RawCaptureModule::Capacity, "the most records the memory budget holds")
      .def(
          "start",
          [](RawCaptureModule& c, const std::filesystem::path& path, size_t count, double rate_hz, bool overwrite) {
            c.Start(path, count, RawWriteOptions{overwrite, rate_hz});
          },
          py::arg("path"), py::arg("count"), py::arg("rate_hz") = 0.0, py::arg("overwrite") = false,
          "Arm a capture of `count` records into `path` (refused: count above capacity, a capture running,\n"
          "the file exists without overwrite).")
      .def("stop", &RawCaptureModule::Stop, "end the capture now and write what was collected")
      .def(
          "write_to",
          [](RawCaptureModule& c, const std::filesystem::path& path, bool overwrite) {
            c.WriteTo(path, RawWriteOptions{overwrite, 0.0});
          },
          py::arg("path"), py::arg("overwrite") = false, "write the records in memory (again) to `path`")
      .def_property_readonly("status", [](const RawCaptureModule& c) {
        const CaptureStatus st = c.Status();
        py::dict d;
        d["state"] = ToString(st.state);
        d["captured"] = st.captured;
        d["requested"] = st.requested;
        d["path"] = st.path.string();
        d["error"] = st.error;
        d["write_time_s"] = st.write_time_s;
        return d;
      }, "{'state': idle|capturing|writing|written|failed, 'captured', 'requested', 'path', 'error', 'write_time_s'}")
      .def(
          "wait",
          [](const RawCaptureModule& c, double timeout_s) {
            py::gil_scoped_release release;
            return c.WaitUntilDone(timeout_s);
          },
          py::arg("timeout_s") = 10.0, "block until nothing is captured or written; True if done");

  py::class_<TrajectoryExportModule, Module, std::shared_ptr<TrajectoryExportModule>>(
      m, "TrajectoryExport",
      "Streaming export of the skeleton for long sessions: every frame's 20 joints go to a TRC or CSM file\n"
      "as they come (memory stays bounded); finish() writes the complete file (atomic rename). A disk error\n"
      "shows in status['error'] with the .partial file that holds every frame written so far.")
      .def(py::init([](const std::filesystem::path& path, const std::string& format, double rate_hz, bool overwrite,
                       size_t queue_frames) {
             return std::make_shared<TrajectoryExportModule>(path, TrajectoryFormatFromName(format), rate_hz, overwrite,
                                                             queue_frames);
           }),
           py::arg("path"), py::arg("format") = "trc", py::arg("rate_hz") = 100.0, py::arg("overwrite") = false,
           py::arg("queue_frames") = 4096)
      .def("finish", [](TrajectoryExportModule& e) {
        py::gil_scoped_release release;
        e.Finish();
      })
      .def_property_readonly("status", [](const TrajectoryExportModule& e) {
        const TrajectoryExportStatus st = e.Status();
        py::dict d;
        d["frames_written"] = st.frames_written;
        d["frames_dropped"] = st.frames_dropped;
        d["finished"] = st.finished;
        d["error"] = st.error;
        d["path"] = st.path.string();
        d["partial_path"] = st.partial_path.string();
        return d;
      });

  py::class_<C3dExportModule, Module, std::shared_ptr<C3dExportModule>>(
      m, "C3dExport",
      "C3D export of a running session: every frame's labelled model markers ('<model>:<marker>') with the\n"
      "residual (mm, the RMS distance from the supporting camera rays) and the camera mask of the 3D marker\n"
      "each one was matched to, then the 20 H-Anim joints (computed points: residual 0, mask 0). Hidden markers\n"
      "and missing joints are invalid samples. Frames are kept in memory (up to status['capacity'], from the\n"
      "memory budget); finish() writes the file atomically. A failed write keeps the frames: write_to() another\n"
      "path.")
      .def(py::init<std::filesystem::path, double, bool, size_t>(), py::arg("path"), py::arg("rate_hz"),
           py::arg("overwrite") = false, py::arg("memory_budget_bytes") = C3dExportModule::kDefaultBudgetBytes)
      .def("finish", [](C3dExportModule& e) {
        py::gil_scoped_release release;
        e.Finish();
      })
      .def("write_to", [](C3dExportModule& e, const std::filesystem::path& path, bool overwrite) {
        py::gil_scoped_release release;
        e.WriteTo(path, overwrite);
      }, py::arg("path"), py::arg("overwrite") = false)
      .def_property_readonly("status", [](const C3dExportModule& e) {
        const C3dExportStatus st = e.Status();
        py::dict d;
        d["frames"] = st.frames;
        d["frames_dropped"] = st.frames_dropped;
        d["capacity"] = st.capacity;
        d["written"] = st.written;
        d["error"] = st.error;
        d["path"] = st.path.string();
        return d;
      });

  py::class_<PySession>(m, "Session",
                        "A capture session (replay, V4L2 cameras or the simulator): source + rig + pipeline.\n\n"
                        "    with irmocap.Session(source='replay:rec/') as s:\n"
                        "        for fc in s: ...\n")
      .def(py::init([](const std::string& source, const std::string& rig, bool paced, double speed,
                       const BlobDetectorOptions& detector, const ReconstructorOptions& reconstructor,
                       const py::object& filter, size_t callback_queue, size_t iteration_queue,
                       const SourceOptions& source_options, const py::object& models, const py::object& mocap,
                       bool allow_nominal_rig, bool predict, bool watch_drift, const py::object& actors,
                       int realtime_priority, bool lock_memory) {
             SessionOptions options;
             options.realtime.priority = realtime_priority;
             options.realtime.lock_memory = lock_memory;
             options.allow_nominal_rig = allow_nominal_rig;
             // models: a models.toml path or a list of RigidModel; mocap: a .mocap path or a MocapConfig.
             auto is_path = [](const py::object& o) { return py::isinstance<py::str>(o) || py::hasattr(o, "__fspath__"); };
             auto path = [](const py::object& o) { return py::module_::import("os").attr("fspath")(o).cast<std::string>(); };
             if (!models.is_none()) {
               if (is_path(models)) {
                 options.models = path(models);
               } else {
                 options.rigid_models = models.cast<std::vector<RigidModel>>();
               }
             }
             if (!mocap.is_none()) {
               if (py::isinstance<MocapConfig>(mocap)) {
                 options.mocap_config = mocap.cast<MocapConfig>();
               } else if (is_path(mocap)) {
                 options.mocap = path(mocap);
               } else {
                 throw py::type_error("mocap must be a .mocap path or a MocapConfig");
               }
             }
             if (!actors.is_none()) {
               // [(name, models, mocap), ...] or {name: (models, mocap)}, each as for models= and mocap=.
               std::vector<std::pair<py::object, py::object>> items;  // name, (models, mocap)
               if (py::isinstance<py::dict>(actors)) {
                 for (const auto& [name, value] : actors.cast<py::dict>())
                   items.emplace_back(py::reinterpret_borrow<py::object>(name), py::reinterpret_borrow<py::object>(value));
               } else {
                 for (const auto& item : actors) {
                   const auto triple = py::reinterpret_borrow<py::sequence>(item);
                   if (py::isinstance<py::str>(item) || triple.size() != 3)
                     throw py::type_error("actors: give each actor as (name, models, mocap)");
                   items.emplace_back(triple[0], py::make_tuple(triple[1], triple[2]));
                 }
               }
               for (const auto& [name, pair_object] : items) {
                 const auto pair = py::reinterpret_borrow<py::sequence>(pair_object);
                 if (!py::isinstance<py::str>(name)) throw py::type_error("actors: an actor's name must be a str");
                 if (py::isinstance<py::str>(pair_object) || pair.size() != 2)
                   throw py::type_error("actors: give each actor as name: (models, mocap)");
                 SessionActor actor;
                 actor.name = name.cast<std::string>();
                 const py::object actor_models = pair[0], actor_mocap = pair[1];
                 if (is_path(actor_models)) {
                   actor.models = path(actor_models);
                 } else {
                   actor.rigid_models = actor_models.cast<std::vector<RigidModel>>();
                 }
                 if (py::isinstance<MocapConfig>(actor_mocap)) {
                   actor.mocap_config = actor_mocap.cast<MocapConfig>();
                 } else if (is_path(actor_mocap)) {
                   actor.mocap = path(actor_mocap);
                 } else {
                   throw py::type_error("actors: actor '" + actor.name + "': mocap must be a .mocap path or a MocapConfig");
                 }
                 options.actors.push_back(std::move(actor));
               }
             }
             options.source = source;
             options.rig = rig;
             options.paced = paced;
             options.speed = speed;
             options.detector = detector;
             options.reconstructor = reconstructor;
             options.source_options = source_options;
             if (!filter.is_none()) {
               options.use_filter = true;
               options.filter = filter.cast<ImageFilterOptions>();
             }
             options.predict = predict;
             options.watch_drift = watch_drift;
             options.callback_queue = callback_queue;
             options.iteration_queue = iteration_queue;
             options.context_pool = std::max<size_t>(options.context_pool, callback_queue + iteration_queue + 2);
             py::gil_scoped_release release;
             return std::make_unique<PySession>(std::move(options));
           }),
           py::kw_only(), py::arg("source"), py::arg("rig") = "", py::arg("paced") = false, py::arg("speed") = 1.0,
           py::arg("detector") = BlobDetectorOptions{}, py::arg("reconstructor") = ReconstructorOptions{},
           py::arg("filter") = py::none(), py::arg("callback_queue") = 8, py::arg("iteration_queue") = 4,
           py::arg("source_options") = SourceOptions{}, py::arg("models") = py::none(), py::arg("mocap") = py::none(),
           py::arg("allow_nominal_rig") = false, py::arg("predict") = true, py::arg("watch_drift") = true,
           py::arg("actors") = py::none(), py::arg("realtime_priority") = 0, py::arg("lock_memory") = false,
           "source: \"replay:<folder>\", \"v4l2:/dev/video0,/dev/video1[?format=GREY&width=640&fps=120]\" or\n"
           "\"synthetic[:cameras=2,width=640,height=480,fps=120,frames=1200]\".\n"
           "allow_nominal_rig: a live source without rig= gets an uncalibrated placeholder rig (to record the wand wave).\n"
           "models: models.toml (path) or [RigidModel]; mocap: the actor, a .mocap path or a MocapConfig.\n"
           "With models the frames carry fc.models; with models and mocap also fc.skeleton.\n"
           "actors: several actors instead of models + mocap: [(name, models, mocap), ...] or {name: (models, mocap)};\n"
           "every frame carries fc.skeletons[name] (fc.skeleton is the first actor's) and fc.models named\n"
           "'name:model'; a marker one actor took is never in another's fit. models= beside actors (no mocap) are\n"
           "props: tracked among the markers no actor took, in fc.models after the actors' under their own names.\n"
           "predict: the previous frames' markers, projected into each camera, tell the detector how many markers a\n"
           "merged blob holds (False: every frame detected on its own).\n"
           "watch_drift: the 'drift' stage names a camera that moves during the take (camera_drift).\n"
           "realtime_priority 1-99: the pipeline thread and the source's thread under SCHED_FIFO at it (0: off);\n"
           "lock_memory: mlockall. Refused by the OS: one warning on stderr, and the session runs normally.")
      .def("add_module", [](PySession& self, const py::object& module, const std::string& before) {
        if (self.started) throw py::value_error("add_module: the session is already running");
        if (py::isinstance<Module>(module)) {
          self.keep_alive.push_back(GilSafe(module));
          self.get().AddModule(module.cast<std::shared_ptr<Module>>(), before);
        } else if (!before.empty()) {
          throw py::type_error("add_module(before=...) needs an irmocap.Module subclass instance (it runs in the pipeline)");
        } else if (PyCallable_Check(module.ptr())) {
          auto fn = GilSafe(module);
          self.keep_alive.push_back(fn);
          self.get().OnFrameShared([fn](const std::shared_ptr<const FrameContext>& fc) {
            py::gil_scoped_acquire gil;
            (*fn)(std::const_pointer_cast<FrameContext>(fc));
          });
        } else {
          throw py::type_error("add_module needs an irmocap.Module subclass instance or a callable(frame)");
        }
      }, py::arg("module"), py::arg("before") = "",
         "Add a Module (runs in the pipeline, every frame, in order) or a plain callable(frame), which\n"
         "is called off the hot path on the callback thread (a slow one misses frames: see stats).\n"
         "before: run the Module just before that stage, e.g. 'mocap' (after 'track' found the models,\n"
         "before the skeleton is fitted to them).")
      .def("on_frame", [](PySession& self, const py::function& callback) {
        if (self.started) throw py::value_error("on_frame: the session is already running");
        auto fn = GilSafe(callback);
        self.keep_alive.push_back(fn);
        self.get().OnFrameShared([fn](const std::shared_ptr<const FrameContext>& fc) {
          py::gil_scoped_acquire gil;
          (*fn)(std::const_pointer_cast<FrameContext>(fc));
        });
      }, py::arg("callback"))
      .def("learn_background", [](PySession& self, size_t camera, const py::array_t<uint8_t, py::array::c_style>& image) {
        if (image.ndim() != 2) throw py::value_error("image must be (H, W) uint8");
        self.get().detect_module().LearnBackground(
            camera, ImageView{image.data(), static_cast<int>(image.shape(1)), static_cast<int>(image.shape(0)),
                              static_cast<int>(image.shape(1))});
      }, py::arg("camera"), py::arg("image"), "teach the image filter the empty volume (needs filter=...)")
      .def("__enter__", [](PySession& self) -> PySession& { return self; }, py::return_value_policy::reference)
      .def("__exit__", [](PySession& self, const py::args&) {
        {
          py::gil_scoped_release release;
          self.get().Stop();
        }
        return false;
      })
      .def("__iter__", [](PySession& self) -> PySession& {
        if (!self.started) {
          self.get().EnableIteration();
          py::gil_scoped_release release;
          self.get().Start();
          self.started = true;
        }
        return self;
      }, py::return_value_policy::reference)
      .def("__next__", [](PySession& self) {
        std::shared_ptr<const FrameContext> fc;
        {
          py::gil_scoped_release release;
          fc = self.get().Next();
        }
        if (!fc) throw py::stop_iteration();
        return std::const_pointer_cast<FrameContext>(fc);
      })
      .def("run", [](PySession& self) {
        if (self.started) throw py::value_error("run: the session was already started");
        self.started = true;
        py::gil_scoped_release release;
        self.get().Start();
        self.get().Wait();
      }, "process the whole source (modules and callbacks see every frame they can), then return")
      .def("start", [](PySession& self) {
        self.started = true;
        py::gil_scoped_release release;
        self.get().Start();
      }, "start the source and the pipeline and return (frames go to the on_frame callbacks); again after stop()")
      .def("stop", [](PySession& self) {
        py::gil_scoped_release release;
        self.get().Stop();
      })
      .def_property("paused", [](PySession& self) { return self.get().IsPaused(); },
                    [](PySession& self, bool paused) { self.get().SetPaused(paused); },
                    "transport: while True the pipeline takes no frame (a replay waits), except step()")
      .def("step", [](PySession& self, uint64_t frames) { self.get().Step(frames); }, py::arg("frames") = 1,
           "while paused: let `frames` more frame sets through the pipeline")
      .def("set_pacing", [](PySession& self, bool paced, double speed) { self.get().SetPacing(paced, speed); },
           py::arg("paced"), py::arg("speed") = 1.0,
           "replay at the recorded rate x speed (paced) or as fast as possible, from the next frame on")
      .def_property_readonly("paced", [](PySession& self) { return self.get().source().Paced(); })
      .def_property_readonly("speed", [](PySession& self) { return self.get().source().Speed(); })
      .def_property_readonly("running", [](PySession& self) { return self.get().IsRunning() && !self.get().Finished(); },
                             "started, not stopped, and the source has not ended")
      .def_property_readonly("finished", [](PySession& self) { return self.get().Finished(); },
                             "the source ended and every frame was processed (stop(), seek(0), start() replays)")
      .def("close", &PySession::Close)
      .def("seek", [](PySession& self, uint64_t frame) {
        py::gil_scoped_release release;
        self.get().Seek(frame);
      }, py::arg("frame"))
      .def_property_readonly("rig", [](PySession& self) { return self.get().rig(); })
      .def_property_readonly("frame_count", [](PySession& self) -> py::object {
        auto count = self.get().source().FrameCount();
        return count ? py::cast(*count) : py::none();
      })
      .def_property_readonly("nominal_fps", [](PySession& self) { return self.get().source().NominalFps(); },
                             "the source's frame rate (recorded, simulated or negotiated with the cameras)")
      .def_property_readonly("module_names", [](PySession& self) { return self.get().pipeline().ModuleNames(); })
      .def_property_readonly("actor_names", [](PySession& self) {
        const MultiActorModule* actors = self.get().multi_actor_module();
        return actors ? actors->actor_names() : std::vector<std::string>{};
      }, "the actors' names in their order (Session(actors=...)); empty otherwise")
      .def_property_readonly("model_warnings", [](PySession& self) {
        const MultiActorModule* actors = self.get().multi_actor_module();
        return actors ? actors->problems() : std::vector<std::string>{};
      }, "models recognition could confuse, in words: one actor's with another's, a prop with an actor's\n"
         "model or another prop (Session(actors=...)); tracking keeps them apart once found")
      .def_property_readonly("models", [](PySession& self) {
        Session& s = self.get();
        if (const MultiActorModule* actors = s.multi_actor_module()) return actors->models();
        if (MocapModule* mocap = s.mocap_module()) return mocap->models();
        if (TrackModule* track = s.track_module()) return track->models();
        return std::vector<RigidModel>{};
      }, "the rigid models in the order of fc.models: every actor's ('name:model'), then the props; or the models")
      .def_property_readonly("stream_description", [](PySession& self) {
        Session& s = self.get();
        if (const MultiActorModule* actors = s.multi_actor_module())
          return DescribeStream(actors->models(), actors->actor_names());
        if (MocapModule* mocap = s.mocap_module()) return DescribeStream(mocap->models(), true);
        if (TrackModule* track = s.track_module()) return DescribeStream(track->models(), false);
        return DescribeStream({}, false);
      }, "what the streams name for this session: its models (rigid bodies, in fc.models order) and a skeleton\n"
         "per actor (the actors' names; 'actor' for a session of one)")
      .def_property(
          "mocap_config",
          [](PySession& self) -> py::object {
            MocapModule* mocap = self.get().mocap_module();
            return mocap ? py::cast(mocap->config()) : py::none();
          },
          [](PySession& self, const MocapConfig& config) {
            MocapModule* mocap = self.get().mocap_module();
            if (!mocap && self.get().multi_actor_module())
              throw py::value_error("a session of several actors takes each actor's configuration when opened "
                                    "(actors=...); changing it while running is for one actor (mocap=...)");
            if (!mocap) throw py::value_error("this session has no actor: open it with models=... and mocap=...");
            mocap->SetConfig(config);
          },
          "the actor's MocapConfig (None without one); assign a new one to tune the running fitter\n"
          "(it applies from the next frame)")
      .def_property_readonly("stats", [](PySession& self) {
        const SessionStats s = self.get().Stats();
        py::dict d;
        d["frames_processed"] = s.frames_processed;
        d["callback_delivered"] = s.callback_delivered;
        d["callback_dropped"] = s.callback_dropped;
        d["context_pool_growth"] = s.context_pool_growth;
        d["source_delivered"] = s.source.delivered;
        d["source_dropped"] = s.source.dropped;
        d["source_pool_underruns"] = s.source.pool_underruns;
        d["source_incomplete_sets"] = s.source.incomplete_sets;
        d["source_late_frames"] = s.source.late_frames;
        d["source_failed_buffers"] = s.source.failed_buffers;
        d["source_incomplete_buffers"] = s.source.incomplete_buffers;
        d["source_cameras_lost"] = s.source.cameras_lost;
        d["source_cameras_recovered"] = s.source.cameras_recovered;
        d["source_rejected_blobs"] = s.source.rejected_blobs;
        d["source_rejected_images"] = s.source.rejected_images;
        d["source_late_images"] = s.source.late_images;
        return d;
      })
      .def_property_readonly("camera_drift", [](PySession& self) -> py::object {
        const DriftModule* drift = self.get().drift_module();
        if (!drift) return py::none();
        return DriftStatusToDict(drift->Status(), self.get().rig());
      }, "each camera's pose against the others' markers (the 'drift' stage): {'cameras': [{name, state\n"
         "('untested', 'learning', 'steady', 'drifted'), shift_px, significance, baseline_rms_px, rms_px,\n"
         "samples, drifted_at_s}], 'pair_only', 'inconsistent', 'inconsistent_at_s'}; None without the stage")
      .def("source_events", [](PySession& self) { return self.get().TakeSourceEvents(); },
           "events of a live source since the last call (irmocap.SourceEvent: camera lost / recovered, incomplete\n"
           "sets, late or dropped frames), oldest first")
      .def_property_readonly("camera_stats", [](PySession& self) {
        py::dict out;
#if IRMOCAP_WITH_ARAVIS
        const auto* aravis = dynamic_cast<const AravisSource*>(&self.get().source());
        if (!aravis) return out;
        for (const AravisSourceCameraStats& c : aravis->CameraStats()) {
          py::dict d;
          d["frames"] = c.stats.frames;
          d["failed_buffers"] = c.stats.failed_buffers;
          d["incomplete_buffers"] = c.stats.incomplete_buffers;
          d["capture_underruns"] = c.stats.capture_underruns;
          d["stream_underruns"] = c.stats.stream_underruns;
          d["lost"] = c.stats.lost;
          d["recovered"] = c.stats.recovered;
          d["connected"] = c.stats.connected;
          d["clock_offset_ns"] = c.stats.clock_offset_ns;
          out[py::str(c.name)] = d;
        }
#else
        (void)self;  // no live Aravis source in this build
#endif
        return out;
      }, "per-camera counters of a live (Aravis) source: {camera name: {frames, failed_buffers, lost, ...}}; {} otherwise");
}

}  // namespace irmocap::bindings
