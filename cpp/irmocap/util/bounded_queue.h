#pragma once
// A bounded multi-producer multi-consumer queue with an explicit policy for a full queue.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <vector>
#include <mutex>
#include <optional>

#include "irmocap/util/check.h"

namespace irmocap {

enum class QueueFullPolicy {
  kBlock,       // Push waits for room (replay: nothing may be lost).
  kDropOldest,  // Push discards the oldest queued item (live consumers want the freshest frame).
  kDropNewest,  // Push discards the item being pushed.
};

template <typename T>
class BoundedQueue {
 public:
  // A ring buffer of `capacity` slots allocated once: push and pop never allocate.
  BoundedQueue(size_t capacity, QueueFullPolicy policy) : capacity_(capacity), policy_(policy) {
    IRMOCAP_THROW_CHECK(capacity > 0) << "queue capacity must be at least 1";
    slots_.resize(capacity);
  }

  // Returns false if the queue is closed or the item (or an older one) was dropped.
  bool Push(T item) {
    std::unique_lock lock(mutex_);
    if (closed_) return false;
    bool dropped = false;
    if (count_ >= capacity_) {
      switch (policy_) {
        case QueueFullPolicy::kBlock:
          not_full_.wait(lock, [&] { return closed_ || count_ < capacity_; });
          if (closed_) return false;
          break;
        case QueueFullPolicy::kDropOldest:
          PopFrontLocked();
          ++dropped_;
          dropped = true;
          break;
        case QueueFullPolicy::kDropNewest:
          ++dropped_;
          return false;
      }
    }
    slots_[(head_ + count_) % capacity_] = std::move(item);
    ++count_;
    not_empty_.notify_one();
    return !dropped;
  }

  // Waits up to `timeout` for an item. std::nullopt on timeout or when closed and drained.
  std::optional<T> Pop(std::chrono::nanoseconds timeout) {
    std::unique_lock lock(mutex_);
    if (!not_empty_.wait_for(lock, timeout, [&] { return closed_ || count_ > 0; })) return std::nullopt;
    if (count_ == 0) return std::nullopt;
    T item = PopFrontLocked();
    not_full_.notify_one();
    return item;
  }

  // Wakes all waiters; later pushes fail, pops drain what is left.
  void Close() {
    std::lock_guard lock(mutex_);
    closed_ = true;
    not_empty_.notify_all();
    not_full_.notify_all();
  }
  void Reopen() {
    std::lock_guard lock(mutex_);
    closed_ = false;
    while (count_ > 0) PopFrontLocked();
  }
  bool IsClosedAndEmpty() const {
    std::lock_guard lock(mutex_);
    return closed_ && count_ == 0;
  }
  void Clear() {
    std::lock_guard lock(mutex_);
    while (count_ > 0) PopFrontLocked();
    not_full_.notify_all();
  }
  size_t Size() const {
    std::lock_guard lock(mutex_);
    return count_;
  }
  uint64_t Dropped() const {
    std::lock_guard lock(mutex_);
    return dropped_;
  }
  size_t Capacity() const { return capacity_; }

 private:
  T PopFrontLocked() {
    T item = std::move(slots_[head_]);
    slots_[head_] = T();
    head_ = (head_ + 1) % capacity_;
    --count_;
    return item;
  }

  const size_t capacity_;
  const QueueFullPolicy policy_;
  mutable std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::vector<T> slots_;
  size_t head_ = 0, count_ = 0;
  uint64_t dropped_ = 0;
  bool closed_ = false;
};

}  // namespace irmocap
