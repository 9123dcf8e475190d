#include "irmocap/engine/raw_capture.h"

#include <chrono>

#include "irmocap/util/check.h"

namespace irmocap {

const char* ToString(CaptureState state) {
  switch (state) {
    case CaptureState::kIdle: return "idle";
    case CaptureState::kCapturing: return "capturing";
    case CaptureState::kWriting: return "writing";
    case CaptureState::kWritten: return "written";
    case CaptureState::kFailed: return "failed";
  }
  return "?";
}

RawCaptureModule::RawCaptureModule(size_t memory_budget_bytes)
    : capacity_(RawRecordCapacity(memory_budget_bytes)) {
  IRMOCAP_THROW_CHECK(capacity_ > 0) << "the RAW capture's memory budget of " << memory_budget_bytes
                                     << " bytes holds no record: give it at least a few kilobytes";
  writer_ = std::thread([this] { WriterLoop(); });
}

RawCaptureModule::~RawCaptureModule() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    quit_ = true;
  }
  changed_.notify_all();
  writer_.join();
}

void RawCaptureModule::Start(const std::filesystem::path& path, size_t count, const RawWriteOptions& options) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto state = static_cast<CaptureState>(state_.load());
  IRMOCAP_THROW_CHECK(state != CaptureState::kCapturing && state != CaptureState::kWriting)
      << "a RAW capture is " << ToString(state) << ": wait until it is written before starting another";
  IRMOCAP_THROW_CHECK(count > 0 && count <= capacity_)
      << "a RAW capture holds 1 to " << capacity_ << " records (the memory budget), asked for " << count;
  RefuseOverwrite(path, options.overwrite);
  records_.assign(count, Skeleton{});  // the only allocation: before the capture, not per frame
  requested_ = count;
  path_ = path;
  options_ = options;
  error_.clear();
  captured_.store(0);
  state_.store(static_cast<int>(CaptureState::kCapturing));
  changed_.notify_all();
}

void RawCaptureModule::Process(FrameContext& frame) {
  if (state_.load(std::memory_order_acquire) != static_cast<int>(CaptureState::kCapturing)) return;
  if (!frame.has_skeleton) return;
  const size_t i = captured_.load(std::memory_order_relaxed);
  if (i < requested_) {
    records_[i] = frame.skeleton.skeleton;
    captured_.store(i + 1, std::memory_order_release);
  }
  if (i + 1 >= requested_) HandOff();
}

void RawCaptureModule::HandOff() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (state_.load() != static_cast<int>(CaptureState::kCapturing)) return;
    state_.store(static_cast<int>(CaptureState::kWriting));
    write_requested_ = true;
  }
  changed_.notify_all();
}

void RawCaptureModule::Stop() {
  if (state_.load() == static_cast<int>(CaptureState::kCapturing)) HandOff();
}

void RawCaptureModule::WriteTo(const std::filesystem::path& path, const RawWriteOptions& options) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto state = static_cast<CaptureState>(state_.load());
    IRMOCAP_THROW_CHECK(state == CaptureState::kFailed || state == CaptureState::kWritten)
        << "there are no captured records to write (the capture is " << ToString(state) << ")";
    path_ = path;
    options_ = options;
    state_.store(static_cast<int>(CaptureState::kWriting));
    write_requested_ = true;
  }
  changed_.notify_all();
}

void RawCaptureModule::WriterLoop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    changed_.wait(lock, [this] { return quit_ || write_requested_; });
    if (quit_) return;
    write_requested_ = false;
    const std::filesystem::path path = path_;
    const RawWriteOptions options = options_;
    const size_t count = captured_.load();
    lock.unlock();
    // The pipeline no longer touches records_ (state is kWriting), so it is read without the lock.
    const auto start = std::chrono::steady_clock::now();
    std::string error;
    try {
      WriteRaw(path, std::span<const Skeleton>(records_.data(), count), options);
    } catch (const std::exception& e) {
      error = StrCat(e.what(), " (the ", count, " records are kept in memory: write them to another path)");
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    lock.lock();
    error_ = error;
    write_time_s_ = seconds;
    state_.store(static_cast<int>(error.empty() ? CaptureState::kWritten : CaptureState::kFailed));
    changed_.notify_all();
  }
}

CaptureStatus RawCaptureModule::Status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  CaptureStatus s;
  s.state = static_cast<CaptureState>(state_.load());
  s.captured = captured_.load();
  s.requested = requested_;
  s.path = path_;
  s.error = error_;
  s.write_time_s = write_time_s_;
  return s;
}

bool RawCaptureModule::WaitUntilDone(double timeout_s) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return changed_.wait_for(lock, std::chrono::duration<double>(timeout_s), [this] {
    const auto state = static_cast<CaptureState>(state_.load());
    return state != CaptureState::kCapturing && state != CaptureState::kWriting;
  });
}

}  // namespace irmocap
