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

struct ReplayOptions {
  // Decode the whole take into memory at Open(), before anything is delivered, when it is at most
  // this many MB (10^6 bytes) of pixels; a larger take is refused there. Delivering a frame is then
  // handing out its image from memory, as a camera host has its frame in memory when it arrives from
  // the cable: what a camera node does per frame is detection and publishing, not PNG or video
  // decoding. 0: decode each frame when it is delivered (the default; any length of take).
  uint64_t preload_max_mb = 0;
};

// "<folder>[?preload_mb=N]", the part of a "replay:" spec after the scheme. A folder that exists as
// given is taken whole (a '?' in its name is no option).
struct ReplaySpec {
  std::filesystem::path folder;
  ReplayOptions options;
};
ReplaySpec ParseReplaySpec(const std::string& text);

class ReplaySource : public FrameSource {
 public:
  explicit ReplaySource(std::filesystem::path folder, SourceOptions options = {}, ReplayOptions replay = {});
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
  // With preload_max_mb: the take's pixels held in memory (bytes; 0 when streamed).
  uint64_t PreloadedBytes() const { return preloaded_bytes_; }

 protected:
  void OpenImpl() override;
  void CloseImpl() override;
  bool ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) override;
  void SeekImpl(uint64_t frame_index) override;

 private:
  // Decodes camera `c` of frame `index` into `buffer`; throws FileError naming the file.
  void DecodeCamera(size_t c, uint64_t index, FrameBuffer& buffer);
  // Decodes every camera of frame `index` into `buffers` (in parallel), each image's checksum into
  // `crc32` when the session has them; rethrows the lowest camera's error.
  void DecodeFrame(uint64_t index, std::vector<std::shared_ptr<FrameBuffer>>& buffers, std::vector<uint32_t>& crc32);
  void Preload();  // the whole take into preloaded_ (Open(), with preload_max_mb)
  struct Decoders;
  std::filesystem::path folder_;
  ReplayOptions replay_;
  SessionInfo info_;
  Rig rig_;
  std::string DescribeStorage(size_t c) const;  // the camera's video file, or "its PNG file"
  std::unique_ptr<Decoders> decoders_;
  std::vector<uint32_t> crc32_;  // the current frame's, per camera
  // Preloaded: per frame, per camera its image and checksum.
  std::vector<std::vector<std::shared_ptr<FrameBuffer>>> preloaded_;
  std::vector<std::vector<uint32_t>> preloaded_crc32_;
  uint64_t preloaded_bytes_ = 0;
  static constexpr size_t kMaxPendingEvents = 1000;  // events nobody takes are not kept forever
  std::mutex events_mutex_;
  std::vector<SourceEvent> events_;
  std::atomic<uint64_t> corrupt_images_{0};
};

}  // namespace irmocap
