#include "irmocap/source/frame_source.h"

#include "irmocap/util/check.h"
#include "irmocap/util/clock.h"

namespace irmocap {

const char* ToString(SourceEventKind kind) {
  switch (kind) {
    case SourceEventKind::kCameraLost: return "camera_lost";
    case SourceEventKind::kCameraRecovered: return "camera_recovered";
    case SourceEventKind::kIncompleteSet: return "incomplete_set";
    case SourceEventKind::kLateFrame: return "late_frame";
    case SourceEventKind::kFrameDropped: return "frame_dropped";
    case SourceEventKind::kFrameCorrupt: return "frame_corrupt";
  }
  return "unknown";
}

void SourceOptions::Check() const {
  IRMOCAP_THROW_CHECK(pool_size >= 2) << "SourceOptions.pool_size must be at least 2, got " << pool_size;
  IRMOCAP_THROW_CHECK(queue_size >= 1) << "SourceOptions.queue_size must be at least 1";
  IRMOCAP_THROW_CHECK(queue_size < pool_size)
      << "SourceOptions.queue_size (" << queue_size << ") must be smaller than pool_size (" << pool_size
      << ") or the consumer could never hold a frame set";
  IRMOCAP_THROW_CHECK(speed > 0.0) << "SourceOptions.speed must be positive, got " << speed;
  realtime.Check();
}

FrameSource::FrameSource(SourceOptions options) : options_(options) {
  options_.Check();
  paced_ = options_.paced;
  speed_ = options_.speed;
}

void FrameSource::SetPacing(bool paced, double speed) {
  IRMOCAP_THROW_CHECK(speed > 0.0) << Describe() << ": pacing speed must be positive, got " << speed;
  speed_ = speed;
  paced_ = paced;
  ++pacing_epoch_;
}

FrameSource::~FrameSource() = default;  // backends call Stop()/Close() in their destructors

void FrameSource::Open() {
  if (open_) return;
  OpenImpl();
  IRMOCAP_CHECK(!cameras_.empty()) << "a source must have cameras after OpenImpl";
  const size_t num_cameras = cameras_.size();
  set_pool_ = std::make_unique<ObjectPool<FrameSet>>(options_.pool_size, [num_cameras] {
    auto set = std::make_shared<FrameSet>();
    set->frames.resize(num_cameras);
    return set;
  });
  buffer_pools_.clear();
  for (const CameraStream& camera : cameras_) {
    const int w = camera.width, h = camera.height;
    buffer_pools_.push_back(std::make_unique<ObjectPool<FrameBuffer>>(
        options_.pool_size, [w, h] { return std::make_shared<FrameBuffer>(w, h); }));
  }
  queue_ = std::make_unique<BoundedQueue<std::shared_ptr<const FrameSet>>>(options_.queue_size, options_.queue_policy);
  open_ = true;
}

void FrameSource::Start() {
  IRMOCAP_THROW_CHECK(open_) << Describe() << ": Start() before Open()";
  if (running_) return;
  {
    std::lock_guard lock(mutex_);
    finished_ = false;
    error_ = nullptr;
  }
  queue_->Reopen();
  StartImpl();
  running_ = true;
  producer_ = std::jthread([this](std::stop_token stop) { ProducerLoop(stop); });
}

void FrameSource::Stop() {
  if (!running_) return;
  producer_.request_stop();
  InterruptImpl();  // wakes a producer waiting inside the backend (live cameras)
  queue_->Close();  // wakes a producer blocked on a full queue
  if (producer_.joinable()) producer_.join();
  StopImpl();
  running_ = false;
}

void FrameSource::Close() {
  Stop();
  if (!open_) return;
  queue_.reset();
  buffer_pools_.clear();
  set_pool_.reset();
  CloseImpl();
  open_ = false;
}

void FrameSource::Seek(uint64_t frame_index) {
  IRMOCAP_THROW_CHECK(IsSeekable()) << Describe() << " cannot seek";
  if (auto count = FrameCount()) {
    IRMOCAP_THROW_CHECK(frame_index < *count)
        << Describe() << ": seek to frame " << frame_index << " but the session has " << *count << " frames";
  }
  const bool was_running = running_;
  Stop();
  SeekImpl(frame_index);
  next_index_ = frame_index;
  if (queue_) queue_->Clear();
  if (was_running) Start();
}

void FrameSource::ProducerLoop(std::stop_token stop) {
  int64_t pace_origin_host_ns = 0, pace_origin_stream_ns = 0;
  bool pace_started = false;
  uint64_t pace_epoch = pacing_epoch_;
  NameThisThread("irm-source");
  try {
    const ScopedRealtime realtime(options_.realtime);
    while (!stop.stop_requested()) {
      // Replay waits for a free set; a live source (drop policy) does not.
      const bool may_wait = options_.queue_policy == QueueFullPolicy::kBlock;
      std::shared_ptr<FrameSet> set;
      while (!set && !stop.stop_requested()) {
        set = may_wait ? set_pool_->Acquire(std::chrono::milliseconds(50)) : set_pool_->TryAcquire();
        if (!set && !may_wait) break;
      }
      if (stop.stop_requested()) break;
      std::vector<std::shared_ptr<FrameBuffer>>& buffers = producer_buffers_;
      buffers.assign(cameras_.size(), nullptr);  // capacity kept: no allocation after the first set
      // A recycled set still references the buffers of its previous use: release them first.
      if (set) {
        for (Frame& frame : set->frames) {
          frame.buffer.reset();
          frame.markers2d.reset();
          frame.captured_host_ns = 0;
        }
      }
      bool have_buffers = set != nullptr;
      for (size_t c = 0; have_buffers && c < cameras_.size(); ++c) {
        while (!buffers[c] && !stop.stop_requested()) {
          buffers[c] = may_wait ? buffer_pools_[c]->Acquire(std::chrono::milliseconds(50))
                                : buffer_pools_[c]->TryAcquire();
          if (!buffers[c] && !may_wait) break;
        }
        have_buffers = buffers[c] != nullptr;
      }
      if (stop.stop_requested()) break;
      if (!have_buffers) {  // live: no room, this frame is lost (the camera does not wait)
        if (set) for (Frame& frame : set->frames) frame.buffer.reset();
        set.reset();
        buffers.assign(cameras_.size(), nullptr);
        if (!DiscardNext()) break;
        ++next_index_;
        std::lock_guard lock(mutex_);
        ++stats_.dropped;
        continue;
      }
      const uint64_t index = next_index_;
      if (!ProduceNext(index, *set, buffers)) break;
      set->index = index;
      const int64_t now_ns = SteadyNowNs();
      for (size_t c = 0; c < cameras_.size(); ++c) {
        Frame& frame = set->frames[c];
        frame.index = index;
        frame.host_timestamp_ns = now_ns;
        // A camera missing from this set (dropped, lost) has no image: the pipeline skips it.
        // A camera node's frame is its blobs (Frame::markers2d): its backend set the image, if
        // the node sent one (in buffers[c]), or none.
        if (!frame.markers2d) frame.image = frame.valid ? buffers[c]->View() : ImageView{};
        frame.buffer = std::move(buffers[c]);
      }
      int64_t due_ns = 0;  // paced: when this set is due (steady clock)
      if (paced_) {
        const int64_t stream_ns = set->frames[0].timestamp_ns;
        if (pace_epoch != pacing_epoch_) {  // speed changed or pacing restarted: new origin
          pace_epoch = pacing_epoch_;
          pace_started = false;
        }
        if (!pace_started) {
          pace_origin_host_ns = now_ns;
          pace_origin_stream_ns = stream_ns;
          pace_started = true;
        }
        const auto offset_ns = static_cast<int64_t>(static_cast<double>(stream_ns - pace_origin_stream_ns) / speed_);
        due_ns = pace_origin_host_ns + offset_ns;
        SleepUntilSteadyNs(due_ns);
        if (stop.stop_requested()) break;
      }
      // Captured here, unless the backend knows better (a camera node said when its host captured
      // it); a paced replay stands in for a live camera: its frame is "captured" when it is due
      // (a producer running late does not hide its delay).
      const int64_t captured_ns = due_ns != 0 ? due_ns : now_ns;
      for (Frame& frame : set->frames)
        if (frame.captured_host_ns == 0) frame.captured_host_ns = captured_ns;
      ++next_index_;
      // A drop policy's losses are counted by the queue (Stats() adds them); a blocking push
      // only fails when Stop() closed the queue.
      const bool accepted = queue_->Push(std::move(set));
      if (!accepted && options_.queue_policy == QueueFullPolicy::kBlock) break;
    }
    if (!stop.stop_requested()) {
      std::lock_guard lock(mutex_);
      finished_ = true;
    }
  } catch (...) {
    std::lock_guard lock(mutex_);
    error_ = std::current_exception();
    finished_ = true;
  }
  // Counters of the pools are read in Stats(); close the queue so the consumer sees the end.
  if (!stop.stop_requested()) queue_->Close();
}

std::shared_ptr<const FrameSet> FrameSource::WaitForFrameSet(std::chrono::nanoseconds timeout) {
  IRMOCAP_THROW_CHECK(open_) << Describe() << ": WaitForFrameSet() before Open()";
  auto item = queue_->Pop(timeout);
  if (item) {
    std::lock_guard lock(mutex_);
    ++stats_.delivered;
    return std::move(*item);
  }
  std::lock_guard lock(mutex_);
  if (error_) {
    std::exception_ptr error = error_;
    error_ = nullptr;
    std::rethrow_exception(error);
  }
  return nullptr;
}

bool FrameSource::Finished() const {
  std::lock_guard lock(mutex_);
  return finished_ && !error_ && (!queue_ || queue_->Size() == 0);
}

SourceStats FrameSource::Stats() const {
  SourceStats stats;
  {
    std::lock_guard lock(mutex_);
    stats = stats_;
  }
  if (set_pool_) stats.pool_underruns += set_pool_->Underruns();
  for (const auto& pool : buffer_pools_) stats.pool_underruns += pool->Underruns();
  if (queue_) stats.dropped += queue_->Dropped();
  AddBackendStats(stats);
  return stats;
}

}  // namespace irmocap
