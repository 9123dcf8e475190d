#include "irmocap/source/aravis_source.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <sstream>

#include "irmocap/util/check.h"
#include "irmocap/util/clock.h"

namespace irmocap {
namespace {

constexpr size_t kEventCapacity = 1024;  // undelivered source events kept (then the oldest go)

std::vector<std::string> Split(const std::string& s, char separator) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t end = s.find(separator, start);
    parts.push_back(s.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) return parts;
    start = end + 1;
  }
}

double ParseNumber(const std::string& key, const std::string& value) {
  size_t used = 0;
  double number = 0.0;
  try {
    number = std::stod(value, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  IRMOCAP_THROW_CHECK(used == value.size() && !value.empty() && std::isfinite(number))
      << "aravis source: '" << key << "=" << value << "' is not a number";
  return number;
}

int64_t Milliseconds(const std::string& key, const std::string& value) {
  const double ms = ParseNumber(key, value);
  IRMOCAP_THROW_CHECK(ms >= 0.0) << "aravis source: " << key << " must not be negative, got " << value;
  return static_cast<int64_t>(std::llround(ms * 1e6));
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

void AravisSourceOptions::Check() const {
  IRMOCAP_THROW_CHECK(!cameras.empty()) << "aravis source: no cameras: give \"aravis:<id>,<id>\" (`irmocap cameras` lists the ids)";
  std::set<std::string> names, ids;
  for (const AravisCameraSpec& spec : cameras) {
    IRMOCAP_THROW_CHECK(!spec.name.empty() && !spec.id.empty())
        << "aravis source: a camera needs a name and an id (got name '" << spec.name << "', id '" << spec.id << "')";
    IRMOCAP_THROW_CHECK(names.insert(spec.name).second) << "aravis source: camera name '" << spec.name << "' given twice";
    IRMOCAP_THROW_CHECK(ids.insert(spec.id).second) << "aravis source: camera id '" << spec.id << "' given twice";
  }
  camera.Check();
  sync.Check();
  IRMOCAP_THROW_CHECK(software_trigger_hz >= 0.0 && std::isfinite(software_trigger_hz))
      << "aravis source: trigger_hz must be positive, got " << software_trigger_hz;
  IRMOCAP_THROW_CHECK(camera.trigger != TriggerMode::kSoftware || software_trigger_hz > 0.0)
      << "aravis source: trigger = software needs the rate to trigger at: set trigger_hz (e.g. trigger_hz=100)";
}

AravisSourceOptions ParseAravisSpec(const std::string& spec) {
  AravisSourceOptions options;
  const size_t query = spec.find('?');
  const std::string list = spec.substr(0, query);
  for (const std::string& item : Split(list, ',')) {
    IRMOCAP_THROW_CHECK(!item.empty()) << "aravis source '" << spec
                                       << "': an empty camera id (write \"aravis:<id>,<id>\", ids = serial, device id or IP)";
    const size_t eq = item.find('=');
    if (eq == std::string::npos) {
      options.cameras.push_back({item, item});
    } else {
      options.cameras.push_back({item.substr(0, eq), item.substr(eq + 1)});
    }
  }
  if (query == std::string::npos) {
    options.Check();
    return options;
  }
  AravisCameraOptions& camera = options.camera;
  for (const std::string& pair : Split(spec.substr(query + 1), '&')) {
    if (pair.empty()) continue;
    const size_t eq = pair.find('=');
    IRMOCAP_THROW_CHECK(eq != std::string::npos) << "aravis source: option '" << pair << "' needs a value (key=value)";
    const std::string key = pair.substr(0, eq), value = pair.substr(eq + 1);
    if (key == "pixel_format") {
      camera.pixel_format = value;
    } else if (key == "region") {
      const auto parts = Split(value, ',');
      IRMOCAP_THROW_CHECK(parts.size() == 4) << "aravis source: region=" << value << ": give x,y,width,height";
      camera.x = static_cast<int>(ParseNumber(key, parts[0]));
      camera.y = static_cast<int>(ParseNumber(key, parts[1]));
      camera.width = static_cast<int>(ParseNumber(key, parts[2]));
      camera.height = static_cast<int>(ParseNumber(key, parts[3]));
    } else if (key == "exposure_us") {
      camera.exposure_us = ParseNumber(key, value);
    } else if (key == "gain") {
      camera.gain = ParseNumber(key, value);
    } else if (key == "fps") {
      camera.frame_rate_hz = ParseNumber(key, value);
    } else if (key == "trigger") {
      const std::string v = Lower(value);
      if (v == "free" || v == "free-running" || v == "off") {
        camera.trigger = TriggerMode::kFreeRunning;
      } else if (v == "software") {
        camera.trigger = TriggerMode::kSoftware;
      } else if (v.starts_with("line") && v.size() > 4 &&
                 std::all_of(v.begin() + 4, v.end(), [](unsigned char c) { return std::isdigit(c); })) {
        camera.trigger = TriggerMode::kHardware;
        camera.trigger_line = "Line" + value.substr(4);
      } else {
        IRMOCAP_THROW_CHECK(false) << "aravis source: trigger=" << value
                                   << " is not a trigger: use free, software, or an input line such as Line0";
      }
    } else if (key == "trigger_hz") {
      options.software_trigger_hz = ParseNumber(key, value);
    } else if (key == "trigger_activation") {
      camera.trigger_activation = value;
    } else if (key == "sync") {
      if (value == "timestamp") {
        options.sync.key = SyncKey::kTimestamp;
      } else if (value == "frame_id") {
        options.sync.key = SyncKey::kFrameId;
      } else {
        IRMOCAP_THROW_CHECK(false) << "aravis source: sync=" << value << ": use timestamp or frame_id";
      }
    } else if (key == "tolerance_ms") {
      options.sync.tolerance_ns = Milliseconds(key, value);
    } else if (key == "max_wait_ms") {
      options.sync.max_wait_ns = Milliseconds(key, value);
    } else if (key == "incomplete") {
      IRMOCAP_THROW_CHECK(value == "deliver" || value == "drop")
          << "aravis source: incomplete=" << value << ": use deliver or drop";
      options.sync.deliver_incomplete = value == "deliver";
    } else if (key == "on_loss") {
      IRMOCAP_THROW_CHECK(value == "continue" || value == "stop")
          << "aravis source: on_loss=" << value << ": use continue (go on without the camera) or stop";
      options.on_camera_loss = value == "stop" ? CameraLossPolicy::kStop : CameraLossPolicy::kContinue;
    } else if (key == "loss_timeout_ms") {
      camera.loss_timeout_ns = Milliseconds(key, value);
    } else if (key == "reconnect_ms") {
      camera.reconnect_interval_ns = Milliseconds(key, value);
    } else if (key == "stream_buffers") {
      camera.stream_buffers = static_cast<size_t>(ParseNumber(key, value));
    } else if (key == "link_mbps") {
      camera.link_bits_per_s = ParseNumber(key, value) * 1e6;
    } else if (key == "clock") {
      IRMOCAP_THROW_CHECK(value == "shared" || value == "per_camera")
          << "aravis source: clock=" << value << ": use shared (one clock, e.g. PTP) or per_camera";
      options.shared_clock = value == "shared";
    } else if (key.starts_with("feature.") && key.size() > 8) {
      camera.features.emplace_back(key.substr(8), value);
    } else {
      IRMOCAP_THROW_CHECK(false)
          << "aravis source: unknown option '" << key
          << "' (known: pixel_format, region, exposure_us, gain, fps, trigger, trigger_hz, trigger_activation, sync, "
             "tolerance_ms, max_wait_ms, incomplete, on_loss, loss_timeout_ms, reconnect_ms, stream_buffers, link_mbps, "
             "clock, feature.<GenICam name>)";
    }
  }
  options.Check();
  return options;
}

// ---- the cameras' callbacks -------------------------------------------------------------

class AravisSource::Listener : public AravisCameraListener {
 public:
  explicit Listener(AravisSource* source) : source_(source) {}
  void OnFrame(size_t camera, SyncFrame frame) override {
    {
      std::lock_guard lock(source_->mutex_);
      source_->sync_->Add(camera, std::move(frame));
    }
    source_->changed_.notify_all();
  }
  void OnDropped(size_t camera, const std::string& reason) override {
    std::lock_guard lock(source_->mutex_);
    source_->PushEvent(SourceEventKind::kFrameDropped, static_cast<int>(camera),
                       "a frame of camera " + source_->cameras_open_[camera]->Label() + " was dropped: " + reason);
  }
  void OnLost(size_t camera, const std::string& reason) override {
    {
      std::lock_guard lock(source_->mutex_);
      AravisSource& s = *source_;
      s.sync_->SetActive(camera, false);
      ++s.cameras_lost_;
      const std::string label = s.cameras_open_[camera]->Label();
      std::ostringstream message;
      message << "camera " << label << " lost: " << reason;
      if (s.aravis_options_.on_camera_loss == CameraLossPolicy::kStop) {
        message << "; stopping (on_loss = stop). Check the camera's power, cable and network, or use on_loss = "
                   "continue to go on without it";
        if (s.fatal_.empty()) s.fatal_ = message.str();
      } else {
        message << "; going on without it (on_loss = continue) and re-opening it every "
                << s.aravis_options_.camera.reconnect_interval_ns / 1'000'000 << " ms";
      }
      s.PushEvent(SourceEventKind::kCameraLost, static_cast<int>(camera), message.str());
    }
    source_->changed_.notify_all();
  }
  void OnRecovered(size_t camera) override {
    {
      std::lock_guard lock(source_->mutex_);
      source_->sync_->SetActive(camera, true);
      ++source_->cameras_recovered_;
      source_->PushEvent(SourceEventKind::kCameraRecovered, static_cast<int>(camera),
                         "camera " + source_->cameras_open_[camera]->Label() + " is back and delivers frames again");
    }
    source_->changed_.notify_all();
  }

 private:
  AravisSource* source_;
};

// ---- AravisSource -------------------------------------------------------------------------

SourceOptions AravisSource::LiveSourceOptions() {
  SourceOptions options;
  options.queue_policy = QueueFullPolicy::kDropOldest;
  return options;
}

AravisSource::AravisSource(AravisSourceOptions options, SourceOptions source_options)
    : FrameSource(source_options), aravis_options_(std::move(options)), listener_(std::make_unique<Listener>(this)) {
  aravis_options_.Check();
  IRMOCAP_THROW_CHECK(options_.queue_policy != QueueFullPolicy::kBlock)
      << "aravis source: live cameras do not wait; use a dropping queue policy (AravisSource::LiveSourceOptions())";
  events_.reserve(kEventCapacity);
  sync_events_.reserve(kEventCapacity);
}

AravisSource::~AravisSource() { Close(); }

double AravisSource::NominalFps() const {
  if (aravis_options_.software_trigger_hz > 0.0) return aravis_options_.software_trigger_hz;
  if (!cameras_open_.empty()) return cameras_open_.front()->frame_rate_hz();
  return aravis_options_.camera.frame_rate_hz;
}

std::string AravisSource::Describe() const {
  std::ostringstream s;
  s << "aravis cameras";
  for (size_t c = 0; c < aravis_options_.cameras.size(); ++c) {
    s << (c ? ", " : " ");
    if (c < cameras_open_.size()) {
      s << cameras_open_[c]->Label();
    } else {
      s << aravis_options_.cameras[c].name;
    }
  }
  return s.str();
}

void AravisSource::OpenImpl() {
  // Frames the synchronizer may hold while it waits for a late camera: at the requested rate
  // (the camera's own rate is known only once it is open; the default covers 100 frames/s).
  SynchronizerOptions sync = aravis_options_.sync;
  const double requested_fps =
      aravis_options_.software_trigger_hz > 0.0 ? aravis_options_.software_trigger_hz : aravis_options_.camera.frame_rate_hz;
  if (requested_fps > 0.0) {
    sync.max_pending = std::max(sync.max_pending, static_cast<size_t>(static_cast<double>(sync.max_wait_ns) * requested_fps / 1e9) + 2);
  }
  AravisCameraOptions camera_options = aravis_options_.camera;
  camera_options.capture_buffers = options_.pool_size + sync.max_pending + 2;
  std::vector<std::unique_ptr<AravisCamera>> cameras;
  auto clock = aravis_options_.shared_clock ? std::make_shared<CameraClockDomain>(aravis_options_.cameras.size()) : nullptr;
  for (size_t c = 0; c < aravis_options_.cameras.size(); ++c) {
    const AravisCameraSpec& spec = aravis_options_.cameras[c];
    auto camera = std::make_unique<AravisCamera>(c, spec.name, spec.id, camera_options, clock);
    camera->Open();  // throws; the cameras opened so far close with `cameras`
    cameras.push_back(std::move(camera));
  }
  double fps = aravis_options_.software_trigger_hz > 0.0 ? aravis_options_.software_trigger_hz : cameras.front()->frame_rate_hz();
  if (fps > 0.0) {
    sync.period_ns = static_cast<int64_t>(1e9 / fps);
    IRMOCAP_THROW_CHECK(sync.key != SyncKey::kTimestamp || 2 * sync.tolerance_ns < sync.period_ns)
        << "aravis source: tolerance_ms = " << static_cast<double>(sync.tolerance_ns) / 1e6
        << " is not below half the frame period (" << static_cast<double>(sync.period_ns) / 1e6
        << " ms at " << fps << " frames/s): one set could mix two instants; lower tolerance_ms";
    // The synchronizer must hold every frame that comes while it waits for a late camera (more
    // than the capture ring was sized for only shows as counted capture underruns).
    const auto waited = static_cast<size_t>(sync.max_wait_ns / sync.period_ns) + 2;
    sync.max_pending = std::max(sync.max_pending, waited);
  }
  cameras_open_ = std::move(cameras);
  cameras_.clear();
  for (const auto& camera : cameras_open_) cameras_.push_back({camera->name(), camera->width(), camera->height()});
  std::lock_guard lock(mutex_);
  sync_ = std::make_unique<FrameSetSynchronizer>(cameras_open_.size(), sync);
}

void AravisSource::CloseImpl() {
  StopImpl();
  for (auto& camera : cameras_open_) camera->Close();
  cameras_open_.clear();
}

void AravisSource::StartImpl() {
  {
    std::lock_guard lock(mutex_);
    interrupted_ = false;
    fatal_.clear();
    sync_->Clear();
    for (size_t c = 0; c < cameras_open_.size(); ++c) sync_->SetActive(c, true);
  }
  for (auto& camera : cameras_open_) camera->StartCapture(listener_.get());
  if (aravis_options_.camera.trigger == TriggerMode::kSoftware) {
    trigger_thread_ = std::jthread([this](std::stop_token stop) { TriggerLoop(stop); });
  }
}

void AravisSource::StopImpl() {
  if (trigger_thread_.joinable()) {
    trigger_thread_.request_stop();
    trigger_thread_.join();
  }
  for (auto& camera : cameras_open_) camera->StopCapture();
  std::lock_guard lock(mutex_);
  if (sync_) sync_->Clear();
  for (SyncFrame& frame : ready_.frames) frame.image.reset();
}

void AravisSource::InterruptImpl() {
  {
    std::lock_guard lock(mutex_);
    interrupted_ = true;
  }
  changed_.notify_all();
}

void AravisSource::TriggerLoop(std::stop_token stop) {
  const auto period_ns = static_cast<int64_t>(1e9 / aravis_options_.software_trigger_hz);
  int64_t next_ns = SteadyNowNs();
  while (!stop.stop_requested()) {
    for (auto& camera : cameras_open_) camera->SoftwareTrigger();
    next_ns += period_ns;
    const int64_t now_ns = SteadyNowNs();
    if (next_ns < now_ns) next_ns = now_ns;  // fell behind (a camera was slow to answer): do not burst
    SleepUntilSteadyNs(next_ns);
  }
}

void AravisSource::PushEvent(SourceEventKind kind, int camera, std::string message) {
  if (events_.size() >= kEventCapacity) {
    events_.erase(events_.begin());
    ++events_dropped_;
  }
  SourceEvent event;
  event.kind = kind;
  event.camera = camera;
  if (camera >= 0 && static_cast<size_t>(camera) < aravis_options_.cameras.size())
    event.camera_name = aravis_options_.cameras[static_cast<size_t>(camera)].name;
  event.host_time_ns = SteadyNowNs();
  event.message = std::move(message);
  events_.push_back(std::move(event));
}

void AravisSource::DrainSyncEvents() {
  sync_events_.clear();
  sync_->TakeEvents(&sync_events_);
  for (const SyncEvent& e : sync_events_) {
    const std::string& name = aravis_options_.cameras[static_cast<size_t>(e.camera)].name;
    switch (e.kind) {
      case SyncEventKind::kMissingFrame:
        PushEvent(SourceEventKind::kIncompleteSet, e.camera,
                  "a frame set (key " + std::to_string(e.key) + ") went out without camera " + name +
                      ": its frame did not come in time");
        break;
      case SyncEventKind::kLateFrame:
        PushEvent(SourceEventKind::kLateFrame, e.camera,
                  "a frame of camera " + name + " (key " + std::to_string(e.key) +
                      ") came after its set had gone; raise max_wait_ms if this repeats");
        break;
      case SyncEventKind::kOverflow:
        PushEvent(SourceEventKind::kFrameDropped, e.camera,
                  "a frame of camera " + name + " was dropped: too many frames waiting for the other cameras");
        break;
    }
  }
}

bool AravisSource::WaitForSet() {
  std::unique_lock lock(mutex_);
  while (true) {
    if (interrupted_) return false;
    if (!fatal_.empty()) throw CameraLostError(fatal_);
    const int64_t now_ns = SteadyNowNs();
    const bool have = sync_->Pop(now_ns, &ready_);
    DrainSyncEvents();
    if (have) return true;
    const int64_t deadline_ns = std::min(sync_->NextDeadlineNs(), now_ns + 50'000'000);
    changed_.wait_until(lock, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(deadline_ns)));
  }
}

bool AravisSource::ProduceNext(uint64_t /*index*/, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) {
  if (!WaitForSet()) return false;
  int64_t earliest_ns = std::numeric_limits<int64_t>::max();
  for (size_t c = 0; c < ready_.frames.size(); ++c)
    if (ready_.present[c]) earliest_ns = std::min(earliest_ns, ready_.frames[c].timestamp_ns);
  for (size_t c = 0; c < set.frames.size(); ++c) {
    Frame& frame = set.frames[c];
    SyncFrame& synced = ready_.frames[c];
    if (ready_.present[c]) {
      // Hand the capture buffer itself to the set (no copy); the pool's buffer goes back.
      std::swap(buffers[c], synced.image);
      synced.image.reset();
      frame.timestamp_ns = synced.timestamp_ns;
      frame.device_frame_id = synced.frame_id;
      frame.valid = true;
    } else {
      frame.timestamp_ns = earliest_ns;  // the set's instant; there is no image
      frame.device_frame_id = 0;
      frame.valid = false;
    }
  }
  return true;
}

bool AravisSource::DiscardNext() {
  if (!WaitForSet()) return false;
  for (SyncFrame& frame : ready_.frames) frame.image.reset();
  return true;
}

std::vector<SourceEvent> AravisSource::TakeEvents() {
  std::lock_guard lock(mutex_);
  std::vector<SourceEvent> out;
  out.swap(events_);
  events_.reserve(kEventCapacity);
  return out;
}

std::vector<AravisSourceCameraStats> AravisSource::CameraStats() const {
  std::vector<AravisSourceCameraStats> out;
  for (const auto& camera : cameras_open_) out.push_back({camera->name(), camera->Stats()});
  return out;
}

SyncStats AravisSource::SynchronizerStats() const {
  std::lock_guard lock(mutex_);
  return sync_ ? sync_->Stats() : SyncStats{};
}

void AravisSource::AddBackendStats(SourceStats& stats) const {
  for (const auto& camera : cameras_open_) {
    const AravisCameraStats s = camera->Stats();
    stats.failed_buffers += s.failed_buffers;
    stats.incomplete_buffers += s.incomplete_buffers;
    stats.pool_underruns += s.capture_underruns + s.stream_underruns;
  }
  std::lock_guard lock(mutex_);
  if (sync_) {
    const SyncStats& s = sync_->Stats();
    stats.incomplete_sets += s.incomplete_sets;
    stats.late_frames += s.late_frames;
    stats.dropped += s.dropped_sets;
  }
  stats.cameras_lost += cameras_lost_;
  stats.cameras_recovered += cameras_recovered_;
}

}  // namespace irmocap
