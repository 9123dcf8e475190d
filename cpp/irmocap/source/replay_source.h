#pragma once
// Replays a recorded session folder (see session_folder.h), deterministically: the same
// folder gives the same pixels and timestamps every run, at full speed or paced.
#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/source/frame_source.h"
#include "irmocap/source/session_folder.h"

namespace irmocap {

class ReplaySource : public FrameSource {
 public:
  explicit ReplaySource(std::filesystem::path folder, SourceOptions options = {});
  ~ReplaySource() override;

  const SessionInfo& Info() const { return info_; }
  // The session's rig, reordered to the session's camera order (valid after Open()).
  const Rig& SessionRig() const { return rig_; }

  std::optional<uint64_t> FrameCount() const override { return info_.frame_count; }
  double NominalFps() const override { return info_.fps; }
  std::optional<Rig> OwnRig() const override { return rig_; }
  std::string Describe() const override { return "replay of " + folder_.string(); }
  bool IsSeekable() const override { return true; }
  // frame_corrupt events: images whose pixels do not match the recorded checksum (delivered missing).
  std::vector<SourceEvent> TakeEvents() override;
  uint64_t CorruptImages() const { return corrupt_images_.load(); }

 protected:
  void OpenImpl() override;
  void CloseImpl() override;
  bool ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) override;
  void SeekImpl(uint64_t frame_index) override;

 private:
  // Decodes camera `c` of frame `index` into `buffer`; throws FileError naming the file.
  void DecodeCamera(size_t c, uint64_t index, FrameBuffer& buffer);
  struct Decoders;
  std::filesystem::path folder_;
  SessionInfo info_;
  Rig rig_;
  std::string DescribeStorage(size_t c) const;  // the camera's video file, or "its PNG file"
  std::unique_ptr<Decoders> decoders_;
  static constexpr size_t kMaxPendingEvents = 1000;  // events nobody takes are not kept forever
  std::mutex events_mutex_;
  std::vector<SourceEvent> events_;
  std::atomic<uint64_t> corrupt_images_{0};
};

}  // namespace irmocap
