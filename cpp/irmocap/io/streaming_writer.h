#pragma once
// Incremental export for long sessions: frames are appended to "<path>.partial" as they come
// (memory stays bounded however long the take), and Finish() writes the complete file: the
// header (which needs the frame count) followed by the rows, into a temporary file that is
// flushed to disk and renamed to `path`. Until then `path` does not exist: a reader never sees a
// half-written file. A failure (disk full, no permission) throws FileError naming the file; the
// rows written so far stay in the .partial file, which the message names.
#include <cstdio>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "irmocap/io/marker_trajectories.h"

namespace irmocap {

enum class TrajectoryFormat { kTrc, kCsm };
const char* ToString(TrajectoryFormat format);
// "trc" / "csm" (case-insensitive); throws std::invalid_argument naming the choices.
TrajectoryFormat TrajectoryFormatFromName(const std::string& name);

class StreamingTrajectoryWriter {
 public:
  // `meta`: labels, rate, first frame (positions and num_frames are ignored). Throws FileError when
  // `path` exists and overwriting is not allowed, or the .partial file cannot be created.
  StreamingTrajectoryWriter(std::filesystem::path path, TrajectoryFormat format, MarkerTrajectories meta,
                            bool overwrite = false);
  ~StreamingTrajectoryWriter();  // without Finish(): the .partial file is kept (nothing is lost)
  StreamingTrajectoryWriter(const StreamingTrajectoryWriter&) = delete;
  StreamingTrajectoryWriter& operator=(const StreamingTrajectoryWriter&) = delete;

  // One frame: one position per label (NaN = missing). Throws FileError (e.g. disk full).
  void Append(std::span<const Vec3d> positions);
  // Writes the complete file and removes the .partial one. Throws FileError.
  void Finish();

  size_t frames() const { return frames_; }
  const std::filesystem::path& path() const { return path_; }
  const std::filesystem::path& partial_path() const { return partial_; }
  bool finished() const { return finished_; }

 private:
  [[noreturn]] void Fail(const std::string& what, int err);

  std::filesystem::path path_, partial_;
  TrajectoryFormat format_;
  MarkerTrajectories meta_;
  bool overwrite_;
  std::FILE* body_ = nullptr;
  std::string row_;  // reused: no allocation per frame once warm
  size_t frames_ = 0;
  bool finished_ = false;
};

}  // namespace irmocap
