#pragma once
// DdsSource: the solver's side of camera nodes (`irmocap node`, camera_node.h). It subscribes to
// the camera frames nodes publish on a DDS domain (Cyclone DDS), groups them into frame sets with
// the FrameSetSynchronizer and delivers sets of blobs (Frame::markers2d, no pixels): the detect
// stage takes the nodes' blobs, reconstruction and the rest run as for local cameras.
//
// Spec (Session source = "dds:..."):
//   dds:domain=<N>?cameras=cam0,cam1[&key=value...]
// keys: cameras (required: the rig's names, in the order of the sets), loss_ms (100: a camera
//   silent that long is lost), sync (timestamp | frame_id), tolerance_ms (2: timestamps of one
//   set), wait_ms (60: how long a set waits for a missing camera), start_ms (10000: how long
//   Start() waits for every camera's first frame before going on without the silent ones),
//   fps (120: the nodes' nominal frame rate), images (0: images a second asked of each camera's
//   node, for the studio and masks; a node sends at most its own cap, 5 by default).
//
// Images: with images=N the source asks the nodes (an ImageRequest per camera, withdrawn when it
// closes) and a set's Frame carries the camera's image (Frame::image, FrameContext.image(c)) when
// its node sent the image of that very frame; the blobs stay what the detect stage takes. Up to
// 8 images a camera wait for their sets (a node ahead of the others); one whose set went out
// first is counted (SourceStats::late_images) and dropped.
//
// Hostile packets: a blob that is not finite or lies beyond any image, blobs past 4096 in a frame
// and an image whose size does not add up are refused and counted (SourceStats::rejected_blobs,
// rejected_images; Session.stats "source_rejected_blobs"); the rest of the frame is used.
//
// Live behaviour: a node that stops is a kCameraLost event (and the camera is not waited for)
// once it has been silent for loss_ms; its next frame is a kCameraRecovered event. A frame that
// comes after its set went out is counted (late_frames) and discarded, never waited for. The
// stream ends when every camera's node said its source ended (or is lost) and nothing is pending.
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "irmocap/source/frame_set_synchronizer.h"
#include "irmocap/source/frame_source.h"

namespace irmocap {

struct DdsSourceOptions {
  int domain = 0;
  std::vector<std::string> cameras;
  int64_t loss_timeout_ns = 100'000'000;
  int64_t start_timeout_ns = 10'000'000'000;
  double fps = 120.0;  // the nodes' nominal rate (what the pipeline's stages are configured with)
  double images_hz = 0.0;  // images a second asked of each camera (0: none)
  SynchronizerOptions sync;
  void Check() const;  // throws std::invalid_argument
};

// "domain=3?cameras=cam0,cam1&loss_ms=100" (the part after "dds:") -> options.
DdsSourceOptions ParseDdsSpec(const std::string& spec);

class DdsSource : public FrameSource {
 public:
  explicit DdsSource(DdsSourceOptions options, SourceOptions source_options);
  ~DdsSource() override;

  double NominalFps() const override { return options_dds_.fps; }
  std::string Describe() const override;
  std::vector<SourceEvent> TakeEvents() override;
  const DdsSourceOptions& options() const { return options_dds_; }

 protected:
  void OpenImpl() override;
  void CloseImpl() override;
  void StartImpl() override;
  bool ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) override;
  bool DiscardNext() override;
  void InterruptImpl() override;
  void AddBackendStats(SourceStats& stats) const override;

 private:
  struct Impl;
  bool NextSet(SyncedSet* out);  // false at the end of the stream or when interrupted
  void TakeSamples(int64_t now_ns);
  void TakeImages();
  void RequestImages();
  void CheckLiveness(int64_t now_ns);
  void AddEvent(SourceEventKind kind, int camera, const std::string& message);

  DdsSourceOptions options_dds_;
  std::unique_ptr<Impl> impl_;
  SyncedSet synced_;

  mutable std::mutex mutex_;  // events_ and stats_ (read by the consumer)
  std::vector<SourceEvent> events_;
  SourceStats stats_;
};

// Registers "dds" with the source registry (source/source_registry.h); the engine calls it.
void RegisterDdsSourceScheme();

}  // namespace irmocap
