#pragma once
// CameraNode: `irmocap node` -- capture and detection on a camera's host. It takes the frame
// sets of a local source (live cameras, a replay, the simulator), detects each camera's blobs
// with the rig's intrinsics and mask (the same BlobDetector as the solver's detect stage) and
// publishes one CameraFrame per camera and set on a DDS domain (camera_frames.idl): the blobs with
// their detector columns, the mid-exposure time, frame ids and health. The solver reads them
// with Session(source = "dds:domain=N?cameras=..."), dds_source.h. On request (a solver's
// ImageRequest, e.g. the studio's) it also sends a camera's raw images, at most max_image_hz a
// second each, just before that set's camera frame. With a record folder it also records its
// cameras' images where they are captured (the Recorder, lossless): camera nodes send no pixels, so
// a take of a studio of nodes is recorded on the camera hosts, and each host's folder replays to
// the very blobs the node published.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/detect/blob_detector.h"
#include "irmocap/detect/image_filter.h"
#include "irmocap/source/frame_source.h"
#include "irmocap/source/recorder.h"
#include "irmocap/util/realtime.h"

namespace irmocap {

struct CameraNodeOptions {
  int domain = 0;
  std::vector<std::string> cameras;  // the source's cameras to publish; empty: all
  BlobDetectorOptions detector;
  bool use_filter = false;
  ImageFilterOptions filter;
  double wait_for_solver_s = 0.0;  // before starting the source: wait this long for a subscriber
  uint64_t max_frames = 0;         // stop after this many sets (0: until the source ends)
  double max_image_hz = 5.0;       // images sent a second per camera at most, whatever is asked (0: none)
  // Record the published cameras' images into this session folder (empty: no recording). The
  // recorder waits for the disk with a replay or the simulator, drops (dropped.csv) with live
  // cameras; the source's pool needs Recorder::RecommendedPoolSize() sets then.
  std::filesystem::path record_folder;
  RecorderOptions record;
  // Simulated cameras (replay, simulator) on one shared clock, like cameras on one trigger: the
  // steady-clock time (CLOCK_MONOTONIC, ns) at which the take's first frame is "exposed". Frame k
  // goes out at clock_start_ns + (its time - the first frame's time); a node started late begins
  // at the current frame (the source must be seekable). 0: the source's own pace.
  int64_t clock_start_ns = 0;
  // Run()'s thread (wait for the set, detect, publish) under SCHED_FIFO while it runs (util/realtime.h;
  // off by default). The source's own thread takes the source options' (run_camera_node sets both).
  RealtimeOptions realtime;
  void Check() const;
};

struct CameraNodeStats {
  uint64_t sets = 0;         // frame sets published
  uint64_t samples = 0;      // camera frames published
  uint64_t bytes = 0;        // serialized payload (XCDR1) estimate: fixed fields, names, blobs
  uint64_t blobs = 0;
  uint64_t images = 0;       // camera images sent on request
  uint64_t image_bytes = 0;  // their pixels
  int64_t detect_ns = 0;     // time spent detecting
  int64_t publish_ns = 0;    // time spent in dds_write
  // Shared clock only: how long after its due time each set went out (detection, and a node
  // that falls behind), summed and the largest.
  int64_t behind_ns_total = 0;
  int64_t behind_ns_max = 0;
  // ... and their distribution: sets per kBehindBinNs bin, the last bin for all beyond.
  static constexpr int64_t kBehindBinNs = 10'000;
  std::vector<uint64_t> behind_histogram;
  int64_t BehindPercentileNs(double q) const;  // the bin's upper edge; 0 without sets
  RecorderStatus recording;  // with a record folder: the recording's, after Run()
};

class CameraNode {
 public:
  // `rig` must have every published camera of `source` (by name, same image size).
  CameraNode(std::unique_ptr<FrameSource> source, const Rig& rig, CameraNodeOptions options);
  ~CameraNode();
  CameraNode(const CameraNode&) = delete;
  CameraNode& operator=(const CameraNode&) = delete;

  // Runs until the source ends, max_frames sets were published, or `keep_going()` (called about
  // every 50 ms) returns false; then tells the solver the stream ended. Returns false when no
  // subscriber appeared within wait_for_solver_s (nothing was published then).
  bool Run(const std::function<bool()>& keep_going);
  CameraNodeStats Stats() const;
  const FrameSource& source() const { return *source_; }
  std::string Name() const { return name_; }

 private:
  struct Impl;
  void ReadImageRequests();                        // the rate each camera's images are asked at
  void PublishImage(size_t k, const Frame& frame);  // if asked for and due
  std::unique_ptr<FrameSource> source_;
  CameraNodeOptions options_;
  std::vector<size_t> source_index_;  // per published camera: its index in the source's sets
  std::vector<Camera> cameras_;       // per published camera: the rig's camera
  std::string name_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace irmocap
