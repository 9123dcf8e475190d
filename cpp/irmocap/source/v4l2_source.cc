#include "irmocap/source/v4l2_source.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "irmocap/util/clock.h"

namespace irmocap {
namespace {

std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, separator)) parts.push_back(part);
  if (!text.empty() && text.back() == separator) parts.emplace_back();
  return parts;
}

int ParseInt(const std::string& key, const std::string& value) {
  size_t used = 0;
  int result = 0;
  try {
    result = std::stoi(value, &used);
  } catch (...) {
    used = 0;
  }
  IRMOCAP_THROW_CHECK(used == value.size() && !value.empty() && result >= 0)
      << "v4l2 source: " << key << "=" << value << " is not a whole number >= 0";
  return result;
}

}  // namespace

void V4l2SourceOptions::Check() const {
  IRMOCAP_THROW_CHECK(!devices.empty()) << "v4l2 source: no device given; use \"v4l2:/dev/video0[,/dev/video1]\"";
  for (const auto& device : devices) IRMOCAP_THROW_CHECK(!device.empty()) << "v4l2 source: an empty device path";
  IRMOCAP_THROW_CHECK(names.empty() || names.size() == devices.size())
      << "v4l2 source: " << names.size() << " names for " << devices.size() << " devices";
  IRMOCAP_THROW_CHECK(width >= 0 && height >= 0 && fps >= 0.0 && exposure_ms >= 0.0 && frame_timeout_ms >= 0)
      << "v4l2 source: width, height, fps, exposure_ms and frame_timeout_ms must not be negative";
  IRMOCAP_THROW_CHECK(buffers >= 2 && buffers <= 32) << "v4l2 source: buffers must be 2..32, got " << buffers;
}

V4l2SourceOptions ParseV4l2Spec(const std::string& text) {
  V4l2SourceOptions options;
  const auto question = text.find('?');
  const std::string devices = text.substr(0, question);
  for (const auto& device : Split(devices, ',')) options.devices.push_back(device);
  if (question != std::string::npos) {
    for (const auto& pair : Split(text.substr(question + 1), '&')) {
      const auto eq = pair.find('=');
      IRMOCAP_THROW_CHECK(eq != std::string::npos)
          << "v4l2 source: '" << pair << "' is not key=value (keys: format, width, height, fps, buffers, timeout_ms, "
                                         "exposure_ms, names)";
      const std::string key = pair.substr(0, eq), value = pair.substr(eq + 1);
      if (key == "format") {
        options.pixel_format = ParsePixelFormat(value);
      } else if (key == "width") {
        options.width = ParseInt(key, value);
      } else if (key == "height") {
        options.height = ParseInt(key, value);
      } else if (key == "fps" || key == "exposure_ms") {
        size_t used = 0;
        double v = -1.0;
        try {
          v = std::stod(value, &used);
        } catch (...) {
          used = 0;
        }
        IRMOCAP_THROW_CHECK(used == value.size() && std::isfinite(v) && v >= 0.0)
            << "v4l2 source: " << key << "=" << value << " is not a number >= 0";
        (key == "fps" ? options.fps : options.exposure_ms) = v;
      } else if (key == "buffers") {
        options.buffers = static_cast<size_t>(ParseInt(key, value));
      } else if (key == "timeout_ms") {
        options.frame_timeout_ms = ParseInt(key, value);
      } else if (key == "names") {
        options.names = Split(value, ',');
      } else {
        IRMOCAP_THROW_CHECK(false) << "v4l2 source: unknown key '" << key
                                   << "' (keys: format, width, height, fps, buffers, timeout_ms, exposure_ms, names)";
      }
    }
  }
  options.Check();
  return options;
}

bool ConvertToGrey(const V4l2NegotiatedFormat& format, const uint8_t* data, size_t bytes, FrameBuffer& out) {
  const int w = format.width, h = format.height;
  if (out.width != w || out.height != h || data == nullptr) return false;
  if (format.pixel_format == kPixelGrey) {
    if (bytes < static_cast<size_t>(format.bytes_per_line) * static_cast<size_t>(h - 1) + static_cast<size_t>(w)) {
      return false;
    }
    for (int y = 0; y < h; ++y) {
      std::memcpy(out.data() + static_cast<size_t>(y) * w, data + static_cast<size_t>(y) * format.bytes_per_line,
                  static_cast<size_t>(w));
    }
    return true;
  }
  if (format.pixel_format == kPixelYuyv) {  // Y0 U Y1 V: luma on even bytes
    if (bytes < static_cast<size_t>(format.bytes_per_line) * static_cast<size_t>(h - 1) + 2 * static_cast<size_t>(w)) {
      return false;
    }
    for (int y = 0; y < h; ++y) {
      const uint8_t* in = data + static_cast<size_t>(y) * format.bytes_per_line;
      uint8_t* row = out.data() + static_cast<size_t>(y) * w;
      for (int x = 0; x < w; ++x) row[x] = in[2 * x];
    }
    return true;
  }
  if (format.pixel_format == kPixelMjpeg) {
    // A truncated frame (USB packets lost) lacks the end-of-image marker FF D9 near its end (some
    // cameras pad after it); imdecode would fill the missing part grey and call it a success.
    if (bytes < 4 || data[0] != 0xff || data[1] != 0xd8) return false;  // no start-of-image marker
    bool has_end = false;
    for (size_t i = bytes - 1; i >= 1 && i + 64 >= bytes && !has_end; --i) has_end = data[i - 1] == 0xff && data[i] == 0xd9;
    if (!has_end) return false;
    const cv::Mat encoded(1, static_cast<int>(bytes), CV_8UC1, const_cast<uint8_t*>(data));
    cv::Mat target(h, w, CV_8UC1, out.data());
    cv::Mat decoded = target;  // imdecode decodes in place when size and type match
    try {
      cv::imdecode(encoded, cv::IMREAD_GRAYSCALE, &decoded);
    } catch (const cv::Exception&) {
      return false;
    }
    if (decoded.empty() || decoded.cols != w || decoded.rows != h || decoded.type() != CV_8UC1) return false;
    if (decoded.data != out.data()) decoded.copyTo(target);
    return true;
  }
  return false;
}

V4l2Source::V4l2Source(V4l2SourceOptions options, SourceOptions source_options, std::shared_ptr<V4l2Io> io)
    : FrameSource([&] {
        source_options.queue_policy = QueueFullPolicy::kDropOldest;
        source_options.paced = false;
        return source_options;
      }()),
      v4l2_options_(std::move(options)),
      io_(std::move(io)) {
  v4l2_options_.Check();
  IRMOCAP_THROW_CHECK(io_ != nullptr) << "V4l2Source: null V4l2Io";
}

V4l2Source::~V4l2Source() { Close(); }

double V4l2Source::NominalFps() const {
  if (!devices_.empty() && devices_[0]->format().fps > 0.0) return devices_[0]->format().fps;
  return v4l2_options_.fps > 0.0 ? v4l2_options_.fps : 30.0;
}

std::string V4l2Source::Describe() const {
  std::ostringstream text;
  text << "v4l2 cameras";
  for (size_t i = 0; i < v4l2_options_.devices.size(); ++i) text << (i ? ", " : " ") << v4l2_options_.devices[i];
  return text.str();
}

void V4l2Source::OpenImpl() {
  devices_.clear();
  cameras_.clear();
  exposure_ns_.clear();
  V4l2FormatRequest request{v4l2_options_.pixel_format, v4l2_options_.width, v4l2_options_.height, v4l2_options_.fps};
  try {
    for (size_t i = 0; i < v4l2_options_.devices.size(); ++i) {
      auto device = std::make_unique<V4l2Device>(io_, v4l2_options_.devices[i]);
      device->Open();
      const V4l2NegotiatedFormat format = device->Negotiate(request);
      const std::string name = v4l2_options_.names.empty() ? "cam" + std::to_string(i) : v4l2_options_.names[i];
      cameras_.push_back({name, format.width, format.height});
      double exposure_ms = v4l2_options_.exposure_ms > 0.0 ? v4l2_options_.exposure_ms : device->ExposureMs();
      if (!(exposure_ms > 0.0)) exposure_ms = 1000.0 / (format.fps > 0.0 ? format.fps : NominalFps());
      exposure_ns_.push_back(static_cast<int64_t>(std::llround(exposure_ms * 1e6)));
      devices_.push_back(std::move(device));
    }
    const double fps = NominalFps();
    timeout_ms_ = v4l2_options_.frame_timeout_ms > 0 ? v4l2_options_.frame_timeout_ms
                                                     : std::max(500, static_cast<int>(std::lround(10'000.0 / fps)));
    for (auto& device : devices_) device->StartStreaming(v4l2_options_.buffers);
  } catch (...) {
    devices_.clear();
    cameras_.clear();
    throw;
  }
  std::lock_guard lock(stats_mutex_);
  stats_.assign(devices_.size(), V4l2CameraStats{});
}

void V4l2Source::CloseImpl() { devices_.clear(); }

bool V4l2Source::Grab(size_t c, FrameBuffer& buffer, int64_t* mid_exposure_ns) {
  V4l2Device& device = *devices_[c];
  const int64_t deadline_ns = SteadyNowNs() + static_cast<int64_t>(timeout_ms_) * 1'000'000;
  V4l2Capture capture, newer;
  auto vanished = [&] {
    throw DeviceError("camera '" + cameras_[c].name + "' (" + device.path() +
                      ") vanished while streaming (unplugged, or its driver was unloaded): plug it back in and start "
                      "the session again");
  };
  while (true) {
    const int64_t left_ms = std::max<int64_t>(0, (deadline_ns - SteadyNowNs()) / 1'000'000);
    const DequeueStatus status = device.Dequeue(static_cast<int>(left_ms), &capture);
    if (status == DequeueStatus::kVanished) vanished();
    if (status == DequeueStatus::kTimeout) {
      if (SteadyNowNs() < deadline_ns) continue;  // a spurious wake-up
      std::lock_guard lock(stats_mutex_);
      ++stats_[c].timeouts;
      return false;
    }
    // Pass over older frames to the newest one already waiting.
    while (v4l2_options_.skip_to_latest) {
      const DequeueStatus more = device.Dequeue(0, &newer);
      if (more == DequeueStatus::kVanished) vanished();
      if (more != DequeueStatus::kFrame) break;
      if (!device.Requeue(capture)) vanished();
      capture = newer;
      std::lock_guard lock(stats_mutex_);
      ++stats_[c].stale_skipped;
    }
    const V4l2NegotiatedFormat& format = device.format();
    if (capture.error) {
      if (!device.Requeue(capture)) vanished();
      std::lock_guard lock(stats_mutex_);
      ++stats_[c].failed_buffers;
      continue;
    }
    const bool short_frame = format.pixel_format != kPixelMjpeg && capture.bytes_used < format.size_image;
    if (short_frame || !ConvertToGrey(format, capture.data, capture.bytes_used, buffer)) {
      if (!device.Requeue(capture)) vanished();
      std::lock_guard lock(stats_mutex_);
      ++stats_[c].incomplete_buffers;
      continue;
    }
    const int64_t half_exposure_ns = exposure_ns_[c] / 2;
    if (capture.monotonic_timestamp && capture.timestamp_ns > 0) {
      *mid_exposure_ns = capture.start_of_exposure ? capture.timestamp_ns + half_exposure_ns
                                                   : capture.timestamp_ns - half_exposure_ns;
    } else {
      *mid_exposure_ns = SteadyNowNs() - half_exposure_ns;
    }
    if (!device.Requeue(capture)) vanished();
    std::lock_guard lock(stats_mutex_);
    ++stats_[c].captured;
    return true;
  }
}

bool V4l2Source::ProduceNext(uint64_t /*index*/, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) {
  for (size_t c = 0; c < devices_.size(); ++c) {
    Frame& frame = set.frames[c];
    int64_t t_ns = 0;
    frame.valid = Grab(c, *buffers[c], &t_ns);
    if (!frame.valid) t_ns = SteadyNowNs();  // no image: FrameSource leaves the frame's view empty
    frame.timestamp_ns = t_ns;
  }
  return true;  // a live stream has no end
}

std::vector<V4l2CameraStats> V4l2Source::CameraStats() const {
  std::lock_guard lock(stats_mutex_);
  return stats_;
}

std::vector<V4l2NegotiatedFormat> V4l2Source::Formats() const {
  std::vector<V4l2NegotiatedFormat> formats;
  for (const auto& device : devices_) formats.push_back(device->format());
  return formats;
}

}  // namespace irmocap
