#pragma once
// A fixed-size pool of reusable objects handed out as std::shared_ptr.
//
// The pool keeps one reference to every object; an object is free again as soon as every
// other reference has been dropped, wherever that happens. Acquire() never allocates, so a
// frame loop that acquires from a warmed-up pool is allocation-free.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "irmocap/util/check.h"

namespace irmocap {

template <typename T>
class ObjectPool {
 public:
  // `make` builds each of the `size` objects once, up front.
  ObjectPool(size_t size, const std::function<std::shared_ptr<T>()>& make) {
    IRMOCAP_THROW_CHECK(size > 0) << "pool size must be at least 1";
    objects_.reserve(size);
    for (size_t i = 0; i < size; ++i) objects_.push_back(make());
  }

  // The free object with the lowest index, or nullptr if all are in use (counted as an
  // underrun). Lowest first keeps the working set small: the same few objects (and their
  // grown buffers) are reused while the consumer keeps up.
  std::shared_ptr<T> TryAcquire() {
    std::lock_guard lock(mutex_);
    for (size_t i = 0; i < objects_.size(); ++i) {
      if (objects_[i].use_count() == 1) {
        std::atomic_thread_fence(std::memory_order_acquire);  // see the last user's writes
        ++acquired_;
        return objects_[i];
      }
    }
    ++underruns_;
    return nullptr;
  }

  // Waits up to `timeout` for a free object (polling; releases do not signal). Counts one
  // underrun if it had to wait at all.
  std::shared_ptr<T> Acquire(std::chrono::nanoseconds timeout) {
    auto object = TryAcquire();
    if (object) return object;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      std::lock_guard lock(mutex_);
      for (size_t i = 0; i < objects_.size(); ++i) {
        if (objects_[i].use_count() == 1) {
          std::atomic_thread_fence(std::memory_order_acquire);
          ++acquired_;
          return objects_[i];
        }
      }
    }
    return nullptr;
  }

  // Calls fn(T&) on every object nobody holds, e.g. to drop references an idle object keeps.
  template <typename Fn>
  void ForEachIdle(Fn&& fn) {
    std::lock_guard lock(mutex_);
    for (auto& object : objects_) {
      if (object.use_count() == 1) {
        std::atomic_thread_fence(std::memory_order_acquire);
        fn(*object);
      }
    }
  }

  size_t Size() const { return objects_.size(); }
  uint64_t Underruns() const {
    std::lock_guard lock(mutex_);
    return underruns_;
  }
  uint64_t Acquired() const {
    std::lock_guard lock(mutex_);
    return acquired_;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<std::shared_ptr<T>> objects_;
  uint64_t underruns_ = 0;
  uint64_t acquired_ = 0;
};

}  // namespace irmocap
