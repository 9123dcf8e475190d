#include "irmocap/util/realtime.h"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <iostream>

#include "irmocap/util/check.h"

namespace irmocap {

namespace {

// Several threads of one process ask for the same thing: the user needs to read it once.
std::atomic<bool> g_refusal_printed{false};

void PrintOnce(const std::string& warning) {
  if (!g_refusal_printed.exchange(true)) std::cerr << "irmocap: warning: " << warning << "\n";
}

constexpr const char* kHowToAllow =
    "allow it with `setcap cap_sys_nice,cap_ipc_lock+ep` on the Python binary, an rtprio (and memlock) limit in "
    "/etc/security/limits.conf, or run as root";

}  // namespace

void RealtimeOptions::Check() const {
  IRMOCAP_THROW_CHECK(priority >= 0 && priority <= 99)
      << "the real-time priority is 1-99 (SCHED_FIFO; 0: off), got " << priority;
}

ScopedRealtime::ScopedRealtime(const RealtimeOptions& options) {
  options.Check();
  std::string refused, instead;  // what the OS refused, and how the thread runs then
  if (options.priority > 0) {
    sched_param previous{};
    if (pthread_getschedparam(pthread_self(), &previous_policy_, &previous) == 0) {
      previous_priority_ = previous.sched_priority;
      sched_param wanted{};
      wanted.sched_priority = options.priority;
      const int error = pthread_setschedparam(pthread_self(), SCHED_FIFO, &wanted);
      if (error == 0) {
        changed_ = true;
      } else {
        refused = std::string("real-time scheduling (SCHED_FIFO at priority ") + std::to_string(options.priority) +
                  ") refused: " + std::strerror(error);
        instead = "the normal scheduler";
      }
    }
  }
  if (options.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    const int error = errno;
    refused += std::string(refused.empty() ? "" : ", ") + "locking the memory (mlockall) refused: " + std::strerror(error);
    instead += std::string(instead.empty() ? "" : " and ") + "pageable memory";
  }
  if (!refused.empty()) {
    refusal_ = refused + "; running with " + instead + "; " + kHowToAllow;
    PrintOnce(refusal_);
  }
}

ScopedRealtime::~ScopedRealtime() {
  if (!changed_) return;
  sched_param previous{};
  previous.sched_priority = previous_priority_;
  pthread_setschedparam(pthread_self(), previous_policy_, &previous);  // lowering needs no permission
}

void NameThisThread(const char* name) {
  char truncated[16] = {};
  std::strncpy(truncated, name, sizeof(truncated) - 1);
  pthread_setname_np(pthread_self(), truncated);
}

}  // namespace irmocap
