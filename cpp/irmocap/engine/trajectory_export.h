#pragma once
// Streaming export of the skeleton for long sessions: every frame's 20 joint positions (labels =
// H-Anim joint names, NaN where not found) go through a bounded queue to a writer thread that
// appends them to a TRC or CSM file (io/streaming_writer.h). The pipeline never waits for the
// disk: if the writer falls far behind, frames are dropped and counted. Finish() writes the
// complete file (atomic rename); a disk error is reported in Status() with the path of the
// partial file that holds every frame written so far.
#include <array>
#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "irmocap/engine/module.h"
#include "irmocap/io/streaming_writer.h"
#include "irmocap/util/bounded_queue.h"

namespace irmocap {

struct TrajectoryExportStatus {
  size_t frames_written = 0;
  size_t frames_dropped = 0;  // the writer was behind (queue full) or had failed
  bool finished = false;
  std::string error;           // empty unless writing failed
  std::filesystem::path path, partial_path;
};

class TrajectoryExportModule : public Module {
 public:
  // Throws FileError when `path` exists (and !overwrite) or cannot be created.
  TrajectoryExportModule(const std::filesystem::path& path, TrajectoryFormat format, double rate_hz,
                         bool overwrite = false, size_t queue_frames = 4096);
  ~TrajectoryExportModule() override;
  std::string Name() const override { return "trajectory_export"; }
  void Process(FrameContext& frame) override;
  // Stops taking frames, writes what is queued and the complete file. Throws FileError (the
  // status keeps the message). Safe to call twice.
  void Finish();
  TrajectoryExportStatus Status() const;

 private:
  using JointFrame = std::array<Vec3d, kNumJoints>;
  void WriterLoop();

  std::unique_ptr<StreamingTrajectoryWriter> writer_;
  BoundedQueue<JointFrame> queue_;
  std::atomic<size_t> dropped_{0};
  std::atomic<bool> finishing_{false};
  mutable std::mutex mutex_;
  std::string error_;
  bool finished_ = false;
  std::thread thread_;
};

}  // namespace irmocap
