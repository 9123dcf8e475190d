#include "irmocap/source/aravis_camera.h"

#include <arv.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <cmath>
#include <ctime>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "irmocap/source/gobject_release.h"
#include "irmocap/util/check.h"
#include "irmocap/util/clock.h"
#include "irmocap/util/object_pool.h"

namespace irmocap {
namespace {

// Aravis' device list and device opening are process-global and not thread-safe.
std::mutex& AravisSystemMutex() {
  static std::mutex mutex;
  return mutex;
}

// A GError that frees itself; `error.message()` is empty when none was set.
struct GErrorHolder {
  GError* error = nullptr;
  ~GErrorHolder() { Clear(); }
  GError** out() {
    Clear();
    return &error;
  }
  explicit operator bool() const { return error != nullptr; }
  std::string message() const { return error ? error->message : ""; }
  void Clear() {
    if (error) g_error_free(error);
    error = nullptr;
  }
};

int64_t RealtimeNowNs() {
  timespec t{};
  clock_gettime(CLOCK_REALTIME, &t);
  return static_cast<int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

std::string Str(const char* s) { return s ? std::string(s) : std::string(); }

// Releases dead connections on threads of their own: Aravis waits for its control-channel
// retries there (about 7.5 s), and neither Stop() nor the other cameras should. The release
// ends with a "leave control" write; a camera that identifies its controller by address alone
// (the fake GigE camera does, and so may a real one) takes it from the dead connection as
// from the new one, and the new connection loses control. So a camera is re-opened only once
// its dead connection is released: Release() returns the flag to wait for. The threads are
// joined at process exit.
class DeviceReaper {
 public:
  static DeviceReaper& Instance() {
    static DeviceReaper reaper;
    return reaper;
  }
  std::shared_ptr<const std::atomic<bool>> Release(std::function<void()> release) {
    std::lock_guard lock(mutex_);
    std::erase_if(threads_, [](Entry& e) { return e.done->load(); });  // joins the finished ones
    auto done = std::make_shared<std::atomic<bool>>(false);
    threads_.push_back({std::jthread([release = std::move(release), done] {
                          release();
                          *done = true;
                        }),
                        done});
    return done;
  }
  ~DeviceReaper() {
    std::lock_guard lock(mutex_);
    threads_.clear();  // joins
  }

 private:
  struct Entry {
    std::jthread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  std::mutex mutex_;
  std::vector<Entry> threads_;
};

constexpr int64_t kPopTimeoutUs = 20'000;         // capture thread wakes at least this often
constexpr int64_t kStartupGraceNs = 1'000'000'000;  // first frame after (re)start may take this long
// After a re-open, the camera (and a loaded host) may stall again while its stream settles:
// for this long after the first frame, a gap counts as a loss only past this, not the timeout.
constexpr int64_t kReconnectGraceNs = 1'000'000'000;
// A re-opened camera is back once it has delivered this many frames, not at its first: a
// camera that answers, sends a frame and stalls (seen in CI with a restarted fake camera on a
// loaded machine: one frame, then none for over a second) has not come back; it is dropped and
// re-opened quietly like one that sends nothing, instead of being reported back and lost again.
constexpr uint64_t kFramesToBeBack = 5;
// A signal emission lets go of its instance within microseconds; a holder past this is not one.
constexpr int64_t kDeviceReleaseWaitNs = 1'000'000'000;

}  // namespace

const char* ToString(TriggerMode mode) {
  switch (mode) {
    case TriggerMode::kFreeRunning: return "free-running";
    case TriggerMode::kHardware: return "hardware";
    case TriggerMode::kSoftware: return "software";
  }
  return "unknown";
}

namespace {

// GigE discovery waits about 1 s for answers: cameras opened together share one discovery
// (a list younger than this is reused; ListAravisCameras() always discovers afresh).
constexpr int64_t kDeviceListReuseNs = 1'500'000'000;
int64_t g_device_list_ns = std::numeric_limits<int64_t>::min();  // guarded by AravisSystemMutex()

void UpdateDeviceList(bool allow_recent) {  // with AravisSystemMutex() held
  const int64_t now_ns = SteadyNowNs();
  if (allow_recent && g_device_list_ns != std::numeric_limits<int64_t>::min() && now_ns - g_device_list_ns < kDeviceListReuseNs) return;
  arv_update_device_list();
  g_device_list_ns = SteadyNowNs();
}

}  // namespace

std::vector<CameraDeviceInfo> ListAravisCameras() {
  std::lock_guard lock(AravisSystemMutex());
  UpdateDeviceList(false);
  std::vector<CameraDeviceInfo> cameras;
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    CameraDeviceInfo info;
    info.backend = "aravis";
    info.device_id = Str(arv_get_device_id(i));
    info.vendor = Str(arv_get_device_vendor(i));
    info.model = Str(arv_get_device_model(i));
    info.serial = Str(arv_get_device_serial_nbr(i));
    info.address = Str(arv_get_device_address(i));
    info.protocol = Str(arv_get_device_protocol(i));
    info.source_id = info.serial.empty() ? info.device_id : info.serial;
    cameras.push_back(std::move(info));
  }
  return cameras;
}

void EnableAravisFakeInterface() {
  std::lock_guard lock(AravisSystemMutex());
  arv_enable_interface("Fake");
  g_device_list_ns = std::numeric_limits<int64_t>::min();
}

void AravisCameraOptions::Check() const {
  IRMOCAP_THROW_CHECK(ParseMonoPixelFormat(pixel_format).has_value())
      << "unknown pixel format '" << pixel_format << "': use one of " << SupportedMonoPixelFormats()
      << " (the pipeline needs grey images; colour formats are not supported)";
  IRMOCAP_THROW_CHECK(x >= 0 && y >= 0 && width >= 0 && height >= 0)
      << "camera region must not be negative (x=" << x << " y=" << y << " width=" << width << " height=" << height << ")";
  IRMOCAP_THROW_CHECK(exposure_us >= 0.0 && std::isfinite(exposure_us))
      << "exposure_us must be positive (or 0 to leave the camera's setting), got " << exposure_us;
  IRMOCAP_THROW_CHECK(std::isfinite(gain)) << "gain must be a number (negative: leave the camera's setting)";
  IRMOCAP_THROW_CHECK(frame_rate_hz >= 0.0 && std::isfinite(frame_rate_hz))
      << "frame_rate_hz must be positive (or 0 to leave the camera's setting), got " << frame_rate_hz;
  IRMOCAP_THROW_CHECK(trigger != TriggerMode::kHardware || trigger_line.starts_with("Line"))
      << "trigger_line '" << trigger_line << "' is not an input line: give the GenICam name, e.g. Line0 or Line1";
  IRMOCAP_THROW_CHECK(trigger == TriggerMode::kFreeRunning || frame_rate_hz == 0.0)
      << "frame_rate_hz = " << frame_rate_hz << " with a " << ToString(trigger)
      << " trigger: the trigger sets the frame rate; leave frame_rate_hz = 0";
  IRMOCAP_THROW_CHECK(stream_buffers >= 2) << "stream_buffers must be at least 2, got " << stream_buffers;
  IRMOCAP_THROW_CHECK(capture_buffers >= 2) << "capture_buffers must be at least 2, got " << capture_buffers;
  IRMOCAP_THROW_CHECK(link_bits_per_s > 0.0) << "link_bits_per_s must be positive";
  IRMOCAP_THROW_CHECK(loss_timeout_ns > 0 && reconnect_interval_ns > 0)
      << "loss_timeout_ns and reconnect_interval_ns must be positive";
  for (const auto& [feature, value] : features) {
    IRMOCAP_THROW_CHECK(!feature.empty()) << "a GenICam feature without a name (value '" << value << "')";
  }
}

// ---- one connection --------------------------------------------------------------------

struct AravisCamera::Device {
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  gulong control_lost_handler = 0;
  std::atomic<bool> control_lost{false};
  size_t payload = 0;

  ~Device() {
    if (stream) g_object_unref(stream);
    if (camera) {
      // The ArvDevice must be finalized here, never on its heartbeat thread while that emits
      // "control-lost" (gobject_release.h): our own reference outlives the camera's, and the
      // handler goes first, so that no emission can begin once we wait for the running one.
      auto* arv_device = static_cast<ArvDevice*>(g_object_ref(arv_camera_get_device(camera)));
      if (control_lost_handler) g_signal_handler_disconnect(arv_device, control_lost_handler);
      g_object_unref(camera);
      ReleaseAsSoleOwner(G_OBJECT(arv_device), kDeviceReleaseWaitNs);
    }
  }
  static void OnControlLost(ArvDevice* /*device*/, gpointer self) {
    static_cast<Device*>(self)->control_lost = true;
  }
};

struct AravisCamera::CaptureRing {
  ObjectPool<FrameBuffer> pool;
  CaptureRing(size_t n, int w, int h) : pool(n, [w, h] { return std::make_shared<FrameBuffer>(w, h); }) {}
};

int64_t CameraClockDomain::Update(size_t camera, int64_t minimum_ns) {
  std::lock_guard lock(mutex_);
  minimum_ns_.at(camera) = minimum_ns;
  return *std::min_element(minimum_ns_.begin(), minimum_ns_.end());
}

void CameraClockDomain::Forget(size_t camera) {
  std::lock_guard lock(mutex_);
  minimum_ns_.at(camera) = kNone;
}

AravisCamera::AravisCamera(size_t index, std::string name, std::string id, AravisCameraOptions options,
                           std::shared_ptr<CameraClockDomain> clock)
    : index_(index), name_(std::move(name)), id_(std::move(id)), options_(std::move(options)), clock_(std::move(clock)) {
  options_.Check();
  IRMOCAP_THROW_CHECK(!id_.empty()) << "camera '" << name_ << "': empty Aravis id (give a serial number, device id or IP)";
  format_ = *ParseMonoPixelFormat(options_.pixel_format);
  offset_samples_.resize(kOffsetWindow);
}

AravisCamera::~AravisCamera() { Close(); }

std::string AravisCamera::Label() const {
  const std::string where = info_.address.empty() ? id_ : info_.address;
  return name_ == where ? name_ : name_ + " (" + where + ")";
}

std::unique_ptr<AravisCamera::Device> AravisCamera::Connect() {
  auto device = std::make_unique<Device>();
  {
    std::lock_guard lock(AravisSystemMutex());
    // A camera being re-opened after a loss needs a fresh discovery; the first open may share one.
    UpdateDeviceList(width_ == 0);
    unsigned n = arv_get_n_devices();
    auto matches = [&](unsigned i) {
      return id_ == Str(arv_get_device_id(i)) || id_ == Str(arv_get_device_serial_nbr(i)) ||
             id_ == Str(arv_get_device_address(i)) || id_ == Str(arv_get_device_physical_id(i));
    };
    bool listed = false;
    for (unsigned i = 0; i < n && !listed; ++i) listed = matches(i);
    if (!listed && width_ == 0) {  // not in a reused list: discover afresh
      UpdateDeviceList(false);
      n = arv_get_n_devices();
    }
    std::string device_id;
    for (unsigned i = 0; i < n; ++i) {
      if (matches(i)) {
        device_id = Str(arv_get_device_id(i));
        info_.backend = "aravis";
        info_.device_id = device_id;
        info_.vendor = Str(arv_get_device_vendor(i));
        info_.model = Str(arv_get_device_model(i));
        info_.serial = Str(arv_get_device_serial_nbr(i));
        info_.address = Str(arv_get_device_address(i));
        info_.protocol = Str(arv_get_device_protocol(i));
        info_.source_id = info_.serial.empty() ? device_id : info_.serial;
        break;
      }
    }
    if (device_id.empty()) {
      std::ostringstream found;
      for (unsigned i = 0; i < n; ++i) {
        found << (i ? "; " : "") << Str(arv_get_device_id(i)) << " serial " << Str(arv_get_device_serial_nbr(i)) << " at "
              << Str(arv_get_device_address(i));
      }
      throw std::runtime_error("camera '" + name_ + "': no Aravis camera '" + id_ + "' found (" +
                               (n ? "cameras found: " + found.str() : std::string("no camera found at all")) +
                               "). Give its serial number, device id or IP address (`irmocap cameras` lists them) "
                               "and check its power, cable and network settings.");
    }
    GErrorHolder error;
    device->camera = arv_camera_new(device_id.c_str(), error.out());
    if (!device->camera) {
      throw std::runtime_error("camera " + Label() + ": cannot open it: " + error.message() +
                               " (another program may hold its control channel)");
    }
  }
  device->control_lost_handler = g_signal_connect(arv_camera_get_device(device->camera), "control-lost",
                                                  G_CALLBACK(Device::OnControlLost), device.get());
  Configure(*device);
  GErrorHolder error;
  device->stream = arv_camera_create_stream(device->camera, nullptr, nullptr, error.out());
  if (!device->stream) throw std::runtime_error("camera " + Label() + ": cannot create its stream: " + error.message());
  for (size_t i = 0; i < options_.stream_buffers; ++i) {
    arv_stream_push_buffer(device->stream, arv_buffer_new_allocate(device->payload));
  }
  return device;
}

void AravisCamera::Configure(Device& device) {
  ArvCamera* camera = device.camera;
  GErrorHolder error;
  auto fail = [&](const std::string& what) -> void { throw std::runtime_error("camera " + Label() + " " + what); };
  auto has = [&](const char* feature) {
    GErrorHolder e;
    return arv_camera_is_feature_available(camera, feature, e.out()) && !e;
  };
  auto require = [&](const char* feature, const std::string& why) {
    if (!has(feature)) fail("has no feature '" + std::string(feature) + "': " + why);
  };
  // Enumeration entries the camera offers for `feature` (empty if not an enumeration).
  auto entries = [&](const char* feature) {
    std::vector<std::string> out;
    GErrorHolder e;
    guint n = 0;
    const char** values = arv_camera_dup_available_enumerations_as_strings(camera, feature, &n, e.out());
    if (values) {
      for (guint i = 0; i < n; ++i) out.emplace_back(values[i]);
      g_free(values);
    }
    return out;
  };
  auto join = [](const std::vector<std::string>& items) {
    std::string s;
    for (const auto& item : items) s += (s.empty() ? "" : ", ") + item;
    return s;
  };
  auto set_string = [&](const char* feature, const std::string& value, const std::string& why) {
    require(feature, why);
    const auto offered = entries(feature);
    if (!offered.empty() && std::find(offered.begin(), offered.end(), value) == offered.end()) {
      fail("has no '" + value + "' for feature '" + feature + "' (it offers: " + join(offered) + "): " + why);
    }
    arv_camera_set_string(camera, feature, value.c_str(), error.out());
    if (error) fail("refused " + std::string(feature) + " = " + value + ": " + error.message());
  };
  auto set_if_offered = [&](const char* feature, const char* value) {
    if (!has(feature)) return;
    const auto offered = entries(feature);
    if (!offered.empty() && std::find(offered.begin(), offered.end(), value) == offered.end()) return;
    arv_camera_set_string(camera, feature, value, error.out());
    if (error) fail("refused " + std::string(feature) + " = " + value + ": " + error.message());
  };

  arv_camera_stop_acquisition(camera, error.out());  // a camera left streaming by a crashed program
  error.Clear();

  // Pixel format.
  require("PixelFormat", "the pixel format cannot be chosen");
  {
    const auto offered = entries("PixelFormat");
    if (!offered.empty() && std::find(offered.begin(), offered.end(), options_.pixel_format) == offered.end()) {
      std::vector<std::string> usable;
      for (const auto& name : offered)
        if (ParseMonoPixelFormat(name)) usable.push_back(name);
      fail("has no pixel format '" + options_.pixel_format + "' (it offers: " + join(offered) + "; of these irmocap reads " +
           (usable.empty() ? std::string("none") : join(usable)) + ")");
    }
    arv_camera_set_pixel_format_from_string(camera, options_.pixel_format.c_str(), error.out());
    if (error) fail("refused PixelFormat = " + options_.pixel_format + ": " + error.message());
  }

  // Region: offsets to 0 first so that any width fits, then the size, then the offsets.
  // Nothing given (all 0): the camera keeps its current region.
  const bool set_region = options_.width > 0 || options_.height > 0 || options_.x > 0 || options_.y > 0;
  int want_x = 0, want_y = 0, want_w = 0, want_h = 0;
  {
    gint cx = 0, cy = 0, cw = 0, ch = 0;
    arv_camera_get_region(camera, &cx, &cy, &cw, &ch, error.out());
    if (error) fail("cannot read its region: " + error.message());
    want_x = set_region ? options_.x : cx;
    want_y = set_region ? options_.y : cy;
    want_w = options_.width > 0 ? options_.width : cw;
    want_h = options_.height > 0 ? options_.height : ch;
  }
  if (set_region) {
    gint min_w = 0, max_w = 0, min_h = 0, max_h = 0;
    arv_camera_get_width_bounds(camera, &min_w, &max_w, error.out());
    if (error) fail("cannot read its width range: " + error.message());
    arv_camera_get_height_bounds(camera, &min_h, &max_h, error.out());
    if (error) fail("cannot read its height range: " + error.message());
    if (want_w < min_w || want_w > max_w || want_h < min_h || want_h > max_h) {
      fail("cannot use a " + std::to_string(want_w) + "x" + std::to_string(want_h) + " region (width " +
           std::to_string(min_w) + ".." + std::to_string(max_w) + ", height " + std::to_string(min_h) + ".." +
           std::to_string(max_h) + ")");
    }
    arv_camera_set_region(camera, 0, 0, want_w, want_h, error.out());
    if (error) fail("refused the region size " + std::to_string(want_w) + "x" + std::to_string(want_h) + ": " + error.message());
    if (want_x > 0 || want_y > 0) {
      arv_camera_set_region(camera, want_x, want_y, want_w, want_h, error.out());
      if (error) fail("refused the region offset " + std::to_string(want_x) + "," + std::to_string(want_y) + ": " + error.message());
    }
  }
  {
    gint x = 0, y = 0, w = 0, h = 0;
    arv_camera_get_region(camera, &x, &y, &w, &h, error.out());
    if (error) fail("cannot read its region back: " + error.message());
    if (w != want_w || h != want_h || x != want_x || y != want_y) {
      fail("set the region to x=" + std::to_string(x) + " y=" + std::to_string(y) + " " + std::to_string(w) + "x" +
           std::to_string(h) + " instead of x=" + std::to_string(want_x) + " y=" + std::to_string(want_y) + " " +
           std::to_string(want_w) + "x" + std::to_string(want_h) +
           " (its region steps do not allow it): give a region the camera accepts");
    }
    if (width_ != 0 && (w != width_ || h != height_)) {
      fail("came back with a " + std::to_string(w) + "x" + std::to_string(h) + " image instead of " +
           std::to_string(width_) + "x" + std::to_string(height_));
    }
    if (width_ == 0) {  // first open: a re-open after a loss sets exactly this region
      options_.x = x;
      options_.y = y;
      options_.width = w;
      options_.height = h;
    }
    width_ = w;
    height_ = h;
  }

  // Frame rate (free-running) before the trigger: Aravis' helper switches triggering off.
  if (options_.trigger == TriggerMode::kFreeRunning && options_.frame_rate_hz > 0.0) {
    GErrorHolder e;
    if (!arv_camera_is_frame_rate_available(camera, e.out()) || e) {
      fail("has no feature 'AcquisitionFrameRate': its frame rate cannot be set; leave frame_rate_hz = 0 or use a trigger");
    }
    double lo = 0.0, hi = 0.0;
    arv_camera_get_frame_rate_bounds(camera, &lo, &hi, error.out());
    if (!error && (options_.frame_rate_hz < lo || options_.frame_rate_hz > hi)) {
      std::ostringstream m;
      m << "cannot run at " << options_.frame_rate_hz << " frames/s (AcquisitionFrameRate " << lo << ".." << hi << ")";
      fail(m.str());
    }
    error.Clear();
    arv_camera_set_frame_rate(camera, options_.frame_rate_hz, error.out());
    if (error) fail("refused AcquisitionFrameRate = " + std::to_string(options_.frame_rate_hz) + ": " + error.message());
  }

  // Trigger.
  switch (options_.trigger) {
    case TriggerMode::kFreeRunning:
      set_if_offered("TriggerSelector", "FrameStart");
      set_if_offered("TriggerMode", "Off");
      break;
    case TriggerMode::kHardware:
      set_if_offered("TriggerSelector", "FrameStart");
      set_string("TriggerMode", "On", "it cannot be triggered; use trigger = free-running");
      set_string("TriggerSource", options_.trigger_line,
                 "a hardware trigger needs an input line; use another line, trigger = software or free-running");
      set_if_offered("TriggerActivation", options_.trigger_activation.c_str());
      break;
    case TriggerMode::kSoftware:
      set_if_offered("TriggerSelector", "FrameStart");
      set_string("TriggerMode", "On", "it cannot be triggered; use trigger = free-running");
      set_string("TriggerSource", "Software", "it has no software trigger; use a hardware line or free-running");
      require("TriggerSoftware", "it has no software trigger command; use a hardware line or free-running");
      break;
  }

  // Exposure and gain (Aravis maps these to each vendor's feature names).
  if (options_.exposure_us > 0.0) {
    GErrorHolder e;
    if (!arv_camera_is_exposure_time_available(camera, e.out()) || e) {
      fail("has no feature 'ExposureTime': leave exposure_us = 0");
    }
    if (arv_camera_is_exposure_auto_available(camera, e.out()) && !e) arv_camera_set_exposure_time_auto(camera, ARV_AUTO_OFF, e.out());
    double lo = 0.0, hi = 0.0;
    arv_camera_get_exposure_time_bounds(camera, &lo, &hi, error.out());
    if (!error && (options_.exposure_us < lo || options_.exposure_us > hi)) {
      std::ostringstream m;
      m << "cannot expose " << options_.exposure_us << " us (ExposureTime " << lo << ".." << hi << " us)";
      fail(m.str());
    }
    error.Clear();
    arv_camera_set_exposure_time(camera, options_.exposure_us, error.out());
    if (error) fail("refused ExposureTime = " + std::to_string(options_.exposure_us) + " us: " + error.message());
  }
  if (options_.gain >= 0.0) {
    GErrorHolder e;
    if (!arv_camera_is_gain_available(camera, e.out()) || e) fail("has no feature 'Gain': leave gain unset (negative)");
    double lo = 0.0, hi = 0.0;
    arv_camera_get_gain_bounds(camera, &lo, &hi, error.out());
    if (!error && (options_.gain < lo || options_.gain > hi)) {
      std::ostringstream m;
      m << "cannot use gain " << options_.gain << " (Gain " << lo << ".." << hi << ")";
      fail(m.str());
    }
    error.Clear();
    arv_camera_set_gain(camera, options_.gain, error.out());
    if (error) fail("refused Gain = " + std::to_string(options_.gain) + ": " + error.message());
  }
  // Extra features of any type (integer, float, boolean, enumeration, string), from text.
  for (const auto& [feature, value] : options_.features) {
    const std::string why = "remove it from the camera features";
    require(feature.c_str(), why);
    const auto offered = entries(feature.c_str());
    if (!offered.empty() && std::find(offered.begin(), offered.end(), value) == offered.end()) {
      fail("has no '" + value + "' for feature '" + feature + "' (it offers: " + join(offered) + "): " + why);
    }
    ArvGcNode* node = arv_device_get_feature(arv_camera_get_device(camera), feature.c_str());
    if (!node || !ARV_IS_GC_FEATURE_NODE(node)) fail("has no settable feature '" + feature + "': " + why);
    arv_gc_feature_node_set_value_from_string(ARV_GC_FEATURE_NODE(node), value.c_str(), error.out());
    if (error) fail("refused " + feature + " = " + value + ": " + error.message());
  }

  // What the camera now does.
  {
    GErrorHolder e;
    exposure_us_ = arv_camera_is_exposure_time_available(camera, e.out()) && !e ? arv_camera_get_exposure_time(camera, e.out()) : 0.0;
    if (e) exposure_us_ = 0.0;
    e.Clear();
    frame_rate_hz_ = arv_camera_is_frame_rate_available(camera, e.out()) && !e ? arv_camera_get_frame_rate(camera, e.out()) : 0.0;
    if (e) frame_rate_hz_ = 0.0;
  }
  device.payload = arv_camera_get_payload(camera, error.out());
  if (error || device.payload == 0) fail("reports no payload size: " + error.message());
  const size_t needed = BytesForPixels(format_, static_cast<size_t>(width_) * static_cast<size_t>(height_));
  if (device.payload < needed) {
    fail("announces " + std::to_string(device.payload) + "-byte frames, less than a " + std::to_string(width_) + "x" +
         std::to_string(height_) + " " + options_.pixel_format + " image (" + std::to_string(needed) + " bytes)");
  }
  transfer_ns_ = static_cast<int64_t>(static_cast<double>(device.payload) * 8.0 / options_.link_bits_per_s * 1e9);
}

void AravisCamera::Open() {
  if (device_) return;
  auto device = Connect();
  ring_ = std::make_unique<CaptureRing>(options_.capture_buffers, width_, height_);
  std::lock_guard lock(device_mutex_);
  device_ = std::move(device);
  std::lock_guard stats_lock(stats_mutex_);
  stats_.connected = true;
}

void AravisCamera::StartCapture(AravisCameraListener* listener) {
  IRMOCAP_CHECK(listener != nullptr);
  if (thread_.joinable()) return;
  listener_ = listener;
  {
    std::lock_guard lock(device_mutex_);
    if (device_) {
      GErrorHolder error;
      arv_camera_start_acquisition(device_->camera, error.out());
      if (error) throw std::runtime_error("camera " + Label() + ": cannot start acquisition: " + error.message());
    }
  }
  ResetClockFit();
  thread_ = std::jthread([this](std::stop_token stop) { CaptureLoop(stop); });
}

void AravisCamera::StopCapture() {
  if (!thread_.joinable()) return;
  thread_.request_stop();
  thread_.join();
  std::lock_guard lock(device_mutex_);
  if (device_) {
    GErrorHolder error;
    arv_camera_stop_acquisition(device_->camera, error.out());
  }
}

void AravisCamera::Close() {
  StopCapture();
  std::unique_ptr<Device> device;
  {
    std::lock_guard lock(device_mutex_);
    device = std::move(device_);
  }
  device.reset();
  std::lock_guard stats_lock(stats_mutex_);
  stats_.connected = false;
}

bool AravisCamera::SoftwareTrigger() {
  std::lock_guard lock(device_mutex_);
  if (!device_) return false;
  GErrorHolder error;
  arv_camera_software_trigger(device_->camera, error.out());
  return !error;
}

AravisCameraStats AravisCamera::Stats() const {
  guint64 completed = 0, failures = 0, underruns = 0;
  {
    std::lock_guard lock(device_mutex_);
    if (device_ && device_->stream) arv_stream_get_statistics(device_->stream, &completed, &failures, &underruns);
  }
  std::lock_guard lock(stats_mutex_);
  AravisCameraStats stats = stats_;
  stats.stream_underruns += underruns;  // this connection's, on top of earlier ones
  return stats;
}

void AravisCamera::ResetClockFit() {
  if (clock_) clock_->Forget(index_);
  offset_count_ = 0;
  offset_next_ = 0;
  have_raw_id_ = false;
  id_epoch_ = 0;
}

int64_t AravisCamera::FitHostTime(int64_t camera_ns, int64_t receive_ns) {
  const int64_t exposure_ns = static_cast<int64_t>(exposure_us_ * 1000.0);
  const int64_t to_mid = options_.timestamp_at_exposure_end ? -exposure_ns / 2 : exposure_ns / 2;
  if (camera_ns == 0) return receive_ns - transfer_ns_ - exposure_ns / 2;  // no camera clock
  offset_samples_[offset_next_] = receive_ns - camera_ns;
  offset_next_ = (offset_next_ + 1) % kOffsetWindow;
  offset_count_ = std::min(offset_count_ + 1, kOffsetWindow);
  int64_t best = std::numeric_limits<int64_t>::max();
  for (size_t i = 0; i < offset_count_; ++i) best = std::min(best, offset_samples_[i]);
  if (clock_) best = clock_->Update(index_, best);
  const int64_t offset = best - transfer_ns_;
  {
    std::lock_guard lock(stats_mutex_);
    stats_.clock_offset_ns = offset;
  }
  return camera_ns + offset + to_mid;
}

bool AravisCamera::CaptureOne(Device& device, int64_t* last_frame_ns, int64_t loss_timeout_ns) {
  ArvBuffer* buffer = arv_stream_timeout_pop_buffer(device.stream, kPopTimeoutUs);
  const int64_t now_ns = SteadyNowNs();
  if (!buffer) return !device.control_lost && now_ns - *last_frame_ns < loss_timeout_ns;
  *last_frame_ns = now_ns;  // the camera is alive, whatever the buffer holds
  const ArvBufferStatus status = arv_buffer_get_status(buffer);
  auto drop = [&](bool incomplete, const std::string& reason) {
    arv_stream_push_buffer(device.stream, buffer);
    {
      std::lock_guard lock(stats_mutex_);
      (incomplete ? stats_.incomplete_buffers : stats_.failed_buffers) += 1;
    }
    listener_->OnDropped(index_, reason);
    return true;
  };
  if (status != ARV_BUFFER_STATUS_SUCCESS) {
    const bool incomplete = status == ARV_BUFFER_STATUS_MISSING_PACKETS || status == ARV_BUFFER_STATUS_SIZE_MISMATCH ||
                            status == ARV_BUFFER_STATUS_ABORTED || status == ARV_BUFFER_STATUS_TIMEOUT;
    return drop(incomplete, std::string("buffer status ") + std::to_string(static_cast<int>(status)) +
                                (incomplete ? " (incomplete: packets lost; check the link and the packet size)" : " (failed)"));
  }
  gint bx = 0, by = 0, bw = 0, bh = 0;
  arv_buffer_get_image_region(buffer, &bx, &by, &bw, &bh);
  if (bw != width_ || bh != height_ || arv_buffer_get_image_pixel_format(buffer) != static_cast<ArvPixelFormat>(format_)) {
    return drop(false, "image is " + std::to_string(bw) + "x" + std::to_string(bh) + ", not the configured " +
                           std::to_string(width_) + "x" + std::to_string(height_) + " " + options_.pixel_format);
  }
  size_t size = 0;
  const auto* data = static_cast<const uint8_t*>(arv_buffer_get_data(buffer, &size));
  const size_t pixels = static_cast<size_t>(width_) * static_cast<size_t>(height_);
  if (!data || size < BytesForPixels(format_, pixels)) return drop(true, "buffer shorter than its image");
  std::shared_ptr<FrameBuffer> image = ring_->pool.TryAcquire();
  if (!image) {
    arv_stream_push_buffer(device.stream, buffer);
    {
      std::lock_guard lock(stats_mutex_);
      ++stats_.capture_underruns;
    }
    listener_->OnDropped(index_, "no free capture buffer (the consumer holds them all)");
    return true;
  }
  ConvertToGrey8(format_, data, pixels, image->data());
  const auto camera_ns = static_cast<int64_t>(arv_buffer_get_timestamp(buffer));
  const auto system_ns = static_cast<int64_t>(arv_buffer_get_system_timestamp(buffer));
  const uint64_t raw_id = arv_buffer_get_frame_id(buffer);
  arv_stream_push_buffer(device.stream, buffer);

  // GigE Vision 1.x block ids are 16 bit and skip 0: unwrap them to a 64-bit count.
  if (have_raw_id_ && raw_id < last_raw_id_ && last_raw_id_ <= 0xffff && last_raw_id_ - raw_id > 0x8000) id_epoch_ += 0xffff;
  have_raw_id_ = true;
  last_raw_id_ = raw_id;
  const int64_t receive_ns = system_ns > 0 ? system_ns + (SteadyNowNs() - RealtimeNowNs()) : now_ns;
  SyncFrame frame;
  frame.timestamp_ns = FitHostTime(camera_ns, receive_ns);
  frame.frame_id = raw_id + id_epoch_;
  frame.arrival_ns = now_ns;
  frame.image = std::move(image);
  {
    std::lock_guard lock(stats_mutex_);
    ++stats_.frames;
  }
  listener_->OnFrame(index_, std::move(frame));
  return true;
}

void AravisCamera::CaptureLoop(std::stop_token stop) {
  int64_t last_frame_ns = SteadyNowNs() + kStartupGraceNs;
  int64_t next_attempt_ns = 0;
  bool recovering = false;
  bool reopened = false;            // this connection is a re-open after a loss
  int64_t grace_until_ns = 0;       // the re-open's grace (kReconnectGraceNs after its first frame)
  uint64_t frames_at_connect = FramesSoFar();
  std::shared_ptr<const std::atomic<bool>> previous_released;  // the dead connection's release
  while (!stop.stop_requested()) {
    Device* device = nullptr;
    {
      std::lock_guard lock(device_mutex_);
      device = device_.get();
    }
    if (device) {
      const uint64_t frames_before = FramesSoFar();
      const int64_t loss_timeout_ns = recovering || SteadyNowNs() < grace_until_ns
                                          ? std::max(options_.loss_timeout_ns, kReconnectGraceNs)
                                          : options_.loss_timeout_ns;
      if (CaptureOne(*device, &last_frame_ns, loss_timeout_ns)) {
        if (recovering && FramesSoFar() > frames_before && FramesSoFar() - frames_at_connect >= kFramesToBeBack) {
          recovering = false;
          grace_until_ns = SteadyNowNs() + kReconnectGraceNs;
          {
            std::lock_guard lock(stats_mutex_);
            ++stats_.recovered;
          }
          listener_->OnRecovered(index_);
        }
        continue;
      }
      const bool control_lost = device->control_lost;
      // A re-opened camera that did not deliver kFramesToBeBack frames is not lost again: it was
      // never back (a restarted camera may answer its control channel before it streams, or
      // send a frame and stall). Dropped quietly and re-opened; the loss already reported stands
      // until frames come.
      const bool never_back = recovering;
      std::unique_ptr<Device> dead;
      guint64 completed = 0, failures = 0, underruns = 0;
      {
        std::lock_guard lock(device_mutex_);
        if (device_->stream) arv_stream_get_statistics(device_->stream, &completed, &failures, &underruns);
        dead = std::move(device_);
      }
      {
        std::lock_guard lock(stats_mutex_);
        if (!never_back) ++stats_.lost;
        stats_.connected = false;
        stats_.stream_underruns += underruns;
      }
      std::ostringstream reason;
      const int64_t gap_ms = std::max<int64_t>(0, SteadyNowNs() - last_frame_ns) / 1'000'000;
      if (control_lost) {
        reason << "the camera stopped answering (GigE Vision heartbeat failed)";
      } else {
        reason << "no frame for " << loss_timeout_ns / 1'000'000 << " ms";
      }
      const uint64_t frames = FramesSoFar() - frames_at_connect;
      reason << " (last frame " << gap_ms << " ms ago; " << frames << " frames since "
             << (reopened ? "it was re-opened" : "capture started") << ")";
      if (!never_back) listener_->OnLost(index_, reason.str());
      // After the report, and not on this thread (see DeviceReaper).
      std::shared_ptr<Device> released(std::move(dead));
      previous_released = DeviceReaper::Instance().Release([released]() mutable { released.reset(); });
      recovering = false;
      grace_until_ns = 0;
      next_attempt_ns = SteadyNowNs() + options_.reconnect_interval_ns;
      continue;
    }
    if (SteadyNowNs() < next_attempt_ns || (previous_released && !previous_released->load())) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // not yet, or the dead connection is not released
      continue;
    }
    previous_released.reset();
    try {
      auto fresh = Connect();
      GErrorHolder error;
      arv_camera_start_acquisition(fresh->camera, error.out());
      if (error) throw std::runtime_error(error.message());
      ResetClockFit();
      {
        std::lock_guard lock(device_mutex_);
        device_ = std::move(fresh);
      }
      {
        std::lock_guard lock(stats_mutex_);
        stats_.connected = true;
      }
      last_frame_ns = SteadyNowNs() + kStartupGraceNs;
      recovering = true;
      reopened = true;
      frames_at_connect = FramesSoFar();
    } catch (const std::exception&) {
      next_attempt_ns = SteadyNowNs() + options_.reconnect_interval_ns;  // not back yet
    }
  }
}

}  // namespace irmocap
