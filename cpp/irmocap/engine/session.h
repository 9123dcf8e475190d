#pragma once
// Session = source + rig + pipeline + sinks (ARCHITECTURE.md).
//
// Threads: the source decodes/captures on its own thread; the pipeline runs on one worker
// thread; frame callbacks run on a third thread fed by a bounded queue that drops the OLDEST
// undelivered frame when a callback falls behind (the pipeline never waits for callbacks;
// drops are counted in SessionStats::callback_dropped). Iteration (Next) is lossless: the
// pipeline waits for the consumer, so iterate or use callbacks, not neither.
#include <atomic>
#include <condition_variable>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/detect/blob_detector.h"
#include "irmocap/detect/image_filter.h"
#include "irmocap/engine/builtin_modules.h"
#include "irmocap/engine/drift_module.h"
#include "irmocap/engine/frame_context.h"
#include "irmocap/engine/module.h"
#include "irmocap/engine/pipeline.h"
#include "irmocap/reconstruct/reconstructor.h"
#include "irmocap/source/frame_source.h"
#include "irmocap/util/bounded_queue.h"
#include "irmocap/util/object_pool.h"
#include "irmocap/util/realtime.h"

namespace irmocap {

// One of several actors in a session (SessionOptions::actors): its own models and .mocap.
struct SessionActor {
  std::string name;
  std::string models;                   // models.toml, or the models given directly (used when empty)
  std::vector<RigidModel> rigid_models;
  std::string mocap;                    // the actor's .mocap, or a configuration given directly
  std::optional<MocapConfig> mocap_config;
};

struct SessionOptions {
  std::string rig;     // rig.toml; empty: the replayed session's (or the synthetic source's) own rig
  // "replay:<session folder>" (a plain folder path works too), "aravis:<id>,<id>[?...]"
  // (aravis_source.h), "v4l2:/dev/video0,/dev/video1[?...]" (v4l2_source.h), or
  // "synthetic[:cameras=2,width=640,height=480,fps=120,frames=1200]" (the simulator's actor
  // walking in front of the thesis rig, rendered on the fly).
  std::string source;
  // A live source without `rig`: use NominalRig (uncalibrated placeholder; for recording the
  // wand wave that calibrates the cameras). Otherwise a live source needs a rig.
  bool allow_nominal_rig = false;
  bool paced = false;  // replay at the recorded rate
  double speed = 1.0;
  SourceOptions source_options;
  BlobDetectorOptions detector;
  bool use_filter = false;
  ImageFilterOptions filter;
  ReconstructorOptions reconstructor;
  // The previous frames' markers, predicted into each camera, tell the detector how many
  // markers a merged blob holds (MarkerPredictor). Off: each frame is detected on its own.
  bool predict = true;
  MarkerPredictorOptions predictor;
  // The "drift" stage after "reconstruct" (2 or more cameras): names a camera that moves during
  // the take (camera_drift.h). Off: nobody watches.
  bool watch_drift = true;
  CameraDriftOptions drift;
  // Rigid models: a models.toml file, or models given directly (used when `models` is empty).
  // Beside `actors` (and without mocap) they are props: models that belong to no actor, tracked
  // among the markers no actor took, in frame.models after the actors' (named as in the file).
  std::string models;
  std::vector<RigidModel> rigid_models;
  // The actor (a .mocap file, or a configuration given directly): with models, the MoCap module
  // fits a skeleton every frame; without, the models alone are tracked.
  std::string mocap;
  std::optional<MocapConfig> mocap_config;
  // Several actors (instead of models + mocap): each actor's skeleton every frame
  // (MultiActorModule, the "mocap" stage): frame.skeletons by actor, frame.skeleton the first's.
  // There is no "track" stage then: each actor recognizes its own models inside "mocap" (a module
  // added before "mocap" sees the 3D markers, not the models). Configuration fixed while running.
  std::vector<SessionActor> actors;
  ModelRecognizerOptions recognizer;
  // The pipeline thread and the source's thread under SCHED_FIFO (util/realtime.h; off by default):
  // it overrides source_options.realtime.
  RealtimeOptions realtime;
  size_t iteration_queue = 4;  // frames waiting for Next()
  size_t callback_queue = 8;   // frames waiting for callbacks (then the oldest is dropped)
  size_t context_pool = 24;    // FrameContexts in circulation before the pool grows (counted)
  void Check() const;          // throws std::invalid_argument
};

struct SessionStats {
  uint64_t frames_processed = 0;
  uint64_t callback_delivered = 0;
  uint64_t callback_dropped = 0;  // frames a slow callback never saw
  uint64_t context_pool_growth = 0;  // contexts allocated because consumers held too many
  SourceStats source;
};

class Session {
 public:
  using FrameCallback = std::function<void(const FrameContext&)>;
  // Same, but the callback may keep the context (and its images) alive beyond the call.
  using SharedFrameCallback = std::function<void(const std::shared_ptr<const FrameContext>&)>;

  // Opens the source named by options.source (throws FileError / std::invalid_argument).
  explicit Session(SessionOptions options);
  // Uses the given source and rig (e.g. a SyntheticSource); rig cameras must match the source.
  Session(std::unique_ptr<FrameSource> source, Rig rig, SessionOptions options = {});
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // Before Start(): modules run after the built-in stages, in the order added; with `before`,
  // just before that stage (e.g. "mocap": between the models' recognition, "track", and the
  // skeleton, so a module may change fc.models that the skeleton then uses).
  void AddModule(std::shared_ptr<Module> module, const std::string& before = "");
  // Before Start(): called for every frame on the callback thread (never the pipeline thread).
  void OnFrame(FrameCallback callback);
  void OnFrameShared(SharedFrameCallback callback);
  // Before Start(): deliver every frame to Next() (lossless).
  void EnableIteration();

  void Start();
  // Stops the pipeline and the source; returns after every thread has finished.
  void Stop();
  // Blocks until the source has ended and every frame has been processed and handed to the
  // callbacks. Rethrows the first error of the source, the pipeline or a callback.
  void Wait();
  // Iteration: the next processed frame, or nullptr at the end. Rethrows errors as Wait() does.
  std::shared_ptr<const FrameContext> Next();
  // Seeks a replay source (pipeline restarts at that frame; every module is Reset()).
  void Seek(uint64_t frame_index);
  // Transport (the UI's play / pause / step): while paused the pipeline takes no frame set
  // (a replay source waits; a live one drops, counted), except `frames` more per Step().
  // Resuming restarts the replay pacing from the next frame. Allowed running or stopped.
  void SetPaused(bool paused);
  bool IsPaused() const;
  void Step(uint64_t frames = 1);
  // Replay pacing while running: the recorded rate x speed, or as fast as possible.
  void SetPacing(bool paced, double speed) { source_->SetPacing(paced, speed); }
  // The source has ended and every frame went through the pipeline (Stop() + Seek() + Start() replays).
  bool Finished() const { return pipeline_done_ && source_->Finished(); }

  const Rig& rig() const { return rig_; }
  const FrameSource& source() const { return *source_; }
  DetectModule& detect_module() { return *detect_; }
  // The MoCap module when the session has models and an actor (else nullptr): live configuration.
  MocapModule* mocap_module() { return mocap_.get(); }
  // The actors' stage when the session has SessionOptions::actors (else nullptr).
  const MultiActorModule* multi_actor_module() const { return actors_.get(); }
  TrackModule* track_module() { return track_.get(); }
  // The drift stage (nullptr: fewer than 2 cameras or watch_drift off): each camera's health.
  const DriftModule* drift_module() const { return drift_.get(); }
  const Pipeline& pipeline() const { return pipeline_; }
  SessionStats Stats() const;
  // The source's events (a live camera lost or back, incomplete sets) since the last call.
  std::vector<SourceEvent> TakeSourceEvents() { return source_->TakeEvents(); }
  bool IsRunning() const { return running_; }

 private:
  void Init();
  void PipelineLoop(std::stop_token stop);
  // False while paused without a step to take (after up to one poll interval).
  bool MayTakeFrame(const std::stop_token& stop);
  void CallbackLoop(std::stop_token stop);
  void RecordError(std::exception_ptr error);
  void RethrowError();

  SessionOptions options_;
  std::unique_ptr<FrameSource> source_;
  Rig rig_;
  Pipeline pipeline_;
  std::shared_ptr<DetectModule> detect_;
  std::shared_ptr<TrackModule> track_;
  std::shared_ptr<MocapModule> mocap_;
  std::shared_ptr<MultiActorModule> actors_;
  std::shared_ptr<DriftModule> drift_;
  std::vector<SharedFrameCallback> callbacks_;
  bool iterate_ = false;
  bool configured_ = false;
  std::atomic<bool> running_{false};
  std::unique_ptr<ObjectPool<FrameContext>> contexts_;
  std::unique_ptr<BoundedQueue<std::shared_ptr<const FrameContext>>> iteration_queue_;
  std::unique_ptr<BoundedQueue<std::shared_ptr<const FrameContext>>> callback_queue_;
  std::jthread pipeline_thread_, callback_thread_;
  std::atomic<bool> pipeline_done_{false};

  mutable std::mutex gate_mutex_;
  std::condition_variable gate_changed_;
  bool paused_ = false;
  uint64_t step_credit_ = 0;  // frames still to let through while paused

  mutable std::mutex mutex_;
  std::exception_ptr error_;
  SessionStats stats_;
};

// The source of `spec`, by its scheme (source/source_registry.h): "replay:<folder>" or "<folder>"
// -> a ReplaySource; "aravis:<id>,<id>[?options]" -> an AravisSource (aravis_source.h); "v4l2:..."
// -> a V4l2Source; "synthetic[:...]" -> a SyntheticSource; "dds:..." -> camera nodes (dds layer);
// any scheme registered with RegisterSourceScheme. Live sources drop the oldest queued set.
// Throws std::invalid_argument for an unknown scheme or a bad option (naming it).
std::unique_ptr<FrameSource> OpenSource(const std::string& spec, const SourceOptions& options);

}  // namespace irmocap
