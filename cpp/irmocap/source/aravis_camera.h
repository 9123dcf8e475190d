#pragma once
// One GigE Vision / USB3 Vision camera through Aravis 0.8: open by id, configure through
// GenICam features, capture on its own thread, notice loss and re-open.
//
// Buffers. The Aravis stream owns `stream_buffers` buffers of the camera's payload size
// (allocated at open). The capture thread pops a filled one, converts it to 8-bit grey into a
// free buffer of the camera's capture ring (`capture_buffers` FrameBuffers, allocated at open)
// and pushes the Aravis buffer straight back, so the stream only runs dry when this thread
// stalls (Aravis counts that: stream_underruns). The ring buffer goes to the listener and
// returns to the ring when the last frame set using it is released; no free ring buffer means
// the frame is dropped (capture_underruns). No allocation per frame after the first frames.
//
// Timestamps (host steady clock, mid-exposure). Aravis gives each buffer the camera's
// timestamp (device clock in ns) and a system timestamp (host wall clock when the frame
// arrived), which is moved to the steady clock. receive - camera = clock offset + transfer
// delay; the smallest value over the last `kOffsetWindow` frames is the frame that waited
// least, so offset = that minimum - the transfer time of one payload at `link_bits_per_s`
// (the delay no frame can avoid). The window follows clock drift (tens of ppm: microseconds
// over the window). host mid-exposure = camera + offset + exposure/2 (GenICam cameras stamp
// the start of exposure; set timestamp_at_exposure_end for cameras that stamp the end).
// We fit the offset rather than use the arrival time directly because arrival jitters with
// the network and the host scheduler (milliseconds) while the camera clock does not; the
// price is a constant error of the latency the minimum cannot see (< 0.1 ms on a quiet link).
// A camera without timestamps (0) gets arrival - transfer - exposure/2.
// Cameras whose clocks are one (PTP-synchronized GigE Vision cameras, or fake cameras on one
// host) share a CameraClockDomain: one offset, the smallest over all of them, so their
// relative timing stays exactly the cameras' own even when one camera's frames always travel
// longer than another's (a per-camera fit would add that difference to its timestamps).
//
// Loss. The camera is lost when no frame came for `loss_timeout_ns` or Aravis reports
// "control-lost" (heartbeat failed). The capture thread then drops the device (no request is
// sent to a dead camera), tells the listener, and tries to re-open it by the same id every
// `reconnect_interval_ns`, configured as before; the first frame after that is "recovered".
// Releasing the dead connection waits for Aravis' control-channel retries (about 7.5 s with
// Aravis 0.8 defaults, less once the camera answers again); that happens on a background
// thread (joined at process exit), so Stop()/Close() do not wait for it. Re-opening does: the
// release's "leave control" write would otherwise take control from the new connection on a
// camera that knows its controller by address alone. A re-opened camera is back (recovered)
// once it has delivered 5 frames; until then, and for 1 s after, a gap is a loss only past 1 s
// (its stream settling). Every loss message gives the gap and the frames since the camera was
// (re-)opened. A re-opened camera that stalls before it is back is not lost a second time: it
// is dropped and re-opened quietly (it never came back).
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "irmocap/source/camera_device_info.h"
#include "irmocap/source/frame_set_synchronizer.h"
#include "irmocap/source/mono_pixels.h"

namespace irmocap {

// Cameras Aravis finds on every interface (GigE Vision, USB3 Vision). Never throws; an empty
// list when there are none.
std::vector<CameraDeviceInfo> ListAravisCameras();
// Adds Aravis' in-process fake camera (id "Fake_1", serial "1", no network) to the cameras
// found from now on: for tests and demos without hardware. It has the same GenICam features
// as arv-fake-gv-camera (no Mono10/12, trigger lines Line0 and Software only).
void EnableAravisFakeInterface();

enum class TriggerMode : uint8_t {
  kFreeRunning = 0,  // the camera runs at frame_rate_hz (TriggerMode = Off)
  kHardware = 1,     // a pulse on an input line starts each frame (TriggerSource = trigger_line)
  kSoftware = 2,     // the source sends TriggerSoftware to every camera at software_trigger_hz
};
const char* ToString(TriggerMode mode);

struct AravisCameraOptions {
  std::string pixel_format = "Mono8";  // a MonoPixelFormat name; converted to 8-bit grey
  // Region of interest in sensor pixels; all 0 = keep the camera's current region (a width or
  // height of 0 beside other values keeps that one). Re-opening after a loss sets the same.
  int x = 0, y = 0, width = 0, height = 0;
  double exposure_us = 0.0;    // 0: leave the camera's setting
  double gain = -1.0;          // < 0: leave the camera's setting (units are the camera's)
  double frame_rate_hz = 0.0;  // free-running only; 0: leave the camera's setting
  TriggerMode trigger = TriggerMode::kFreeRunning;
  std::string trigger_line = "Line0";          // hardware trigger input (GenICam TriggerSource)
  std::string trigger_activation = "RisingEdge";  // hardware trigger edge, if the camera has the feature
  // Further GenICam features, set in this order as strings (e.g. {"BlackLevel", "4"}).
  std::vector<std::pair<std::string, std::string>> features;
  size_t stream_buffers = 8;    // Aravis stream buffers (payload size each)
  size_t capture_buffers = 16;  // 8-bit capture ring (see above); the source sizes it
  double link_bits_per_s = 1e9;  // for the transfer delay of the timestamp fit (GigE: 1e9)
  bool timestamp_at_exposure_end = false;
  int64_t loss_timeout_ns = 150'000'000;
  int64_t reconnect_interval_ns = 250'000'000;
  void Check() const;  // throws std::invalid_argument
};

// The clock fit shared by cameras on one clock (see above). Thread-safe.
class CameraClockDomain {
 public:
  explicit CameraClockDomain(size_t num_cameras) : minimum_ns_(num_cameras, kNone) {}
  // Camera `camera`'s smallest receive - camera time now; returns the domain's smallest.
  int64_t Update(size_t camera, int64_t minimum_ns);
  void Forget(size_t camera);  // a restarted camera's clock may have jumped

 private:
  static constexpr int64_t kNone = INT64_MAX;
  std::mutex mutex_;
  std::vector<int64_t> minimum_ns_;
};

struct AravisCameraStats {
  uint64_t frames = 0;              // converted frames handed on
  uint64_t failed_buffers = 0;      // buffers with an error status
  uint64_t incomplete_buffers = 0;  // buffers with missing packets / wrong size
  uint64_t capture_underruns = 0;   // no free capture-ring buffer: frame dropped
  uint64_t stream_underruns = 0;    // Aravis: a frame came while the stream had no buffer
  uint64_t lost = 0;
  uint64_t recovered = 0;
  bool connected = false;
  int64_t clock_offset_ns = 0;      // host steady - camera clock, as fitted
};

// What a camera tells its owner; called on the camera's capture thread.
struct AravisCameraListener {
  virtual ~AravisCameraListener() = default;
  virtual void OnFrame(size_t camera, SyncFrame frame) = 0;
  virtual void OnDropped(size_t camera, const std::string& reason) = 0;
  virtual void OnLost(size_t camera, const std::string& reason) = 0;
  virtual void OnRecovered(size_t camera) = 0;
};

class AravisCamera {
 public:
  // `name` is the rig camera name, `id` what to open: serial number, Aravis device id or IP.
  // `clock`: the cameras on one clock (nullptr: this camera's clock is its own).
  AravisCamera(size_t index, std::string name, std::string id, AravisCameraOptions options,
               std::shared_ptr<CameraClockDomain> clock = nullptr);
  ~AravisCamera();
  AravisCamera(const AravisCamera&) = delete;
  AravisCamera& operator=(const AravisCamera&) = delete;

  // Finds, opens and configures the camera; throws std::runtime_error naming the camera and
  // the feature when something is missing or refused.
  void Open();
  void StartCapture(AravisCameraListener* listener);  // acquisition + capture thread
  void StopCapture();
  void Close();
  // Sends TriggerSoftware (software trigger mode); false if the camera is not connected.
  bool SoftwareTrigger();

  const std::string& name() const { return name_; }
  const std::string& id() const { return id_; }
  // "CAM1 (127.0.0.1)": the camera in messages.
  std::string Label() const;
  int width() const { return width_; }
  int height() const { return height_; }
  double frame_rate_hz() const { return frame_rate_hz_; }
  const CameraDeviceInfo& info() const { return info_; }
  AravisCameraStats Stats() const;

 private:
  struct Device;  // the Aravis objects of one connection
  std::unique_ptr<Device> Connect();  // opens, configures, allocates; throws
  void Configure(Device& device);
  void CaptureLoop(std::stop_token stop);
  bool CaptureOne(Device& device, int64_t* last_frame_ns, int64_t loss_timeout_ns);  // false: lost
  void ResetClockFit();
  uint64_t FramesSoFar() const {
    std::lock_guard lock(stats_mutex_);
    return stats_.frames;
  }
  int64_t FitHostTime(int64_t camera_ns, int64_t receive_ns);

  size_t index_;
  std::string name_, id_;
  AravisCameraOptions options_;
  std::shared_ptr<CameraClockDomain> clock_;
  MonoPixelFormat format_ = MonoPixelFormat::kMono8;
  CameraDeviceInfo info_;
  int width_ = 0, height_ = 0;
  double frame_rate_hz_ = 0.0;
  int64_t transfer_ns_ = 0;
  double exposure_us_ = 0.0;

  mutable std::mutex device_mutex_;  // guards device_ against the trigger thread
  std::unique_ptr<Device> device_;
  struct CaptureRing;
  std::unique_ptr<CaptureRing> ring_;
  AravisCameraListener* listener_ = nullptr;
  std::jthread thread_;

  static constexpr size_t kOffsetWindow = 64;
  std::vector<int64_t> offset_samples_;  // ring of receive - camera (kOffsetWindow)
  size_t offset_count_ = 0, offset_next_ = 0;
  uint64_t last_raw_id_ = 0, id_epoch_ = 0;
  bool have_raw_id_ = false;

  mutable std::mutex stats_mutex_;
  AravisCameraStats stats_;
};

}  // namespace irmocap
