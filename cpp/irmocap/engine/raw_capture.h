#pragma once
// The thesis' RAW capture (SYSTEM.md §7, thesis §5.5.4): the user asks for a number of skeleton
// records; they are collected in memory, one per frame with a skeleton, up to the count (at most
// what the memory budget holds, Capacity()), then written to a RAW file in one go. The writing
// runs on the capture's own thread, so the pipeline and the live outputs never wait for the disk.
// A write that fails (disk full, no permission) keeps the records in memory: WriteTo() another
// path, nothing is lost.
//
// Threads: Process() runs on the pipeline thread and only copies a fixed-size Skeleton into a
// buffer allocated by Start(); no allocation, no lock per frame. The other calls are for any
// thread (the UI, Python).
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "irmocap/engine/module.h"
#include "irmocap/io/raw.h"

namespace irmocap {

enum class CaptureState : int {
  kIdle = 0,       // nothing armed
  kCapturing = 1,  // collecting records
  kWriting = 2,    // the file is being written (the pipeline goes on)
  kWritten = 3,    // the last capture is on disk
  kFailed = 4,     // writing failed: the records are still in memory (WriteTo another path)
};
const char* ToString(CaptureState state);

struct CaptureStatus {
  CaptureState state = CaptureState::kIdle;
  size_t captured = 0;   // records collected so far
  size_t requested = 0;  // records asked for
  std::filesystem::path path;
  std::string error;     // what went wrong (kFailed), with what to do
  double write_time_s = 0.0;
};

class RawCaptureModule : public Module {
 public:
  static constexpr size_t kDefaultBudgetBytes = size_t{256} << 20;  // 256 MiB
  explicit RawCaptureModule(size_t memory_budget_bytes = kDefaultBudgetBytes);
  ~RawCaptureModule() override;
  RawCaptureModule(const RawCaptureModule&) = delete;
  RawCaptureModule& operator=(const RawCaptureModule&) = delete;

  std::string Name() const override { return "raw_capture"; }
  void Process(FrameContext& frame) override;

  // The most records the memory budget holds (what the thesis' dialog reports).
  size_t Capacity() const { return capacity_; }
  // Arms a capture of `count` records into `path`. Throws std::invalid_argument when count is 0
  // or above Capacity(), or when a capture is running or being written; FileError when `path`
  // exists and overwriting is not allowed (checked now, so the user learns it before capturing).
  void Start(const std::filesystem::path& path, size_t count, const RawWriteOptions& options = {});
  // Ends the capture now and writes what was collected (nothing to do when idle).
  void Stop();
  // Writes the records in memory (after kFailed, or again) to another path, on the capture thread.
  void WriteTo(const std::filesystem::path& path, const RawWriteOptions& options = {});
  CaptureStatus Status() const;
  // Blocks until nothing is being captured or written, or the timeout passes; true if done.
  bool WaitUntilDone(double timeout_s) const;

 private:
  void WriterLoop();
  void HandOff();  // pipeline thread: capture complete -> the writer

  const size_t capacity_;
  std::vector<Skeleton> records_;           // allocated by Start, filled by Process
  std::atomic<int> state_{static_cast<int>(CaptureState::kIdle)};
  std::atomic<size_t> captured_{0};
  size_t requested_ = 0;
  mutable std::mutex mutex_;  // guards the fields below and hand-offs
  mutable std::condition_variable changed_;
  std::filesystem::path path_;
  RawWriteOptions options_;
  std::string error_;
  double write_time_s_ = 0.0;
  bool write_requested_ = false;
  bool quit_ = false;
  std::thread writer_;
};

}  // namespace irmocap
