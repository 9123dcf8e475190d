#pragma once
// Live cameras through V4L2 (USB/UVC webcams, IR-modified webcams, any /dev/videoN capture
// node): source spec "v4l2:/dev/video0,/dev/video1[?format=GREY&width=640&height=480&fps=120]".
//
// Each device is opened and negotiated in Open() (v4l2_device.h) and streams from then on
// (mmap buffers, 4 by default). One frame set = the freshest frame of every camera: the
// producer thread takes camera 0's next frame, then each other camera's; frames that queued
// up meanwhile are skipped to the newest (counted as `stale_skipped`) so that the set's images
// are close in time and latency does not build up. (USB webcams are not hardware-synchronized:
// the sets pair frames by arrival, and the per-camera timestamps say how far apart they are.)
//
// Pixels become the pipeline's 8-bit grey in the pool buffer, on the producer thread:
//   GREY   row copy (the driver's stride removed)                      ~0.05 ms per VGA frame
//   YUYV   the Y byte of every pixel (luma = grey)                     ~0.2 ms per VGA frame
//   MJPG   OpenCV imdecode(IMREAD_GRAYSCALE) (libjpeg decodes only the luma plane); this costs
//          ~1-2 ms per VGA frame on this machine (measured in irmocap_bench_record), so MJPG at
//          120 fps takes a good part of a core per camera: prefer GREY or YUYV where the camera
//          offers them at the rate you need.
//
// Timestamps: V4L2 buffer timestamps are CLOCK_MONOTONIC (V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC),
// the same clock as std::chrono::steady_clock on Linux, i.e. the host clock of the session;
// no conversion is needed. The driver stamps either the start of exposure
// (V4L2_BUF_FLAG_TSTAMP_SRC_SOE) or the end of the frame (EOF, e.g. when the last USB packet
// arrived). Mid-exposure time = SOE + exposure/2, or EOF - exposure/2 (the sensor's readout time
// is not known and not subtracted). The exposure is V4l2SourceOptions::exposure_ms, else the
// camera's V4L2_CID_EXPOSURE_ABSOLUTE, else one frame period (the longest it can be). A driver
// without monotonic timestamps gets the host time of the dequeue instead.
//
// Counters (per camera, V4l2Source::CameraStats): buffers with the driver's error flag
// (`failed_buffers`), frames shorter than a full image or undecodable MJPG (`incomplete_buffers`)
// and cameras that delivered nothing within frame_timeout_ms (`timeouts`: that camera's frame is
// marked invalid in the set). All of them are requeued and waited for again. A device that
// vanishes while streaming (ENODEV: unplugged) ends the stream with a DeviceError naming it.
// The frame pool and queue drop like every live source (FrameSource, SourceStats).
#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "irmocap/source/frame_source.h"
#include "irmocap/source/v4l2_device.h"

namespace irmocap {

struct V4l2SourceOptions {
  std::vector<std::string> devices;  // "/dev/video0", ...
  std::vector<std::string> names;    // camera names; default cam0, cam1, ... (the rig's names)
  uint32_t pixel_format = 0;         // 0 = auto (GREY > YUYV > MJPG); see ParsePixelFormat
  int width = 0, height = 0;         // 0: the device's current size
  double fps = 0.0;                  // 0: the device's current rate
  size_t buffers = 4;                // mmap buffers per device
  int frame_timeout_ms = 0;          // 0: 10 frame periods, at least 500 ms
  double exposure_ms = 0.0;          // 0: ask the camera (see the header comment)
  bool skip_to_latest = true;        // take the newest queued frame of each camera
  void Check() const;                // throws std::invalid_argument
};

// "/dev/video0,/dev/video1?format=GREY&width=640&height=480&fps=120&buffers=4&names=a,b"
// (the part after "v4l2:"). Throws std::invalid_argument naming the bad key or value.
V4l2SourceOptions ParseV4l2Spec(const std::string& text);

struct V4l2CameraStats {
  uint64_t captured = 0;            // frames that went into a frame set
  uint64_t failed_buffers = 0;      // V4L2_BUF_FLAG_ERROR
  uint64_t incomplete_buffers = 0;  // short uncompressed frame or undecodable MJPG
  uint64_t timeouts = 0;            // no frame within frame_timeout_ms (frame marked invalid)
  uint64_t stale_skipped = 0;       // older queued frames passed over for a newer one
};

// Converts one captured V4L2 frame to 8-bit grey in `out` (sized width x height of `format`).
// Returns false if the data is too short or (MJPG) does not decode to that size.
bool ConvertToGrey(const V4l2NegotiatedFormat& format, const uint8_t* data, size_t bytes, FrameBuffer& out);

class V4l2Source : public FrameSource {
 public:
  // `io` is the system-call layer (the kernel unless a test passes a fake driver). The queue
  // policy is always kDropOldest: a camera cannot wait for a slow consumer.
  explicit V4l2Source(V4l2SourceOptions options, SourceOptions source_options = {},
                      std::shared_ptr<V4l2Io> io = V4l2Io::Kernel());
  ~V4l2Source() override;

  double NominalFps() const override;
  std::string Describe() const override;
  // Per camera, in camera order (valid after Open()).
  std::vector<V4l2CameraStats> CameraStats() const;
  std::vector<V4l2NegotiatedFormat> Formats() const;
  const V4l2SourceOptions& v4l2_options() const { return v4l2_options_; }

 protected:
  void OpenImpl() override;
  void CloseImpl() override;
  bool ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) override;

 private:
  // Fills `buffer` with camera c's next (freshest) frame; false after a timeout.
  bool Grab(size_t c, FrameBuffer& buffer, int64_t* mid_exposure_ns);

  V4l2SourceOptions v4l2_options_;
  std::shared_ptr<V4l2Io> io_;
  std::vector<std::unique_ptr<V4l2Device>> devices_;
  std::vector<int64_t> exposure_ns_;
  int timeout_ms_ = 1000;
  mutable std::mutex stats_mutex_;
  std::vector<V4l2CameraStats> stats_;
};

}  // namespace irmocap
