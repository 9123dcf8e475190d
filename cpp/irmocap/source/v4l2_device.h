#pragma once
// One V4L2 capture device (/dev/videoN) driven through the kernel API (linux/videodev2.h):
// format negotiation, mmap streaming buffers and dequeueing. The system calls go through
// V4l2Io, an interface with one method per call (open, ioctl, mmap, poll), so that the unit
// tests run the real negotiation and buffer logic against a fake driver.
//
//   V4l2Device device(io, "/dev/video0");
//   device.Open();                                  // QUERYCAP: a capture device with streaming?
//   device.Negotiate({kGrey, 640, 480, 120.0});     // ENUM_FMT, S_FMT (driver may adjust), S_PARM
//   device.StartStreaming(4);                       // REQBUFS, QUERYBUF + mmap, QBUF all, STREAMON
//   V4l2Capture frame;
//   if (device.Dequeue(timeout_ms, &frame) == DequeueStatus::kFrame) { ...; device.Requeue(frame); }
//   device.StopStreaming(); device.Close();          // STREAMOFF, munmap, REQBUFS 0, close
//
// Every failure is a DeviceError whose message names the device, the call, the errno text and
// what to do. A device that vanishes while streaming (ENODEV/EIO, unplugged) is reported by
// Dequeue() as kVanished, not thrown, so the caller decides.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <sys/types.h>
#include <vector>

#include "irmocap/util/check.h"

namespace irmocap {

// A device that cannot be used: missing node, not a camera, no supported format, unplugged.
class DeviceError : public FileError {
 public:
  using FileError::FileError;
};

// The system calls the V4L2 code makes. Return values follow the kernel's: >= 0 success,
// otherwise -errno (never the global errno, so a fake driver needs no global state).
class V4l2Io {
 public:
  virtual ~V4l2Io() = default;
  virtual int Open(const std::string& path) = 0;  // fd, or -errno
  virtual void Close(int fd) = 0;
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;  // 0 or -errno (EINTR retried by the caller)
  virtual void* Mmap(int fd, size_t length, off_t offset) = 0;      // nullptr on failure
  virtual void Munmap(void* address, size_t length) = 0;
  // Waits for a buffer: 1 when a buffer is ready or the device flags an error condition
  // (POLLERR/POLLHUP: the following DQBUF says which), 0 on timeout, or -errno.
  virtual int Poll(int fd, int timeout_ms) = 0;
  // The real system calls.
  static std::shared_ptr<V4l2Io> Kernel();
};

// FourCC codes of the formats the source converts to 8-bit grey.
uint32_t FourCc(char a, char b, char c, char d);
inline const uint32_t kPixelGrey = FourCc('G', 'R', 'E', 'Y');
inline const uint32_t kPixelYuyv = FourCc('Y', 'U', 'Y', 'V');
inline const uint32_t kPixelMjpeg = FourCc('M', 'J', 'P', 'G');
std::string FourCcToString(uint32_t fourcc);  // "GREY"; unprintable bytes as '?'
// "GREY", "grey", "YUYV", "MJPG"/"MJPEG" -> the code; 0 for "auto" or ""; throws std::invalid_argument otherwise.
uint32_t ParsePixelFormat(const std::string& text);

struct V4l2FormatRequest {
  uint32_t pixel_format = 0;  // 0: the best the device offers, GREY > YUYV > MJPG
  int width = 0;              // 0: the device's current size
  int height = 0;
  double fps = 0.0;           // 0: the device's current rate
};

struct V4l2FormatDescription {
  uint32_t pixel_format = 0;
  std::string description;  // the driver's text, e.g. "YUYV 4:2:2"
};

// What the driver agreed to (it may adjust size and rate; the format must be the one asked for).
struct V4l2NegotiatedFormat {
  uint32_t pixel_format = 0;
  int width = 0;
  int height = 0;
  int bytes_per_line = 0;
  size_t size_image = 0;    // bytes of a complete uncompressed frame (an upper bound for MJPG)
  double fps = 0.0;         // 0 when the driver does not report a rate
  bool size_adjusted = false;  // the driver gave another size than asked
  bool fps_adjusted = false;
};

// One dequeued buffer. `data` stays valid until Requeue().
struct V4l2Capture {
  uint32_t index = 0;
  const uint8_t* data = nullptr;
  size_t bytes_used = 0;
  uint32_t sequence = 0;
  uint32_t flags = 0;           // V4L2_BUF_FLAG_*
  int64_t timestamp_ns = 0;     // the driver's timestamp (CLOCK_MONOTONIC when monotonic_timestamp)
  bool monotonic_timestamp = false;
  bool start_of_exposure = false;  // V4L2_BUF_FLAG_TSTAMP_SRC_SOE: taken when the exposure began (else end of frame)
  bool error = false;              // V4L2_BUF_FLAG_ERROR: the driver says the data is corrupt
};

enum class DequeueStatus {
  kFrame,     // a buffer was dequeued (check its error flag and size)
  kTimeout,   // nothing within the timeout
  kVanished,  // the device is gone (unplugged, driver unloaded): ENODEV / EIO / POLLHUP
};

class V4l2Device {
 public:
  V4l2Device(std::shared_ptr<V4l2Io> io, std::string path);
  ~V4l2Device();
  V4l2Device(const V4l2Device&) = delete;
  V4l2Device& operator=(const V4l2Device&) = delete;

  // Opens the node and checks it is a streaming video capture device. A missing node gives
  // "no V4L2 device /dev/video0: ... (ls /dev/video*; is the camera plugged in / the driver loaded?)".
  void Open();
  void Close();
  std::vector<V4l2FormatDescription> Formats();  // VIDIOC_ENUM_FMT
  // Chooses the format (refusing one the device does not list, with the list in the message),
  // sets it and the frame rate; returns what the driver agreed to.
  V4l2NegotiatedFormat Negotiate(const V4l2FormatRequest& request);
  // Maps `buffer_count` buffers (the driver may grant more or fewer; at least 2 are needed),
  // queues them all and starts streaming.
  void StartStreaming(size_t buffer_count);
  void StopStreaming();
  // Waits up to timeout_ms for a filled buffer. Throws DeviceError on an unexpected error.
  DequeueStatus Dequeue(int timeout_ms, V4l2Capture* capture);
  // Gives a dequeued buffer back to the driver. False if the device vanished meanwhile.
  bool Requeue(const V4l2Capture& capture);

  // The exposure time from V4L2_CID_EXPOSURE_ABSOLUTE (units of 100 us); 0 when the camera
  // does not report one.
  double ExposureMs();

  const std::string& path() const { return path_; }
  const std::string& card() const { return card_; }  // the driver's name of the camera
  const V4l2NegotiatedFormat& format() const { return format_; }
  size_t BufferCount() const { return buffers_.size(); }
  bool IsStreaming() const { return streaming_; }

 private:
  int Xioctl(unsigned long request, void* arg);  // retries EINTR
  [[noreturn]] void Fail(const std::string& call, int error, const std::string& advice) const;
  void UnmapBuffers();

  struct Mapping {
    void* address = nullptr;
    size_t length = 0;
  };
  std::shared_ptr<V4l2Io> io_;
  std::string path_;
  std::string card_;
  int fd_ = -1;
  bool streaming_ = false;
  V4l2NegotiatedFormat format_;
  std::vector<Mapping> buffers_;
};

}  // namespace irmocap
