#include "irmocap/net/stream_server.h"

#include <chrono>
#include <stdexcept>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

// Copy-assign that keeps the target's vector capacity: no allocation once warmed up.
void CopyFrame(const StreamFrame& from, StreamFrame* to) {
  to->frame_number = from.frame_number;
  to->timestamp_ns = from.timestamp_ns;
  to->processed_host_ns = from.processed_host_ns;
  to->rigid_bodies.assign(from.rigid_bodies.begin(), from.rigid_bodies.end());
  to->markers.assign(from.markers.begin(), from.markers.end());
  to->has_skeleton = from.has_skeleton;
  to->joint_mm = from.joint_mm;
  to->joint_rotation = from.joint_rotation;
  to->joint_known = from.joint_known;
  to->more_skeletons.assign(from.more_skeletons.begin(), from.more_skeletons.end());
}

}  // namespace

StreamServer::StreamServer(StreamDescription description, size_t queue_frames)
    : description_(std::move(description)), ring_(std::max<size_t>(queue_frames, 2)) {
  IRMOCAP_THROW_CHECK(description_.more_skeletons.empty() || !description_.skeleton_name.empty())
      << "StreamDescription: more skeletons need a first one: set skeleton_name";
  const std::vector<std::string> skeletons = description_.SkeletonNames();
  for (size_t i = 0; i < skeletons.size(); ++i) {
    IRMOCAP_THROW_CHECK(!skeletons[i].empty()) << "StreamDescription: skeleton " << i + 1 << " has no name";
    for (size_t k = 0; k < i; ++k)
      IRMOCAP_THROW_CHECK(skeletons[k] != skeletons[i])
          << "StreamDescription: two skeletons are called '" << skeletons[i] << "'; name each actor once";
  }
  for (StreamFrame& f : ring_) {
    f.rigid_bodies.reserve(description_.rigid_bodies.size());
    f.markers.reserve(256);
    f.more_skeletons.reserve(description_.more_skeletons.size());
  }
}

StreamServer::~StreamServer() {
  // Subclasses call Stop() in their destructors (Close is theirs); this is the last resort.
  if (thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
}

void StreamServer::Start() {
  if (running_) return;
  Open();  // throws: nothing started
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = false;
  }
  running_ = true;
  thread_ = std::thread([this] { Loop(); });
}

void StreamServer::Stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
  running_ = false;
  Close();
}

void StreamServer::Publish(const StreamFrame& frame) {
  if (!running_) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (head_ - tail_ == ring_.size()) {  // full: the oldest unsent frame goes
      ++tail_;
      dropped_.fetch_add(1, std::memory_order_relaxed);
    }
    CopyFrame(frame, &ring_[head_ % ring_.size()]);
    ++head_;
  }
  wake_.notify_one();
}

void StreamServer::Loop() {
  StreamFrame local;  // the sender works on its own copy, outside the lock
  local.rigid_bodies.reserve(description_.rigid_bodies.size());
  local.markers.reserve(256);
  local.more_skeletons.reserve(description_.more_skeletons.size());
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    if (tail_ == head_) {
      wake_.wait_for(lock, std::chrono::milliseconds(PollIntervalMs()));
      if (stop_) break;
      if (tail_ == head_) {
        lock.unlock();
        try {
          Poll();
        } catch (const std::exception&) {
          CountSendError();
        }
        lock.lock();
        continue;
      }
    }
    CopyFrame(ring_[tail_ % ring_.size()], &local);
    ++tail_;
    lock.unlock();
    try {
      Send(local);
      sent_.fetch_add(1, std::memory_order_relaxed);
      Poll();
    } catch (const std::exception&) {
      CountSendError();
    }
    lock.lock();
  }
}

StreamServerStats StreamServer::Stats() const {
  const std::optional<uint64_t> clients = ClientsConnected();
  std::lock_guard<std::mutex> lock(mutex_);
  return StreamServerStats{head_, sent_.load(), dropped_.load(), send_errors_.load(), clients};
}

}  // namespace irmocap
