#pragma once
#include <chrono>
#include <cstdint>
#include <thread>

namespace irmocap {

// Host monotonic clock in nanoseconds (std::chrono::steady_clock).
inline int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

inline void SleepUntilSteadyNs(int64_t t_ns) {
  std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t_ns)));
}

}  // namespace irmocap
