// Camera nodes over Cyclone DDS (`irmocap node`); the solver's side is Session(source="dds:...").
#include "common.h"
#include "irmocap/engine/session.h"
#include "irmocap/util/build_config.h"
#include "irmocap/util/clock.h"
#if IRMOCAP_WITH_DDS
#include "irmocap/dds/camera_node.h"
#include "irmocap/engine/dds_results_module.h"
#endif

namespace irmocap::bindings {

void BindDds(py::module_& m) {
  m.def(
      "dds_results",
      [](int domain, const std::string& world_frame, double wait_for_subscriber_s) -> std::shared_ptr<Module> {
#if IRMOCAP_WITH_DDS
        ResultsPublisherOptions options;
        options.domain = domain;
        options.world_frame = world_frame;
        options.wait_for_subscriber_s = wait_for_subscriber_s;
        py::gil_scoped_release release;
        return std::make_shared<DdsResultsModule>(options);
#else
        (void)domain, (void)world_frame, (void)wait_for_subscriber_s;
        throw std::runtime_error(
            "this irmocap was built without Cyclone DDS (IRMOCAP_WITH_DDS=OFF or cyclonedds-dev missing): install "
            "cyclonedds-dev and cyclonedds-tools and rebuild to publish results on DDS");
#endif
      },
      py::arg("domain"), py::arg("world_frame") = "world", py::arg("wait_for_subscriber_s") = 0.0,
      "A module that publishes every frame's results on DDS `domain` with ROS 2 names and types:\n"
      "rt/irmocap/markers (geometry_msgs/msg/PoseArray, the confirmed markers), rt/irmocap/skeleton\n"
      "(PoseArray, the 20 joints in JOINT_NAMES order, NaN where not found) and rt/tf (tf2_msgs/msg/TFMessage,\n"
      "world_frame -> each found model); metres, REP 103. session.add_module(irmocap.dds_results(17)).\n"
      "wait_for_subscriber_s: first wait up to that long for a reader on every topic.");

  m.def(
      "run_camera_node",
      [](const std::string& source, const std::string& rig, int domain, std::vector<std::string> cameras, bool paced,
         double wait_for_solver_s, uint64_t max_frames, int64_t clock_start_ns, py::object keep_going,
         double max_image_hz, const std::string& record, const std::string& record_format, bool overwrite,
         int realtime_priority, bool lock_memory) -> py::dict {
#if IRMOCAP_WITH_DDS
        CameraNodeOptions options;
        options.realtime.priority = realtime_priority;
        options.realtime.lock_memory = lock_memory;
        options.realtime.Check();  // before opening anything
        options.domain = domain;
        options.cameras = std::move(cameras);
        options.wait_for_solver_s = wait_for_solver_s;
        options.max_frames = max_frames;
        options.clock_start_ns = clock_start_ns;
        options.max_image_hz = max_image_hz;
        SourceOptions source_options;
        source_options.paced = paced;
        source_options.realtime = options.realtime;  // its capture thread too
        if (!record.empty()) {
          IRMOCAP_THROW_CHECK(record_format == "png" || record_format == "ffv1")
              << "record_format is png or ffv1, got '" << record_format << "'";
          options.record_folder = record;
          options.record.storage = record_format == "png" ? ImageStorage::kPng : ImageStorage::kFfv1;
          options.record.overwrite = overwrite;
          // The recorder holds the source's pooled buffers while it writes.
          source_options.pool_size = Recorder::RecommendedPoolSize(source_options.queue_size, options.record.queue_frames);
        }
        const Rig loaded = Rig::Load(rig);
        CameraNode node(OpenSource(source, source_options), loaded, options);
        const int64_t ready_ns = SteadyNowNs();  // the source open (a preloaded take in memory)
        bool matched = false;
        {
          py::gil_scoped_release release;
          matched = node.Run([&] {
            if (keep_going.is_none()) return true;
            py::gil_scoped_acquire acquire;
            if (PyErr_CheckSignals() != 0) throw py::error_already_set();
            return keep_going().cast<bool>();
          });
        }
        const CameraNodeStats stats = node.Stats();
        py::dict out;
        out["solver_found"] = matched;
        out["sets"] = stats.sets;
        out["samples"] = stats.samples;
        out["bytes"] = stats.bytes;
        out["blobs"] = stats.blobs;
        out["images"] = stats.images;
        out["image_bytes"] = stats.image_bytes;
        out["detect_s"] = stats.detect_ns * 1e-9;
        out["publish_s"] = stats.publish_ns * 1e-9;
        out["behind_ms_mean"] = stats.sets > 0 ? stats.behind_ns_total * 1e-6 / static_cast<double>(stats.sets) : 0.0;
        out["behind_ms_max"] = stats.behind_ns_max * 1e-6;
        out["behind_ms_p50"] = stats.BehindPercentileNs(0.50) * 1e-6;
        out["behind_ms_p99"] = stats.BehindPercentileNs(0.99) * 1e-6;
        out["ready_ns"] = ready_ns;
        out["source_dropped"] = node.source().Stats().dropped;
        if (!record.empty()) {
          py::dict recording;
          recording["written"] = stats.recording.written;
          recording["dropped"] = stats.recording.dropped;
          recording["source_lost"] = stats.recording.source_lost;
          recording["error"] = stats.recording.error;
          recording["folder"] = stats.recording.folder.string();
          out["recording"] = recording;
        }
        out["node"] = node.Name();
        return out;
#else
        (void)source, (void)rig, (void)domain, (void)cameras, (void)paced, (void)wait_for_solver_s, (void)max_frames,
            (void)clock_start_ns, (void)keep_going, (void)max_image_hz, (void)record, (void)record_format, (void)overwrite,
            (void)realtime_priority, (void)lock_memory;
        throw std::runtime_error(
            "this irmocap was built without Cyclone DDS (IRMOCAP_WITH_DDS=OFF or cyclonedds-dev missing): install "
            "cyclonedds-dev and cyclonedds-tools and rebuild to run camera nodes");
#endif
      },
      py::arg("source"), py::arg("rig"), py::arg("domain"), py::arg("cameras") = std::vector<std::string>{},
      py::arg("paced") = false, py::arg("wait_for_solver_s") = 0.0, py::arg("max_frames") = 0,
      py::arg("clock_start_ns") = 0, py::arg("keep_going") = py::none(), py::arg("max_image_hz") = 5.0,
      py::arg("record") = "", py::arg("record_format") = "png", py::arg("overwrite") = false,
      py::arg("realtime_priority") = 0, py::arg("lock_memory") = false,
      "A camera node (`irmocap node`): opens `source`, detects each camera's blobs with `rig` and publishes them on\n"
      "DDS `domain` until the source ends (or max_frames sets, or keep_going() returns False; checked every 50 ms).\n"
      "wait_for_solver_s: first wait that long for a subscriber (Session(source='dds:...')). clock_start_ns:\n"
      "simulated cameras on one shared clock (time.monotonic_ns() of the take's first frame; a late node starts\n"
      "at the current frame). max_image_hz: the most images a second it sends of a camera a solver asks images\n"
      "of (dds:...&images=N; 0: none). record: also record its cameras' images into this session folder\n"
      "(record_format png or ffv1; overwrite replaces it): they replay to the same blobs. realtime_priority 1-99:\n"
      "the node's loop (this thread, while it runs) and its source's thread under SCHED_FIFO (0: off); lock_memory:\n"
      "mlockall; refused by the OS, one warning on stderr and the node runs normally. Returns counters:\n"
      "{solver_found, sets, samples, bytes, blobs, images, image_bytes, detect_s, publish_s, behind_ms_mean, behind_ms_max, behind_ms_p50,\n"
      "behind_ms_p99 (clock_start_ns: how long after its due time a set went out; the percentiles in 10 us bins, up to 100 ms), ready_ns\n"
      "(the steady clock once the source was open: a preloaded take in memory), source_dropped, node, recording (with record: {written,\n"
      "dropped, source_lost, error, folder})}.");
}

}  // namespace irmocap::bindings
