#include "irmocap/net/stream_server.h"

#include <chrono>
#include <stdexcept>

#include "irmocap/util/check.h"

namespace irmocap {

StreamServer::StreamServer(StreamDescription description, size_t queue_frames)
    : description_(std::move(description)), ring_(std::max<size_t>(queue_frames, 2)) {
  for (StreamFrame& f : ring_) {
    f.rigid_bodies.reserve(description_.rigid_bodies.size());
    f.markers.reserve(256);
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
    StreamFrame& slot = ring_[head_ % ring_.size()];
    // Copy-assign keeps the slot's vector capacity: no allocation once warmed up.
    slot.frame_number = frame.frame_number;
    slot.timestamp_ns = frame.timestamp_ns;
    slot.processed_host_ns = frame.processed_host_ns;
    slot.rigid_bodies.assign(frame.rigid_bodies.begin(), frame.rigid_bodies.end());
    slot.markers.assign(frame.markers.begin(), frame.markers.end());
    slot.has_skeleton = frame.has_skeleton;
    slot.joint_mm = frame.joint_mm;
    slot.joint_rotation = frame.joint_rotation;
    slot.joint_known = frame.joint_known;
    ++head_;
  }
  wake_.notify_one();
}

void StreamServer::Loop() {
  StreamFrame local;  // the sender works on its own copy, outside the lock
  local.rigid_bodies.reserve(description_.rigid_bodies.size());
  local.markers.reserve(256);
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
    StreamFrame& slot = ring_[tail_ % ring_.size()];
    local.frame_number = slot.frame_number;
    local.timestamp_ns = slot.timestamp_ns;
    local.processed_host_ns = slot.processed_host_ns;
    local.rigid_bodies.assign(slot.rigid_bodies.begin(), slot.rigid_bodies.end());
    local.markers.assign(slot.markers.begin(), slot.markers.end());
    local.has_skeleton = slot.has_skeleton;
    local.joint_mm = slot.joint_mm;
    local.joint_rotation = slot.joint_rotation;
    local.joint_known = slot.joint_known;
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
  std::lock_guard<std::mutex> lock(mutex_);
  return StreamServerStats{head_, sent_.load(), dropped_.load(), send_errors_.load()};
}

}  // namespace irmocap
