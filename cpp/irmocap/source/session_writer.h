#pragma once
// Writes a recorded session folder (session_folder.h) so that nothing half-written is ever
// visible: everything goes into "<folder>.partial" and is renamed into place by Commit().
// A writer destroyed without Commit() removes its partial folder.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/source/frame.h"
#include "irmocap/source/session_folder.h"
#include "irmocap/source/synthetic.h"

namespace irmocap {

enum class ImageStorage {
  kPng,   // <cam>/000000.png ...
  kFfv1,  // <cam>.mkv, FFV1 lossless video
};

struct SessionWriterOptions {
  ImageStorage storage = ImageStorage::kPng;
  bool overwrite = false;  // replace an existing folder (otherwise an existing folder is an error)
  int png_level = 1;       // PNG deflate level (png_writer.h): 0 stored .. 12 smallest
};

class SessionWriter {
 public:
  SessionWriter(std::filesystem::path folder, Rig rig, double fps, SessionWriterOptions options = {});
  ~SessionWriter();
  SessionWriter(const SessionWriter&) = delete;
  SessionWriter& operator=(const SessionWriter&) = delete;

  // One image per rig camera (rig order) and their mid-exposure timestamps.
  void Write(const std::vector<ImageView>& images, const std::vector<int64_t>& timestamps_ns);
  // The session's ground-truth folder ("truth", recorded in session.toml); created on demand.
  std::filesystem::path TruthFolder();
  void Commit();
  uint64_t FramesWritten() const { return info_.frame_count; }

  // For a writer that encodes cameras on several threads (the Recorder) instead of Write():
  // camera `camera`'s image of frame `frame`. Calls for different cameras may run at the same
  // time; the frames of one camera must come in order. png_level < 0: the options' level.
  // Throws FileError (e.g. "No space left on device"). Allocation-free after the first frame.
  // Returns the bytes written (PNG; 0 for video, whose size FFmpeg does not report per frame).
  size_t WriteCameraImage(uint64_t frame, size_t camera, const ImageView& image, int png_level = -1);
  // Ends such a recording: frames [0, frame_count) with their timestamps (frame-major, one per
  // camera), PNG images of frames [frame_count, images_written_up_to) removed, the [recording]
  // notes of `notes` (dropped_frames, dropped_file, stopped) into session.toml, `extra_files`
  // (name, text) beside it. Then Commit(). Throws FileError.
  void CommitRecording(uint64_t frame_count, const std::vector<int64_t>& timestamps_ns, uint64_t images_written_up_to,
                       const SessionInfo& notes, const std::vector<std::pair<std::string, std::string>>& extra_files);
  const std::filesystem::path& partial_folder() const { return partial_; }
  const Rig& rig() const { return rig_; }

 private:
  struct Videos;
  std::filesystem::path folder_, partial_;
  Rig rig_;
  SessionWriterOptions options_;
  SessionInfo info_;
  std::unique_ptr<Videos> videos_;  // FFV1 writers, and the per-camera PNG writers and path prefixes
  // [camera][frame]: the CRC-32 of each image written (frames.csv); each camera's list is only
  // touched by the thread that writes that camera.
  std::vector<std::vector<uint32_t>> crc_by_camera_;
  bool committed_ = false;
};

// Renders `scene` with the simulator and writes a session folder with ground truth:
//   truth/markers3d.csv  frame,marker,name,x_mm,y_mm,z_mm   (nan where absent)
//   truth/blobs.csv      frame,camera,marker,u_px,v_px,radius_px,depth_mm,state,min_gap_px,nearest_marker
// (marker -1 = glint; state names as in BlobState, e.g. "visible", "occluded_by_body").
void WriteSyntheticSession(const std::filesystem::path& folder, const Rig& rig, const SyntheticScene& scene,
                           const SyntheticOptions& options, SessionWriterOptions writer_options = {});
// The same, but the frames from `change_frame` on are rendered with `rendered_after` (the same
// cameras, one or more posed differently: a camera bumped mid-take); rig.toml stays `rig`.
void WriteSyntheticSession(const std::filesystem::path& folder, const Rig& rig, const SyntheticScene& scene,
                           const SyntheticOptions& options, SessionWriterOptions writer_options,
                           const Rig& rendered_after, size_t change_frame);

}  // namespace irmocap
