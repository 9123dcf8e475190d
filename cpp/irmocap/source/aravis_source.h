#pragma once
// AravisSource: N GigE Vision / USB3 Vision cameras (Aravis) as one FrameSource of
// synchronized frame sets.
//
// Threads: one capture thread per camera (AravisCamera) converts frames and hands them to a
// FrameSetSynchronizer; the FrameSource producer thread takes the sets out and delivers them
// (queue policy: drop the oldest when the consumer is slow, the cameras do not wait). In
// software-trigger mode one more thread sends TriggerSoftware to every camera at the rate.
// The images are not copied on the way: a set's frames hold the cameras' capture buffers.
//
// Buffers per camera: `stream_buffers` Aravis buffers plus a capture ring of
// pool_size + max_pending + 2 8-bit images (every set in flight plus every frame the
// synchronizer may hold), allocated at Open().
//
// Camera loss: a camera that sends nothing for loss_timeout_ns (default 150 ms) or stops
// answering is reported (kCameraLost event). With on_camera_loss = kContinue the sets go on
// without it (its Frame is !valid and has no image; reconstruction uses the cameras present),
// and when it answers again it is re-opened with the same settings (kCameraRecovered). With
// kStop the source ends with a CameraLostError naming the camera.
//
// Spec strings (Session source = "aravis:..."):
//   aravis:<id>[,<id>...][?key=value&...]     id = serial number, Aravis device id or IP
//   aravis:cam0=<id>,cam1=<id>                names the cameras as in the rig (default: the id)
// keys: pixel_format, region (x,y,width,height), exposure_us, gain, fps (free-running rate),
//   trigger (free | software | LineN), trigger_hz (software), sync (timestamp | frame_id),
//   tolerance_ms, max_wait_ms, incomplete (deliver | drop), on_loss (continue | stop),
//   loss_timeout_ms, reconnect_ms, stream_buffers, link_mbps, clock (per_camera | shared),
//   feature.<GenICam name>=<value> (any further feature, set as text)
#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "irmocap/source/aravis_camera.h"
#include "irmocap/source/frame_set_synchronizer.h"
#include "irmocap/source/frame_source.h"

namespace irmocap {


struct AravisCameraSpec {
  std::string name;  // rig camera name
  std::string id;    // serial number, Aravis device id or IP address
};

struct AravisSourceOptions {
  std::vector<AravisCameraSpec> cameras;
  AravisCameraOptions camera;       // the same settings for every camera
  SynchronizerOptions sync;         // how frames become sets
  CameraLossPolicy on_camera_loss = CameraLossPolicy::kContinue;
  double software_trigger_hz = 0.0;  // trigger = kSoftware: the rate the source triggers at
  // The cameras' clocks are one (PTP, or fake cameras on this host): one clock fit for all
  // (see CameraClockDomain). false: each camera's clock is fitted on its own.
  bool shared_clock = false;
  void Check() const;  // throws std::invalid_argument
};

// "cam0=CAM1,127.0.0.2?fps=100&on_loss=stop" (the part after "aravis:") -> options.
// Throws std::invalid_argument naming the bad key or value and the accepted ones.
AravisSourceOptions ParseAravisSpec(const std::string& spec);

struct AravisSourceCameraStats {
  std::string name;
  AravisCameraStats stats;
};

class AravisSource : public FrameSource {
 public:
  explicit AravisSource(AravisSourceOptions options, SourceOptions source_options = LiveSourceOptions());
  ~AravisSource() override;

  // Live defaults: drop the oldest queued set when the consumer is slow.
  static SourceOptions LiveSourceOptions();

  double NominalFps() const override;
  std::string Describe() const override;
  std::vector<SourceEvent> TakeEvents() override;
  std::vector<AravisSourceCameraStats> CameraStats() const;
  SyncStats SynchronizerStats() const;
  const AravisSourceOptions& options() const { return aravis_options_; }

 protected:
  void OpenImpl() override;
  void CloseImpl() override;
  void StartImpl() override;
  void StopImpl() override;
  void InterruptImpl() override;
  bool ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) override;
  bool DiscardNext() override;
  void AddBackendStats(SourceStats& stats) const override;

 private:
  class Listener;
  // Waits for the next set (or an interrupt / a fatal loss); false when interrupted.
  bool WaitForSet();
  void PushEvent(SourceEventKind kind, int camera, std::string message);
  void DrainSyncEvents();  // under mutex_
  void TriggerLoop(std::stop_token stop);

  AravisSourceOptions aravis_options_;
  std::vector<std::unique_ptr<AravisCamera>> cameras_open_;
  std::unique_ptr<Listener> listener_;
  std::jthread trigger_thread_;

  mutable std::mutex mutex_;  // synchronizer, events, flags
  std::condition_variable changed_;
  std::unique_ptr<FrameSetSynchronizer> sync_;
  SyncedSet ready_;            // producer thread: the set being delivered
  std::vector<SyncEvent> sync_events_;
  std::vector<SourceEvent> events_;
  uint64_t events_dropped_ = 0;
  bool interrupted_ = false;
  std::string fatal_;  // set when a camera is lost under kStop
  uint64_t cameras_lost_ = 0, cameras_recovered_ = 0;
};

}  // namespace irmocap
