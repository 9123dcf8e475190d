#pragma once
// A fake V4L2 capture driver behind irmocap::V4l2Io, for the V4L2 unit tests: it answers the
// ioctls the way the kernel documents them (QUERYCAP, ENUM_FMT, G/S_FMT with size adjustment,
// G/S_PARM, REQBUFS, QUERYBUF, mmap, QBUF, DQBUF, STREAMON/OFF, G_CTRL) and delivers scripted
// frames into the buffers the application queued, in queue order. It can flag a buffer as
// corrupt, deliver a short one, wake poll() without a buffer (EAGAIN) and vanish (ENODEV).
#include <linux/videodev2.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "irmocap/source/v4l2_device.h"

namespace irmocap::testing {

struct FakeFrame {
  std::vector<uint8_t> bytes;   // the frame as the camera sends it (stride included)
  int64_t timestamp_ns = 0;
  bool error_flag = false;      // V4L2_BUF_FLAG_ERROR
  long bytes_used = -1;         // -1: bytes.size()
};

class FakeV4l2Driver : public V4l2Io {
 public:
  // Configuration (set before Open).
  std::string path = "/dev/video0";
  bool exists = true;
  uint32_t capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  std::vector<std::pair<uint32_t, std::string>> formats = {{V4L2_PIX_FMT_GREY, "8-bit Greyscale"}};
  int width = 640, height = 480;     // current size
  int size_step = 1;                 // S_FMT rounds sizes down to a multiple of this
  int max_width = 1920, max_height = 1080;
  int stride_padding = 0;            // bytesperline = width * bytes per pixel + padding
  bool can_set_rate = true;
  double max_fps = 120.0;
  uint32_t timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
  int exposure_100us = 0;            // 0: G_CTRL fails (no exposure control)
  uint32_t max_buffers = 32;

  // Runtime control (any thread).
  void Deliver(FakeFrame frame) {
    std::lock_guard lock(mutex_);
    pending_.push_back(std::move(frame));
  }
  void Vanish() {
    std::lock_guard lock(mutex_);
    vanished_ = true;
  }
  void SpuriousWakeups(int count) {
    std::lock_guard lock(mutex_);
    spurious_ += count;
  }

  // What the application did.
  std::vector<uint32_t> queued_order() const {
    std::lock_guard lock(mutex_);
    return queued_log_;
  }
  std::vector<uint32_t> dequeued_order() const {
    std::lock_guard lock(mutex_);
    return dequeued_log_;
  }
  uint32_t pixel_format() const {
    std::lock_guard lock(mutex_);
    return pixelformat_;
  }
  double fps() const {
    std::lock_guard lock(mutex_);
    return fps_;
  }
  bool streaming() const {
    std::lock_guard lock(mutex_);
    return streaming_;
  }
  size_t mapped() const {
    std::lock_guard lock(mutex_);
    return mapped_;
  }
  int BytesPerPixel() const { return pixelformat_ == V4L2_PIX_FMT_YUYV ? 2 : 1; }
  int BytesPerLine() const { return pixelformat_ == V4L2_PIX_FMT_MJPEG ? 0 : width * BytesPerPixel() + stride_padding; }

  int Open(const std::string& p) override {
    if (!exists || p != path) return -ENOENT;
    std::lock_guard lock(mutex_);
    if (pixelformat_ == 0) pixelformat_ = formats.empty() ? 0 : formats[0].first;
    return 7;
  }
  void Close(int) override {}
  void* Mmap(int, size_t length, off_t offset) override {
    std::lock_guard lock(mutex_);
    const size_t index = static_cast<size_t>(offset) >> 16;
    if (index >= buffers_.size() || length != buffers_[index].size()) return nullptr;
    ++mapped_;
    return buffers_[index].data();
  }
  void Munmap(void*, size_t) override {
    std::lock_guard lock(mutex_);
    --mapped_;
  }
  int Poll(int, int timeout_ms) override {
    {
      std::lock_guard lock(mutex_);
      if (vanished_) return 1;  // POLLERR | POLLHUP
      if (spurious_ > 0) return 1;
      FillLocked();
      if (!filled_.empty()) return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeout_ms, 20)));
    std::lock_guard lock(mutex_);
    FillLocked();
    return filled_.empty() ? 0 : 1;
  }

  int Ioctl(int, unsigned long request, void* arg) override {
    std::lock_guard lock(mutex_);
    if (vanished_) return -ENODEV;
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* cap = static_cast<v4l2_capability*>(arg);
        std::memset(cap, 0, sizeof(*cap));
        std::strcpy(reinterpret_cast<char*>(cap->driver), "fake");
        std::strcpy(reinterpret_cast<char*>(cap->card), "Fake IR camera");
        cap->capabilities = capabilities | V4L2_CAP_DEVICE_CAPS;
        cap->device_caps = capabilities;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* desc = static_cast<v4l2_fmtdesc*>(arg);
        if (desc->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || desc->index >= formats.size()) return -EINVAL;
        desc->pixelformat = formats[desc->index].first;
        std::snprintf(reinterpret_cast<char*>(desc->description), sizeof(desc->description), "%s",
                      formats[desc->index].second.c_str());
        return 0;
      }
      case VIDIOC_G_FMT:
      case VIDIOC_S_FMT: {
        auto* f = static_cast<v4l2_format*>(arg);
        if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return -EINVAL;
        if (request == VIDIOC_S_FMT) {
          if (streaming_ || !buffers_.empty()) return -EBUSY;
          // Like real drivers: an unknown format becomes the first one, sizes are adjusted.
          bool known = false;
          for (const auto& [code, _] : formats) known |= code == f->fmt.pix.pixelformat;
          pixelformat_ = known ? f->fmt.pix.pixelformat : formats[0].first;
          width = std::clamp(static_cast<int>(f->fmt.pix.width) / size_step * size_step, size_step, max_width);
          height = std::clamp(static_cast<int>(f->fmt.pix.height) / size_step * size_step, size_step, max_height);
        }
        f->fmt.pix.pixelformat = pixelformat_;
        f->fmt.pix.width = static_cast<uint32_t>(width);
        f->fmt.pix.height = static_cast<uint32_t>(height);
        f->fmt.pix.bytesperline = static_cast<uint32_t>(BytesPerLine());
        f->fmt.pix.sizeimage = static_cast<uint32_t>(
            pixelformat_ == V4L2_PIX_FMT_MJPEG ? width * height : BytesPerLine() * height);
        f->fmt.pix.field = V4L2_FIELD_NONE;
        return 0;
      }
      case VIDIOC_G_PARM:
      case VIDIOC_S_PARM: {
        auto* p = static_cast<v4l2_streamparm*>(arg);
        if (!can_set_rate) return -ENOTTY;
        if (request == VIDIOC_S_PARM) {
          const auto& t = p->parm.capture.timeperframe;
          fps_ = std::min(max_fps, static_cast<double>(t.denominator) / t.numerator);
        }
        p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
        p->parm.capture.timeperframe.numerator = 1000;
        p->parm.capture.timeperframe.denominator = static_cast<uint32_t>(fps_ * 1000.0 + 0.5);
        return 0;
      }
      case VIDIOC_G_CTRL: {
        auto* c = static_cast<v4l2_control*>(arg);
        if (c->id != V4L2_CID_EXPOSURE_ABSOLUTE || exposure_100us == 0) return -EINVAL;
        c->value = exposure_100us;
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        if (r->memory != V4L2_MEMORY_MMAP) return -EINVAL;
        if (streaming_) return -EBUSY;
        r->count = std::min(r->count, max_buffers);
        buffers_.assign(r->count, std::vector<uint8_t>(SizeImage()));
        driver_queue_.clear();
        filled_.clear();
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= buffers_.size()) return -EINVAL;
        b->length = static_cast<uint32_t>(buffers_[b->index].size());
        b->m.offset = b->index << 16;
        return 0;
      }
      case VIDIOC_QBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= buffers_.size()) return -EINVAL;
        if (std::find(driver_queue_.begin(), driver_queue_.end(), b->index) != driver_queue_.end()) return -EINVAL;
        driver_queue_.push_back(b->index);
        queued_log_.push_back(b->index);
        return 0;
      }
      case VIDIOC_DQBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (spurious_ > 0) {
          --spurious_;
          return -EAGAIN;
        }
        FillLocked();
        if (filled_.empty()) return -EAGAIN;
        const Filled f = filled_.front();
        filled_.pop_front();
        b->index = f.index;
        b->bytesused = f.bytes_used;
        b->flags = timestamp_flags | (f.error ? V4L2_BUF_FLAG_ERROR : 0u);
        b->sequence = sequence_++;
        b->timestamp.tv_sec = f.timestamp_ns / 1000000000;
        b->timestamp.tv_usec = (f.timestamp_ns % 1000000000) / 1000;
        dequeued_log_.push_back(f.index);
        return 0;
      }
      case VIDIOC_STREAMON:
        streaming_ = true;
        return 0;
      case VIDIOC_STREAMOFF:
        streaming_ = false;
        driver_queue_.clear();
        filled_.clear();
        return 0;
      default:
        return -ENOTTY;
    }
  }

 private:
  struct Filled {
    uint32_t index;
    uint32_t bytes_used;
    int64_t timestamp_ns;
    bool error;
  };
  size_t SizeImage() const {
    return static_cast<size_t>(pixelformat_ == V4L2_PIX_FMT_MJPEG ? width * height : BytesPerLine() * height);
  }
  // Moves pending frames into queued buffers, oldest queued buffer first.
  void FillLocked() {
    while (streaming_ && !pending_.empty() && !driver_queue_.empty()) {
      const uint32_t index = driver_queue_.front();
      driver_queue_.pop_front();
      FakeFrame frame = std::move(pending_.front());
      pending_.pop_front();
      auto& buffer = buffers_[index];
      const size_t n = std::min(buffer.size(), frame.bytes.size());
      std::memcpy(buffer.data(), frame.bytes.data(), n);
      const auto used = frame.bytes_used >= 0 ? static_cast<uint32_t>(frame.bytes_used) : static_cast<uint32_t>(n);
      filled_.push_back({index, used, frame.timestamp_ns, frame.error_flag});
    }
  }

  mutable std::mutex mutex_;
  uint32_t pixelformat_ = 0;
  double fps_ = 30.0;
  bool streaming_ = false, vanished_ = false;
  int spurious_ = 0;
  uint32_t sequence_ = 0;
  size_t mapped_ = 0;
  std::vector<std::vector<uint8_t>> buffers_;
  std::deque<uint32_t> driver_queue_;
  std::deque<Filled> filled_;
  std::deque<FakeFrame> pending_;
  std::vector<uint32_t> queued_log_, dequeued_log_;
};

}  // namespace irmocap::testing
