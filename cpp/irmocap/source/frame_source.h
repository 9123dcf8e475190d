#pragma once
// FrameSource: the lifecycle every backend (replay, synthetic, aravis, later v4l2) follows.
//
//   Open()  -> validates and allocates (pools sized by SourceOptions); throws on bad input
//   Start() -> starts the producer thread (capture/decoding runs there, never on the caller)
//   WaitForFrameSet(timeout) -> next frame set; nullptr on timeout or at the end of the stream
//   Stop()  -> returns after the producer thread has finished
//   Close() -> releases devices and files
//
// Frame sets come from a pool of `pool_size` sets; the consumer returns one by dropping its
// shared_ptr. When the pool is exhausted a live source drops the frame (counted as an underrun
// and a drop); a replay source waits instead, so replay never loses a frame.
#include <atomic>
#include <chrono>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/source/frame.h"
#include "irmocap/source/source_event.h"
#include "irmocap/util/bounded_queue.h"
#include "irmocap/util/object_pool.h"
#include "irmocap/util/realtime.h"

namespace irmocap {

struct SourceOptions {
  // Frame sets in the pool (each holds one image buffer per camera). It bounds how many
  // sets can be alive at once: queued, in the pipeline, and held by consumers.
  size_t pool_size = 8;
  // Decoded frame sets waiting for the consumer.
  size_t queue_size = 4;
  // Replay only: deliver at the recorded rate (timestamps) instead of as fast as possible.
  bool paced = false;
  double speed = 1.0;  // pacing speed factor (2.0 = twice as fast as recorded)
  // Live sources drop the oldest queued set when the consumer is slow; replay blocks.
  QueueFullPolicy queue_policy = QueueFullPolicy::kBlock;
  // The producer thread (capture, decoding, a DDS source's samples in) under SCHED_FIFO (off by default).
  RealtimeOptions realtime;

  void Check() const;  // throws std::invalid_argument
};

struct CameraStream {
  std::string name;
  int width = 0;
  int height = 0;
};

class FrameSource {
 public:
  virtual ~FrameSource();
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  void Open();
  void Start();
  void Stop();
  void Close();

  // Next frame set in order. nullptr on timeout, or at the end of the stream (then Finished()).
  // Rethrows an error raised on the producer thread (e.g. a corrupt image) exactly once.
  std::shared_ptr<const FrameSet> WaitForFrameSet(std::chrono::nanoseconds timeout);
  bool Finished() const;
  // Events of a live source (camera lost / recovered, incomplete sets, late frames) since the
  // last call, oldest first. Sources without events return none.
  virtual std::vector<SourceEvent> TakeEvents() { return {}; }

  SourceStats Stats() const;
  const std::vector<CameraStream>& Cameras() const { return cameras_; }
  virtual std::optional<uint64_t> FrameCount() const { return std::nullopt; }
  virtual double NominalFps() const = 0;
  // The rig the source's cameras come with, after Open(): a recorded session's, the simulator's;
  // none for live cameras (Session then needs a rig file).
  virtual std::optional<Rig> OwnRig() const { return std::nullopt; }
  virtual std::string Describe() const = 0;
  // Repositions a seekable source; the next set delivered has index `frame_index`.
  // Allowed while stopped or running. Throws std::invalid_argument if out of range or unsupported.
  void Seek(uint64_t frame_index);
  virtual bool IsSeekable() const { return false; }
  // Replay pacing, changeable while running (the next produced set uses it): deliver at the
  // recorded rate times `speed`, or as fast as possible. Throws std::invalid_argument if speed <= 0.
  void SetPacing(bool paced, double speed);
  bool Paced() const { return paced_; }
  double Speed() const { return speed_; }
  // Paces from the next produced set on as if the stream started there (after a pause: without
  // it a paced source would rush through the frames it owes).
  void RestartPacing() { ++pacing_epoch_; }
  bool IsOpen() const { return open_; }
  bool IsRunning() const { return running_; }

 protected:
  explicit FrameSource(SourceOptions options);

  // Backend hooks. OpenImpl fills cameras_ (and may throw FileError). ProduceNext fills the
  // buffers and timestamps of frame `index` in `set`; returns false at the end of the stream.
  // It runs on the producer thread and may throw: the error is passed to the consumer.
  virtual void OpenImpl() = 0;
  virtual void CloseImpl() {}
  virtual bool ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) = 0;
  virtual void SeekImpl(uint64_t /*frame_index*/) {}
  // Live sources only (drop policy). Called instead of ProduceNext when no free frame set or
  // buffer is left: consume the next frame set without delivering it (the camera does not
  // wait), so that the drop is counted once per lost set rather than once per retry. May
  // block until that set exists; returns false at the end of the stream.
  virtual bool DiscardNext() { return true; }
  // Called by Stop() after the producer thread was asked to stop and before it is joined:
  // a backend that blocks inside ProduceNext/DiscardNext wakes up there and returns false.
  virtual void InterruptImpl() {}
  // Start(): before the producer thread starts (live sources start acquisition here).
  // Stop(): after the producer thread has finished (live sources stop acquisition).
  virtual void StartImpl() {}
  virtual void StopImpl() {}
  // Stats(): a backend adds its own counters (failed buffers, lost cameras, ...).
  virtual void AddBackendStats(SourceStats& /*stats*/) const {}

  std::vector<CameraStream> cameras_;
  SourceOptions options_;

 private:
  void ProducerLoop(std::stop_token stop);

  bool open_ = false;
  bool running_ = false;
  std::atomic<bool> paced_{false};
  std::atomic<double> speed_{1.0};
  std::atomic<uint64_t> pacing_epoch_{0};  // bumped when the pace origin must be reset
  std::unique_ptr<ObjectPool<FrameSet>> set_pool_;
  std::vector<std::unique_ptr<ObjectPool<FrameBuffer>>> buffer_pools_;  // one per camera
  std::unique_ptr<BoundedQueue<std::shared_ptr<const FrameSet>>> queue_;
  std::jthread producer_;
  uint64_t next_index_ = 0;
  std::vector<std::shared_ptr<FrameBuffer>> producer_buffers_;  // producer thread only

  mutable std::mutex mutex_;
  std::exception_ptr error_;
  bool finished_ = false;
  SourceStats stats_;
};

}  // namespace irmocap
