#pragma once
// Real-time scheduling for the time-critical threads, as the capture hosts of professional systems
// run them: a camera node's capture and detect-and-publish loop, the solver's source thread (the
// DDS samples in, the frame-set synchronizer) and its pipeline thread. Under SCHED_FIFO a woken
// thread takes a core from every normal thread at once (a compiler, a browser) instead of waiting
// for its turn in the fair scheduler. Off by default; when the OS refuses (no CAP_SYS_NICE and
// RLIMIT_RTPRIO below the priority), one warning says what to do and the thread runs on as before.
#include <string>

namespace irmocap {

struct RealtimeOptions {
  // 1..99: SCHED_FIFO at this priority (99 the highest; the kernel's own threads run at 50 or
  // 99: 10-40 suits us). 0: off, the normal scheduler.
  int priority = 0;
  // mlockall(MCL_CURRENT | MCL_FUTURE): the process's memory stays in RAM, no page fault on the
  // hot path (also needs a permission: CAP_IPC_LOCK or RLIMIT_MEMLOCK).
  bool lock_memory = false;

  bool Any() const { return priority > 0 || lock_memory; }
  void Check() const;  // throws std::invalid_argument
};

// For the life of the object the calling thread runs under SCHED_FIFO at options.priority (nothing
// when 0), and with lock_memory the process's memory is locked (for good: other threads rely on
// it). The destructor puts the thread back to its previous policy. A refusal is printed once per
// process on stderr ("irmocap: warning: ..."), and Refusal() holds it ("" when all was granted).
class ScopedRealtime {
 public:
  explicit ScopedRealtime(const RealtimeOptions& options);
  ~ScopedRealtime();
  ScopedRealtime(const ScopedRealtime&) = delete;
  ScopedRealtime& operator=(const ScopedRealtime&) = delete;

  const std::string& Refusal() const { return refusal_; }

 private:
  bool changed_ = false;
  int previous_policy_ = 0;
  int previous_priority_ = 0;
  std::string refusal_;
};

// Names the calling thread (at most 15 characters; `top -H`, /proc/<pid>/task/<tid>/comm).
void NameThisThread(const char* name);

}  // namespace irmocap
