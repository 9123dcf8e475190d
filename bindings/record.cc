// irmocap.Recording: records a running session (RecordModule, source/recorder.h) while it tracks.
#include "common.h"
#include "irmocap/engine/record_module.h"

namespace irmocap::bindings {
namespace {

py::dict StatusToDict(const RecorderStatus& s) {
  py::dict d;
  d["offered"] = s.offered;
  d["accepted"] = s.accepted;
  d["written"] = s.written;
  d["dropped"] = s.dropped;
  d["source_lost"] = s.source_lost;
  d["blank_images"] = s.blank_images;
  d["stored_uncompressed"] = s.stored_uncompressed;
  d["bytes_written"] = s.bytes_written;
  d["finished"] = s.finished;
  d["stopped_early"] = s.stopped_early;
  d["error"] = s.error;
  d["folder"] = s.folder.string();
  d["writer_cpu_s"] = s.writer_cpu_s;
  d["writer_cameras"] = s.writer_cameras;
  return d;
}

}  // namespace

void BindRecord(py::module_& m) {
  py::class_<RecordModule, Module, std::shared_ptr<RecordModule>>(
      m, "Recording",
      "Records a session into a session folder while it tracks (lossless PNG or FFV1; see ARCHITECTURE.md).\n\n"
      "    rec = irmocap.Recording('takes/walk', storage='png', frames=600)\n"
      "    session.add_module(rec)   # creates <folder>.partial now (FileError if the folder exists)\n"
      "    for fc in session:\n"
      "        if rec.done: break\n"
      "    status = rec.finish()     # commits the folder; status['error'] says why it stopped early\n\n"
      "The pipeline never waits for the disk: when the writers fall behind, frames are dropped for the\n"
      "recording and listed in dropped.csv (wait_when_full=True waits instead: for replayed sources).\n"
      "A live source needs source_options.pool_size >= queue_size + queue_frames + 4.")
      .def(py::init([](const std::filesystem::path& folder, const std::string& storage, const py::object& frames,
                       bool overwrite, int png_level, bool adaptive_png, size_t queue_frames, int writer_threads,
                       bool wait_when_full) {
             RecorderOptions o;
             if (storage == "png") {
               o.storage = ImageStorage::kPng;
             } else if (storage == "ffv1") {
               o.storage = ImageStorage::kFfv1;
             } else {
               throw py::value_error("storage must be 'png' or 'ffv1', got '" + storage + "'");
             }
             if (!frames.is_none()) {
               const auto n = frames.cast<long long>();
               if (n < 1) throw py::value_error("frames must be at least 1 (or None: no limit)");
               o.max_frames = static_cast<uint64_t>(n);
             }
             o.overwrite = overwrite;
             o.png_level = png_level;
             o.adaptive_png = adaptive_png;
             o.queue_frames = queue_frames;
             o.writer_threads = writer_threads;
             o.wait_when_full = wait_when_full;
             return std::make_shared<RecordModule>(folder, o);
           }),
           py::arg("folder"), py::kw_only(), py::arg("storage") = "png", py::arg("frames") = py::none(),
           py::arg("overwrite") = false, py::arg("png_level") = 1, py::arg("adaptive_png") = true,
           py::arg("queue_frames") = 16, py::arg("writer_threads") = 0, py::arg("wait_when_full") = false)
      .def_property_readonly("done", &RecordModule::Done, "frames recorded, or a failure stopped the recording")
      .def_property_readonly("status", [](const RecordModule& r) { return StatusToDict(r.Status()); })
      .def("finish", [](RecordModule& r) {
        RecorderStatus status;
        {
          py::gil_scoped_release release;
          status = r.Finish();
        }
        return StatusToDict(status);
      }, "write what is queued and commit the folder; returns the status (FileError if it cannot be committed)");
}

}  // namespace irmocap::bindings
