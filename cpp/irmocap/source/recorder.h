#pragma once
// Recorder: writes the frame sets of a running source into a recorded session folder
// (session_folder.h: session.toml, rig.toml, frames.csv, <cam>/000000.png or <cam>.mkv), lossless,
// while tracking goes on. The replay source reads the result back bit for bit.
//
// Threads and the queue. Offer() runs on the caller's thread (the pipeline: RecordModule) and
// never waits (unless wait_when_full, for offline sources): it puts the frame set into a ring of
// `queue_frames` slots and returns. `writer_threads` threads encode and write; writer t owns the
// cameras c with c % writer_threads == t and writes them frame after frame (PNG files in parallel,
// one FFV1 video per camera). When the ring is full the set is not recorded and a row goes to
// dropped.csv; the tracking never waits for the disk.
//
// The queue holds the source's pooled buffers (no copy): a queued set stays out of the source's
// frame pool until it is written. A live source needs SourceOptions::pool_size >= queue_size +
// queue_frames + ~4 (pipeline and callbacks), or it runs dry and drops frames while the disk is
// slow (RecommendedPoolSize). An offline source (replay, synthetic) simply waits.
//
// Compression. PNG files are deflated by libdeflate (png_writer.h) at png_level (1 by default:
// ~2.4:1 on dark noisy mocap images, ~150 MB/s per core here). With adaptive_png a writer that is
// more than half the queue behind stores its images uncompressed (level 0, still standard PNG,
// ~2 GB/s) until it catches up: the recording stays lossless and complete, the files larger.
// FFV1 (OpenCV/FFmpeg) is slower per pixel (BENCHMARKS.md section 10).
//
// Failures. A write that fails (disk full, no permission) stops the recording: the writers stop,
// the frames written completely so far are committed as a valid session folder whose
// session.toml [recording] says why it stopped (`stopped`), and Status().error carries the
// message. Space for the metadata (frames.csv, dropped.csv, session.toml, rig.toml) is reserved
// up front in "<folder>.partial/.reserve" and grown as frames come (a reservation that cannot
// grow stops the recording the same way), so a full disk cannot take the folder down with it.
// FFV1 cannot report a full disk (FFmpeg does not say), so for it the writers also stop when the
// file system has less than min_free_bytes left.
//
// dropped.csv (when anything was not recorded as captured; its row count is
// [recording] dropped_frames):
//   recorded_frame,source_frame,camera,reason
//   recorded_frame: the recorded frame the row comes before (or is, for a blank image);
//   source_frame: FrameSet::index; camera: a name, or * for the whole set; reason: one of
//   queue_full (the writers were behind), source_lost (the source never delivered that index:
//   its own queue or pool was full), no_image (the camera delivered nothing; a black image was
//   recorded in its place).
//
// No allocation per frame after warm-up: slots, PNG buffers and the timestamp table (grown by
// doubling) are reused; dropped.csv rows are small fixed records until Finish().
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/source/frame.h"
#include "irmocap/source/session_writer.h"

namespace irmocap {

struct RecorderOptions {
  ImageStorage storage = ImageStorage::kPng;
  bool overwrite = false;       // replace an existing folder
  int png_level = 1;            // 0 stored .. 12 smallest (libdeflate)
  bool adaptive_png = true;     // store uncompressed while a writer is more than half the queue behind
  size_t queue_frames = 16;     // frame sets waiting for the writers
  int writer_threads = 0;       // 0: one per camera, at most one per core
  bool wait_when_full = false;  // Offer() waits for room instead of dropping (offline sources only)
  uint64_t max_frames = 0;      // 0: no limit; else frames after this many are ignored (not drops)
  int64_t min_free_bytes = -1;  // stop when the disk has less left; -1: 0 for PNG, 4 frame sets + 16 MiB for FFV1
  void Check() const;           // throws std::invalid_argument
};

struct RecorderStatus {
  uint64_t offered = 0;       // frame sets given to Offer()
  uint64_t accepted = 0;      // queued for writing
  uint64_t written = 0;       // written completely (every camera)
  uint64_t dropped = 0;       // not recorded: queue full
  uint64_t source_lost = 0;   // indices the source skipped before the recorder saw them
  uint64_t blank_images = 0;  // camera images the source marked invalid (recorded black)
  uint64_t stored_uncompressed = 0;  // images stored at level 0 by adaptive_png
  uint64_t bytes_written = 0;        // image bytes (PNG) so far
  bool finished = false;      // Finish() has committed the folder
  bool stopped_early = false; // a failure ended the recording (see error)
  std::string error;          // what went wrong and what to do; empty if nothing
  std::filesystem::path folder;
  std::vector<double> writer_cpu_s;  // CPU time used by each writer thread
  std::vector<std::vector<size_t>> writer_cameras;  // cameras of each writer thread
};

class Recorder {
 public:
  // Creates "<folder>.partial" (FileError if `folder` exists and !overwrite, or cannot be made)
  // and starts the writer threads. `rig` gives the cameras (order of FrameSet::frames).
  Recorder(std::filesystem::path folder, Rig rig, double fps, RecorderOptions options = {});
  ~Recorder();  // Finish() if not done (errors are kept in Status())
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Queues one frame set (one frame per rig camera, rig order) for writing. Never blocks unless
  // wait_when_full. Returns false when the set is not recorded (queue full, limit reached,
  // stopped). Thread-safe, but sets must be offered in order.
  bool Offer(std::shared_ptr<const FrameSet> set);
  // True when max_frames were accepted or a failure stopped the recording.
  bool Done() const;
  // Writes what is queued, commits the folder and returns its status. Throws FileError if the
  // folder cannot be committed; a failure during the recording is not thrown but reported in
  // the status (the folder holds the frames before it). Safe to call twice.
  RecorderStatus Finish();
  RecorderStatus Status() const;

  // The source pool a live source needs so that this recorder cannot starve it.
  static size_t RecommendedPoolSize(size_t source_queue_size, size_t recorder_queue_frames) {
    return source_queue_size + recorder_queue_frames + 4;
  }

 private:
  enum class DropReason : uint8_t { kQueueFull, kSourceLost, kNoImage };
  struct DropNote {
    uint64_t recorded_frame;
    uint64_t source_frame;
    int32_t camera;  // -1: the whole set
    DropReason reason;
  };
  struct Slot {
    std::shared_ptr<const FrameSet> set;
    int remaining = 0;  // writer threads that have not written their cameras of it yet
  };

  void WriterLoop(size_t thread);
  void Fail(const std::string& message);  // under mutex_
  void GrowReserve(uint64_t needed_bytes);  // writer threads; may Fail
  uint64_t MetadataBytesNeeded() const;     // under mutex_
  uint64_t MinNextLocked() const;
  std::string DroppedCsv(uint64_t frame_count) const;

  std::filesystem::path folder_;
  RecorderOptions options_;
  size_t num_cameras_ = 0;
  std::unique_ptr<SessionWriter> writer_;
  std::vector<std::vector<size_t>> cameras_of_thread_;
  std::vector<std::thread> threads_;
  int64_t frame_set_bytes_ = 0;
  std::vector<uint8_t> black_pixels_;    // the largest camera's size, all 0
  std::vector<ImageView> blank_views_;   // per camera: black_pixels_ at its size
  int64_t min_free_bytes_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable work_, space_;
  std::vector<Slot> slots_;
  std::vector<uint64_t> next_;  // per thread: next recorded frame to write
  std::vector<int64_t> timestamps_ns_;  // [frame * cameras + camera]
  std::vector<DropNote> notes_;
  bool stopping_ = false;
  bool have_last_index_ = false;
  uint64_t last_index_ = 0;
  RecorderStatus status_;

  std::mutex reserve_mutex_;
  int reserve_fd_ = -1;
  uint64_t reserved_bytes_ = 0;
  std::filesystem::path reserve_path_;
};

}  // namespace irmocap
