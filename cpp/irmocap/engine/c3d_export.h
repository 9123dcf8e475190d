#pragma once
// C3D export of a running session: every frame's labelled model markers, with the residual and
// the camera mask of the 3D marker each one was matched to, and the 20 H-Anim joints, collected in
// memory and written as one C3D file (io/c3d.h) when the session ends. C3D stores the frame count
// in its header and parameters, so the file is written once, atomically, at Finish().
//
// Points, in this order:
//   "<model>:<marker>" for every marker of every model (unnamed markers: "<model>:M1", ...).
//     A marker matched to a 3D point: its position, residual = RMS over the supporting views of
//     the distance between the point and the view's ray (reprojection error x depth / focal
//     length, mm; Vicon's meaning of the C3D residual), camera mask = the cameras of those views
//     (bit c for camera c; C3D has 7 bits, so cameras beyond the 7th are not marked). A marker
//     hidden in this frame is invalid (residual -1, as the C3D spec says).
//   then the joints, labelled with their H-Anim names: computed points, so residual 0 and mask 0
//   (the spec's "not measured" value), invalid where the MoCap module did not find the joint.
//   Several actors (SessionOptions::actors): the models are already "<actor>:<model>", and every
//   actor's 20 joints follow, actor after actor, labelled "<actor>:<joint>".
//
// Memory: the module holds up to Capacity() frames (from the memory budget; known at the first
// frame, when the number of points is); later frames are counted as dropped. It reserves the
// space at the first frame and allocates nothing after. A failed write (disk full, permission)
// keeps the frames; WriteTo() tries another path.
#include <atomic>
#include <filesystem>
#include <mutex>
#include <string>

#include "irmocap/engine/module.h"
#include "irmocap/io/c3d.h"

namespace irmocap {

struct C3dExportStatus {
  size_t frames = 0;          // collected
  size_t frames_dropped = 0;  // beyond Capacity()
  size_t capacity = 0;        // 0 before the first frame
  bool written = false;
  std::string error;          // the failed write's message, with what to do
  std::filesystem::path path;
};

class C3dExportModule : public Module {
 public:
  static constexpr size_t kDefaultBudgetBytes = size_t{256} << 20;  // 256 MiB
  // Throws FileError now when `path` exists and !overwrite (so the user learns before capturing),
  // std::invalid_argument for a rate <= 0 or a budget too small for one frame.
  C3dExportModule(std::filesystem::path path, double rate_hz, bool overwrite = false,
                  size_t memory_budget_bytes = kDefaultBudgetBytes);
  std::string Name() const override { return "c3d_export"; }
  void Process(FrameContext& frame) override;
  // Stops collecting and writes the file. Throws FileError (the status keeps the message and the
  // frames stay in memory). Does nothing once written.
  void Finish();
  // Writes the collected frames to another file (after a failed Finish, or as a copy).
  void WriteTo(const std::filesystem::path& path, bool overwrite = false);
  C3dExportStatus Status() const;
  // Bytes one frame takes with `num_points` points.
  static size_t BytesPerFrame(size_t num_points);

 private:
  void Prepare(const FrameContext& frame);

  bool overwrite_;
  size_t budget_bytes_;
  // The frame thread appends under data_mutex_; a write holds it too, and a frame arriving then
  // is dropped (counted) rather than waiting: the pipeline never waits for the disk.
  std::mutex data_mutex_;
  C3dPoints points_;
  std::atomic<size_t> frames_{0}, dropped_{0}, capacity_{0};
  std::atomic<bool> finishing_{false};
  mutable std::mutex status_mutex_;  // guards the fields below
  std::filesystem::path path_;
  bool written_ = false;
  std::string error_;
};

}  // namespace irmocap
