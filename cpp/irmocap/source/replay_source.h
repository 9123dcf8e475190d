#pragma once
// Replays a recorded session folder (see session_folder.h), deterministically: the same
// folder gives the same pixels and timestamps every run, at full speed or paced.
#include <filesystem>
#include <memory>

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
  std::string Describe() const override { return "replay of " + folder_.string(); }
  bool IsSeekable() const override { return true; }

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
  std::unique_ptr<Decoders> decoders_;
};

}  // namespace irmocap
