#include "irmocap/engine/trajectory_export.h"

#include <cmath>
#include <limits>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

MarkerTrajectories JointMeta(double rate_hz) {
  MarkerTrajectories meta;
  meta.rate_hz = rate_hz;
  for (size_t j = 0; j < kNumJoints; ++j) meta.labels.emplace_back(JointName(static_cast<Joint>(j)));
  return meta;
}

}  // namespace

TrajectoryExportModule::TrajectoryExportModule(const std::filesystem::path& path, TrajectoryFormat format,
                                               double rate_hz, bool overwrite, size_t queue_frames)
    : writer_(std::make_unique<StreamingTrajectoryWriter>(path, format, JointMeta(rate_hz), overwrite)),
      queue_(queue_frames, QueueFullPolicy::kDropNewest) {
  thread_ = std::thread([this] { WriterLoop(); });
}

TrajectoryExportModule::~TrajectoryExportModule() {
  queue_.Close();
  if (thread_.joinable()) thread_.join();
}

void TrajectoryExportModule::Process(FrameContext& frame) {
  if (finishing_.load(std::memory_order_relaxed)) return;
  JointFrame joints;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  for (size_t j = 0; j < kNumJoints; ++j) {
    const auto p = frame.has_skeleton ? frame.skeleton.skeleton.Get(static_cast<Joint>(j)) : std::nullopt;
    joints[j] = p.value_or(Vec3d(kNaN));
  }
  if (!queue_.Push(joints)) dropped_.fetch_add(1, std::memory_order_relaxed);
}

void TrajectoryExportModule::WriterLoop() {
  while (true) {
    auto joints = queue_.Pop(std::chrono::milliseconds(100));
    if (!joints) {
      if (queue_.IsClosedAndEmpty()) return;
      continue;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_.empty()) {
        dropped_.fetch_add(1, std::memory_order_relaxed);  // the disk failed: this frame is lost, counted
        continue;
      }
    }
    try {
      writer_->Append(*joints);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = e.what();
      dropped_.fetch_add(1, std::memory_order_relaxed);
    }
  }
}

void TrajectoryExportModule::Finish() {
  finishing_ = true;
  queue_.Close();
  if (thread_.joinable()) thread_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  if (!error_.empty()) IRMOCAP_THROW(FileError) << error_;
  try {
    writer_->Finish();
    finished_ = true;
  } catch (const std::exception& e) {
    error_ = e.what();
    throw;
  }
}

TrajectoryExportStatus TrajectoryExportModule::Status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  TrajectoryExportStatus s;
  s.frames_written = writer_->frames();
  s.frames_dropped = dropped_.load();
  s.finished = finished_;
  s.error = error_;
  s.path = writer_->path();
  s.partial_path = writer_->partial_path();
  return s;
}

}  // namespace irmocap
