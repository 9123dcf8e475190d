#include "irmocap/source/v4l2_device.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <sstream>

namespace irmocap {
namespace {

class KernelIo : public V4l2Io {
 public:
  int Open(const std::string& path) override {
    const int fd = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    return fd >= 0 ? fd : -errno;
  }
  void Close(int fd) override { ::close(fd); }
  int Ioctl(int fd, unsigned long request, void* arg) override { return ::ioctl(fd, request, arg) == 0 ? 0 : -errno; }
  void* Mmap(int fd, size_t length, off_t offset) override {
    void* address = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, offset);
    return address == MAP_FAILED ? nullptr : address;
  }
  void Munmap(void* address, size_t length) override { ::munmap(address, length); }
  int Poll(int fd, int timeout_ms) override {
    pollfd p{fd, POLLIN, 0};
    const int n = ::poll(&p, 1, timeout_ms);
    if (n < 0) return -errno;
    return n == 0 ? 0 : 1;  // POLLIN or POLLERR/POLLHUP: DQBUF tells which
  }
};

std::string ErrnoText(int error) { return std::strerror(error); }

}  // namespace

std::shared_ptr<V4l2Io> V4l2Io::Kernel() { return std::make_shared<KernelIo>(); }

uint32_t FourCc(char a, char b, char c, char d) { return v4l2_fourcc(a, b, c, d); }

std::string FourCcToString(uint32_t fourcc) {
  std::string text(4, '?');
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    if (c >= 0x20 && c < 0x7f) text[static_cast<size_t>(i)] = c;
  }
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text;
}

uint32_t ParsePixelFormat(const std::string& text) {
  std::string upper;
  for (char c : text) upper.push_back(static_cast<char>(std::toupper(static_cast<unsigned char>(c))));
  if (upper.empty() || upper == "AUTO") return 0;
  if (upper == "GREY" || upper == "GRAY" || upper == "Y8" || upper == "MONO8") return kPixelGrey;
  if (upper == "YUYV" || upper == "YUY2") return kPixelYuyv;
  if (upper == "MJPG" || upper == "MJPEG") return kPixelMjpeg;
  IRMOCAP_THROW_CHECK(false) << "unknown V4L2 pixel format '" << text << "': use GREY, YUYV, MJPG or auto";
  return 0;
}

V4l2Device::V4l2Device(std::shared_ptr<V4l2Io> io, std::string path) : io_(std::move(io)), path_(std::move(path)) {
  IRMOCAP_THROW_CHECK(io_ != nullptr) << "V4l2Device: null V4l2Io";
}

V4l2Device::~V4l2Device() { Close(); }

int V4l2Device::Xioctl(unsigned long request, void* arg) {
  int result = 0;
  do {
    result = io_->Ioctl(fd_, request, arg);
  } while (result == -EINTR);
  return result;
}

void V4l2Device::Fail(const std::string& call, int error, const std::string& advice) const {
  std::ostringstream message;
  message << path_ << ": " << call << " failed: " << ErrnoText(error);
  if (!advice.empty()) message << " (" << advice << ")";
  throw DeviceError(message.str());
}

void V4l2Device::Open() {
  if (fd_ >= 0) return;
  const int fd = io_->Open(path_);
  if (fd < 0) {
    const int error = -fd;
    if (error == ENOENT || error == ENODEV || error == ENXIO) {
      throw DeviceError("no V4L2 device " + path_ + ": " + ErrnoText(error) +
                        " (ls /dev/video*; is the camera plugged in / the driver loaded?)");
    }
    if (error == EACCES || error == EPERM) {
      throw DeviceError("cannot open V4L2 device " + path_ + ": " + ErrnoText(error) +
                        " (add your user to the 'video' group, or check the node's permissions)");
    }
    if (error == EBUSY) {
      throw DeviceError("cannot open V4L2 device " + path_ + ": " + ErrnoText(error) +
                        " (another program is using the camera: close it)");
    }
    throw DeviceError("cannot open V4L2 device " + path_ + ": " + ErrnoText(error));
  }
  fd_ = fd;
  v4l2_capability cap{};
  const int result = Xioctl(VIDIOC_QUERYCAP, &cap);
  if (result < 0) {
    Close();
    if (-result == ENOTTY || -result == EINVAL) {
      throw DeviceError(path_ + " is not a V4L2 device (VIDIOC_QUERYCAP: " + ErrnoText(-result) +
                        "): give a /dev/videoN camera node (v4l2-ctl --list-devices)");
    }
    Fail("VIDIOC_QUERYCAP", -result, "");
  }
  card_ = reinterpret_cast<const char*>(cap.card);
  const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
    Close();
    const bool mplane = caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE;
    throw DeviceError(path_ + " ('" + card_ + "') is not a single-plane video capture device" +
                      (mplane ? " (it is multi-planar, which irmocap does not support)" : "") +
                      ": a camera often has several nodes, try the others (v4l2-ctl --list-devices)");
  }
  if (!(caps & V4L2_CAP_STREAMING)) {
    Close();
    throw DeviceError(path_ + " ('" + card_ + "') does not support streaming I/O (mmap buffers), which irmocap needs");
  }
}

void V4l2Device::Close() {
  if (fd_ < 0) return;
  StopStreaming();
  io_->Close(fd_);
  fd_ = -1;
}

std::vector<V4l2FormatDescription> V4l2Device::Formats() {
  IRMOCAP_THROW_CHECK(fd_ >= 0) << path_ << ": Formats() before Open()";
  std::vector<V4l2FormatDescription> formats;
  for (uint32_t i = 0; i < 256; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    const int result = Xioctl(VIDIOC_ENUM_FMT, &desc);
    if (result == -EINVAL) break;  // end of the list
    if (result < 0) Fail("VIDIOC_ENUM_FMT", -result, "");
    formats.push_back({desc.pixelformat, reinterpret_cast<const char*>(desc.description)});
  }
  return formats;
}

V4l2NegotiatedFormat V4l2Device::Negotiate(const V4l2FormatRequest& request) {
  IRMOCAP_THROW_CHECK(fd_ >= 0 && !streaming_) << path_ << ": Negotiate() needs an open device that is not streaming";
  IRMOCAP_THROW_CHECK(request.width >= 0 && request.height >= 0 && request.fps >= 0.0)
      << path_ << ": width, height and fps must not be negative";
  const std::vector<V4l2FormatDescription> offered = Formats();
  auto offers = [&](uint32_t code) {
    for (const auto& f : offered)
      if (f.pixel_format == code) return true;
    return false;
  };
  auto list = [&] {
    std::ostringstream text;
    for (size_t i = 0; i < offered.size(); ++i) {
      text << (i ? ", " : "") << FourCcToString(offered[i].pixel_format);
      if (!offered[i].description.empty()) text << " (" << offered[i].description << ")";
    }
    if (offered.empty()) text << "nothing";
    return text.str();
  };
  uint32_t chosen = request.pixel_format;
  if (chosen != 0) {
    if (chosen != kPixelGrey && chosen != kPixelYuyv && chosen != kPixelMjpeg) {
      throw DeviceError(path_ + ": pixel format " + FourCcToString(chosen) +
                        " cannot be converted to grey: irmocap reads GREY, YUYV and MJPG");
    }
    if (!offers(chosen)) {
      throw DeviceError(path_ + " does not offer pixel format " + FourCcToString(chosen) + "; it offers: " + list() +
                        ". Choose one of these (format=GREY, YUYV or MJPG) or format=auto");
    }
  } else {
    for (uint32_t preferred : {kPixelGrey, kPixelYuyv, kPixelMjpeg}) {
      if (offers(preferred)) {
        chosen = preferred;
        break;
      }
    }
    if (chosen == 0) {
      throw DeviceError(path_ + " offers no pixel format irmocap can read (GREY, YUYV or MJPG); it offers: " + list());
    }
  }

  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (request.width == 0 || request.height == 0) {
    const int result = Xioctl(VIDIOC_G_FMT, &fmt);
    if (result < 0) Fail("VIDIOC_G_FMT", -result, "");
  }
  if (request.width > 0) fmt.fmt.pix.width = static_cast<uint32_t>(request.width);
  if (request.height > 0) fmt.fmt.pix.height = static_cast<uint32_t>(request.height);
  const uint32_t asked_width = fmt.fmt.pix.width, asked_height = fmt.fmt.pix.height;
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.pixelformat = chosen;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  fmt.fmt.pix.bytesperline = 0;  // let the driver choose the stride
  fmt.fmt.pix.sizeimage = 0;
  int result = Xioctl(VIDIOC_S_FMT, &fmt);
  if (result == -EBUSY) Fail("VIDIOC_S_FMT", EBUSY, "another program is streaming from the camera: close it");
  if (result < 0) Fail("VIDIOC_S_FMT", -result, "");
  if (fmt.fmt.pix.pixelformat != chosen) {
    throw DeviceError(path_ + ": asked for pixel format " + FourCcToString(chosen) + " but the driver set " +
                      FourCcToString(fmt.fmt.pix.pixelformat) + "; it offers: " + list());
  }
  V4l2NegotiatedFormat out;
  out.pixel_format = chosen;
  out.width = static_cast<int>(fmt.fmt.pix.width);
  out.height = static_cast<int>(fmt.fmt.pix.height);
  if (out.width <= 0 || out.height <= 0 || out.width > 16384 || out.height > 16384) {
    throw DeviceError(path_ + ": the driver set an image size of " + std::to_string(out.width) + "x" +
                      std::to_string(out.height) + ", which is not usable");
  }
  out.size_adjusted = fmt.fmt.pix.width != asked_width || fmt.fmt.pix.height != asked_height;
  const int min_line = chosen == kPixelYuyv ? 2 * out.width : out.width;
  out.bytes_per_line = static_cast<int>(fmt.fmt.pix.bytesperline);
  if (chosen != kPixelMjpeg) {
    if (out.bytes_per_line == 0) out.bytes_per_line = min_line;
    if (out.bytes_per_line < min_line) {
      throw DeviceError(path_ + ": the driver reports " + std::to_string(out.bytes_per_line) +
                        " bytes per line for a " + std::to_string(out.width) + " pixel wide " +
                        FourCcToString(chosen) + " image (needs at least " + std::to_string(min_line) + ")");
    }
  }
  out.size_image = fmt.fmt.pix.sizeimage;
  if (chosen != kPixelMjpeg) {
    const size_t needed = static_cast<size_t>(out.bytes_per_line) * static_cast<size_t>(out.height);
    if (out.size_image < needed) out.size_image = needed;
  }

  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  result = Xioctl(VIDIOC_G_PARM, &parm);
  const bool can_set_rate = result == 0 && (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME);
  if (request.fps > 0.0 && can_set_rate) {
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator = static_cast<uint32_t>(std::lround(request.fps * 1000.0));
    result = Xioctl(VIDIOC_S_PARM, &parm);
    if (result < 0) Fail("VIDIOC_S_PARM", -result, "the camera refuses the frame rate: try another fps");
  }
  const v4l2_fract& period = parm.parm.capture.timeperframe;
  if (result == 0 && period.numerator > 0 && period.denominator > 0) {
    out.fps = static_cast<double>(period.denominator) / static_cast<double>(period.numerator);
  }
  out.fps_adjusted = request.fps > 0.0 && std::abs(out.fps - request.fps) > 1e-3 * request.fps;
  format_ = out;
  return out;
}

void V4l2Device::StartStreaming(size_t buffer_count) {
  IRMOCAP_THROW_CHECK(fd_ >= 0) << path_ << ": StartStreaming() before Open()";
  IRMOCAP_THROW_CHECK(format_.width > 0) << path_ << ": StartStreaming() before Negotiate()";
  IRMOCAP_THROW_CHECK(buffer_count >= 2 && buffer_count <= 32) << path_ << ": buffer count must be 2..32";
  if (streaming_) return;
  v4l2_requestbuffers req{};
  req.count = static_cast<uint32_t>(buffer_count);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  int result = Xioctl(VIDIOC_REQBUFS, &req);
  if (result == -EINVAL) Fail("VIDIOC_REQBUFS", EINVAL, "the driver does not support mmap streaming");
  if (result == -EBUSY) Fail("VIDIOC_REQBUFS", EBUSY, "another program is streaming from the camera: close it");
  if (result < 0) Fail("VIDIOC_REQBUFS", -result, "");
  if (req.count < 2) {
    throw DeviceError(path_ + ": the driver granted " + std::to_string(req.count) +
                      " capture buffers; at least 2 are needed (out of memory? close other camera programs)");
  }
  buffers_.assign(req.count, Mapping{});
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = i;
    result = Xioctl(VIDIOC_QUERYBUF, &buf);
    if (result < 0) {
      UnmapBuffers();
      Fail("VIDIOC_QUERYBUF", -result, "");
    }
    void* address = io_->Mmap(fd_, buf.length, static_cast<off_t>(buf.m.offset));
    if (address == nullptr) {
      UnmapBuffers();
      throw DeviceError(path_ + ": cannot mmap capture buffer " + std::to_string(i) + " of " +
                        std::to_string(buf.length) + " bytes");
    }
    buffers_[i] = {address, buf.length};
  }
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = i;
    result = Xioctl(VIDIOC_QBUF, &buf);
    if (result < 0) {
      UnmapBuffers();
      Fail("VIDIOC_QBUF", -result, "");
    }
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  result = Xioctl(VIDIOC_STREAMON, &type);
  if (result < 0) {
    UnmapBuffers();
    Fail("VIDIOC_STREAMON", -result, result == -ENOSPC ? "not enough USB bandwidth: lower the size or rate, or use "
                                                         "another USB controller"
                                                       : "");
  }
  streaming_ = true;
}

void V4l2Device::UnmapBuffers() {
  for (Mapping& m : buffers_)
    if (m.address) io_->Munmap(m.address, m.length);
  buffers_.clear();
  v4l2_requestbuffers req{};
  req.count = 0;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  Xioctl(VIDIOC_REQBUFS, &req);  // frees the driver's buffers; fails harmlessly on a vanished device
}

void V4l2Device::StopStreaming() {
  if (fd_ < 0) return;
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Xioctl(VIDIOC_STREAMOFF, &type);  // ENODEV on a vanished device: nothing to stop
    streaming_ = false;
  }
  if (!buffers_.empty()) UnmapBuffers();
}

DequeueStatus V4l2Device::Dequeue(int timeout_ms, V4l2Capture* capture) {
  IRMOCAP_THROW_CHECK(streaming_) << path_ << ": Dequeue() while not streaming";
  int ready = 0;
  do {
    ready = io_->Poll(fd_, timeout_ms);
  } while (ready == -EINTR);
  if (ready == 0) return DequeueStatus::kTimeout;
  if (ready == -ENODEV || ready == -ENXIO) return DequeueStatus::kVanished;
  if (ready < 0) Fail("poll", -ready, "");
  v4l2_buffer buf{};
  buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buf.memory = V4L2_MEMORY_MMAP;
  const int result = Xioctl(VIDIOC_DQBUF, &buf);
  if (result == -EAGAIN) return DequeueStatus::kTimeout;  // woken, but no buffer after all
  if (result == -ENODEV || result == -ENXIO || result == -EIO) return DequeueStatus::kVanished;
  if (result < 0) Fail("VIDIOC_DQBUF", -result, "");
  if (buf.index >= buffers_.size()) {
    throw DeviceError(path_ + ": the driver returned buffer " + std::to_string(buf.index) + " but only " +
                      std::to_string(buffers_.size()) + " are mapped (driver bug)");
  }
  capture->index = buf.index;
  capture->data = static_cast<const uint8_t*>(buffers_[buf.index].address);
  capture->bytes_used = std::min<size_t>(buf.bytesused, buffers_[buf.index].length);
  capture->sequence = buf.sequence;
  capture->flags = buf.flags;
  capture->timestamp_ns = static_cast<int64_t>(buf.timestamp.tv_sec) * 1000000000LL +
                          static_cast<int64_t>(buf.timestamp.tv_usec) * 1000LL;
  capture->monotonic_timestamp = (buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  capture->start_of_exposure = (buf.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) == V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
  capture->error = (buf.flags & V4L2_BUF_FLAG_ERROR) != 0;
  return DequeueStatus::kFrame;
}

double V4l2Device::ExposureMs() {
  if (fd_ < 0) return 0.0;
  v4l2_control control{};
  control.id = V4L2_CID_EXPOSURE_ABSOLUTE;
  if (Xioctl(VIDIOC_G_CTRL, &control) < 0 || control.value <= 0) return 0.0;
  return control.value * 0.1;
}

bool V4l2Device::Requeue(const V4l2Capture& capture) {
  if (!streaming_) return false;
  v4l2_buffer buf{};
  buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buf.memory = V4L2_MEMORY_MMAP;
  buf.index = capture.index;
  const int result = Xioctl(VIDIOC_QBUF, &buf);
  if (result == -ENODEV || result == -ENXIO || result == -EIO) return false;
  if (result < 0) Fail("VIDIOC_QBUF", -result, "");
  return true;
}

}  // namespace irmocap
