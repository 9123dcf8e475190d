#include "irmocap/engine/session.h"

#include <chrono>
#include <sstream>

#include "irmocap/engine/builtin_modules.h"
#include "irmocap/engine/source_schemes.h"
#include "irmocap/source/nominal_rig.h"
#include "irmocap/source/source_registry.h"
#include "irmocap/track/model_file.h"
#include "irmocap/util/check.h"
#include "irmocap/util/clock.h"

namespace irmocap {
namespace {

constexpr auto kPollInterval = std::chrono::milliseconds(50);

// `rig` reordered to the source's camera order; every source camera must be in it with the
// same image size (a source of blobs, 0x0, has none to compare).
Rig MatchRigToSource(const Rig& rig, const FrameSource& source, const std::string& rig_name) {
  std::vector<Camera> ordered;
  for (const CameraStream& stream : source.Cameras()) {
    const auto index = rig.IndexOf(stream.name);
    if (!index) {
      std::ostringstream names;
      for (const auto& n : rig.Names()) names << " '" << n << "'";
      IRMOCAP_THROW(FileError) << rig_name << ": has no camera '" << stream.name << "' but " << source.Describe()
                               << " delivers it (rig cameras:" << names.str() << ")";
    }
    const Camera& camera = rig[*index];
    const bool has_images = stream.width > 0 || stream.height > 0;  // 0x0: blobs only (camera nodes)
    if (has_images && (camera.model.width != stream.width || camera.model.height != stream.height)) {
      IRMOCAP_THROW(FileError) << rig_name << ": camera '" << stream.name << "' is " << camera.model.width << "x"
                               << camera.model.height << " but " << source.Describe() << " delivers " << stream.width
                               << "x" << stream.height << " images";
    }
    ordered.push_back(camera);
  }
  return Rig(std::move(ordered));
}

}  // namespace

void SessionOptions::Check() const {
  source_options.Check();
  realtime.Check();
  detector.Check();
  if (use_filter) filter.Check();
  reconstructor.Check();
  if (predict) predictor.Check();
  if (watch_drift) drift.Check();
  IRMOCAP_THROW_CHECK(iteration_queue >= 1 && callback_queue >= 1) << "SessionOptions queues need room for 1 frame";
  IRMOCAP_THROW_CHECK(context_pool >= iteration_queue + callback_queue + 2)
      << "SessionOptions.context_pool must be at least iteration_queue + callback_queue + 2";
  IRMOCAP_THROW_CHECK(speed > 0.0) << "SessionOptions.speed must be positive";
  recognizer.Check();
  const bool has_models = !models.empty() || !rigid_models.empty();
  const bool has_actor = !mocap.empty() || mocap_config.has_value();
  IRMOCAP_THROW_CHECK(has_models || !has_actor)
      << "SessionOptions: an actor (.mocap) needs the rigid models too: set models = \"models.toml\"";
  IRMOCAP_THROW_CHECK(actors.empty() || !has_actor)
      << "SessionOptions: give either actors or models + mocap, not both (each actor has its own .mocap; models "
         "beside actors, without mocap, are props)";
  for (size_t a = 0; a < actors.size(); ++a) {
    const SessionActor& actor = actors[a];
    const std::string what = actor.name.empty() ? "actor " + std::to_string(a) : "actor '" + actor.name + "'";
    IRMOCAP_THROW_CHECK(!actor.name.empty()) << "SessionOptions: " << what << " has no name; name every actor";
    IRMOCAP_THROW_CHECK(!actor.models.empty() || !actor.rigid_models.empty())
        << "SessionOptions: " << what << " has no models: give its models.toml";
    IRMOCAP_THROW_CHECK(!actor.mocap.empty() || actor.mocap_config.has_value())
        << "SessionOptions: " << what << " has no .mocap: give its actor configuration";
  }
}

std::unique_ptr<FrameSource> OpenSource(const std::string& spec, const SourceOptions& options) {
  RegisterLinkedSourceSchemes();
  return OpenSourceFromSpec(spec, options);
}

Session::Session(SessionOptions options) : options_(std::move(options)) {
  options_.source_options.paced = options_.paced;
  options_.source_options.speed = options_.speed;
  options_.source_options.realtime = options_.realtime;
  options_.Check();
  IRMOCAP_THROW_CHECK(!options_.source.empty())
      << "SessionOptions.source is empty: give \"replay:<folder>\", \"v4l2:/dev/video0\" or \"synthetic\"";
  source_ = OpenSource(options_.source, options_.source_options);
  source_->Open();
  if (options_.rig.empty()) {
    if (std::optional<Rig> own = source_->OwnRig()) {
      rig_ = std::move(*own);
    } else {
      IRMOCAP_THROW_CHECK(options_.allow_nominal_rig)
          << "SessionOptions.rig is empty and " << source_->Describe()
          << " has no rig of its own: give rig=\"rig.toml\" (irmocap calibrate writes one), or allow a nominal "
             "uncalibrated rig to record the calibration wave";
      rig_ = NominalRig(source_->Cameras());
    }
  } else {
    rig_ = MatchRigToSource(Rig::Load(options_.rig), *source_, options_.rig);
  }
  Init();
}

Session::Session(std::unique_ptr<FrameSource> source, Rig rig, SessionOptions options)
    : options_(std::move(options)), source_(std::move(source)) {
  IRMOCAP_THROW_CHECK(source_ != nullptr) << "Session: null source";
  options_.Check();
  source_->Open();
  rig_ = MatchRigToSource(rig, *source_, "the given rig");
  Init();
}

void Session::Init() {
  // The previous frames' markers guide the detector (issue 15, item 2): reconstruction updates
  // the predictor, detection of the next frame reads it (the pipeline runs one frame at a time).
  std::shared_ptr<MarkerPredictor> predictor;
  if (options_.predict && rig_.size() >= 2) predictor = std::make_shared<MarkerPredictor>(options_.predictor);
  detect_ = std::make_shared<DetectModule>(options_.detector, options_.use_filter, options_.filter, predictor);
  pipeline_.Add(detect_);
  if (rig_.size() >= 2) pipeline_.Add(std::make_shared<ReconstructModule>(options_.reconstructor, predictor));
  if (rig_.size() >= 2 && options_.watch_drift) {
    drift_ = std::make_shared<DriftModule>(options_.drift);
    pipeline_.Add(drift_);
  }
  if (!options_.actors.empty()) {
    IRMOCAP_THROW_CHECK(rig_.size() >= 2) << "Session: actors need 3D markers, i.e. at least 2 cameras";
    std::vector<ActorSpec> actors;
    for (const SessionActor& actor : options_.actors) {
      ActorSpec spec{actor.name, actor.models.empty() ? actor.rigid_models : LoadModels(actor.models),
                     actor.mocap.empty() ? *actor.mocap_config : MocapConfig::Load(actor.mocap)};
      actors.push_back(std::move(spec));
    }
    // Models beside the actors are props: recognized among the markers no actor took.
    std::vector<RigidModel> props = options_.models.empty() ? options_.rigid_models : LoadModels(options_.models);
    actors_ = std::make_shared<MultiActorModule>(std::move(actors), options_.recognizer, std::move(props));
    pipeline_.Add(actors_);
  }
  std::vector<RigidModel> models;
  if (options_.actors.empty()) models = options_.models.empty() ? options_.rigid_models : LoadModels(options_.models);
  if (!models.empty()) {
    IRMOCAP_THROW_CHECK(rig_.size() >= 2) << "Session: rigid models need 3D markers, i.e. at least 2 cameras";
    std::optional<MocapConfig> actor = options_.mocap_config;
    if (!options_.mocap.empty()) actor = MocapConfig::Load(options_.mocap);
    if (actor) {
      // Recognition, then the skeleton from what it found (a user module may run between them).
      ModelRecognizerOptions recognizer = options_.recognizer;
      recognizer.up = actor->world_up;
      track_ = std::make_shared<TrackModule>(models, recognizer);
      mocap_ = std::make_shared<MocapModule>(std::move(models), *actor, options_.recognizer, track_);
      pipeline_.Add(track_);
      pipeline_.Add(mocap_);
    } else {
      track_ = std::make_shared<TrackModule>(std::move(models), options_.recognizer);
      pipeline_.Add(track_);
    }
  }
  const size_t num_cameras = rig_.size();
  contexts_ = std::make_unique<ObjectPool<FrameContext>>(options_.context_pool, [num_cameras] {
    auto context = std::make_shared<FrameContext>();
    context->Reset(num_cameras, 0);
    return context;
  });
  iteration_queue_ = std::make_unique<BoundedQueue<std::shared_ptr<const FrameContext>>>(options_.iteration_queue,
                                                                                          QueueFullPolicy::kBlock);
  callback_queue_ = std::make_unique<BoundedQueue<std::shared_ptr<const FrameContext>>>(
      options_.callback_queue, QueueFullPolicy::kDropOldest);
  // Configure the built-in stages now so that e.g. background learning works before Start().
  pipeline_.Configure({&rig_, source_->NominalFps()});
}

Session::~Session() {
  try {
    Stop();
  } catch (...) {
  }
}

void Session::AddModule(std::shared_ptr<Module> module, const std::string& before) {
  IRMOCAP_THROW_CHECK(!running_) << "AddModule: stop the session first";
  IRMOCAP_THROW_CHECK(module != nullptr) << "AddModule: null module";
  module->Configure({&rig_, source_->NominalFps()});
  if (before.empty()) {
    pipeline_.Add(std::move(module));
  } else {
    pipeline_.Insert(std::move(module), before);
  }
}

void Session::OnFrame(FrameCallback callback) {
  IRMOCAP_THROW_CHECK(!running_) << "OnFrame: stop the session first";
  IRMOCAP_THROW_CHECK(static_cast<bool>(callback)) << "OnFrame: empty callback";
  callbacks_.push_back([callback = std::move(callback)](const std::shared_ptr<const FrameContext>& fc) { callback(*fc); });
}

void Session::OnFrameShared(SharedFrameCallback callback) {
  IRMOCAP_THROW_CHECK(!running_) << "OnFrame: stop the session first";
  IRMOCAP_THROW_CHECK(static_cast<bool>(callback)) << "OnFrame: empty callback";
  callbacks_.push_back(std::move(callback));
}

void Session::EnableIteration() {
  IRMOCAP_THROW_CHECK(!running_) << "EnableIteration: stop the session first";
  iterate_ = true;
}

void Session::Start() {
  if (running_) return;
  {
    std::lock_guard lock(mutex_);
    error_ = nullptr;
  }
  iteration_queue_->Reopen();
  callback_queue_->Reopen();
  pipeline_done_ = false;
  running_ = true;
  source_->Start();
  pipeline_thread_ = std::jthread([this](std::stop_token stop) { PipelineLoop(stop); });
  if (!callbacks_.empty()) callback_thread_ = std::jthread([this](std::stop_token stop) { CallbackLoop(stop); });
}

void Session::Stop() {
  if (!running_) return;
  pipeline_thread_.request_stop();
  callback_thread_.request_stop();
  iteration_queue_->Close();
  callback_queue_->Close();
  source_->Stop();
  if (pipeline_thread_.joinable()) pipeline_thread_.join();
  if (callback_thread_.joinable()) callback_thread_.join();
  running_ = false;
}

void Session::Wait() {
  IRMOCAP_THROW_CHECK(running_ || pipeline_done_) << "Wait: the session was not started";
  IRMOCAP_THROW_CHECK(!iterate_) << "Wait: this session delivers frames by iteration; iterate with Next() instead";
  if (pipeline_thread_.joinable()) pipeline_thread_.join();
  if (callback_thread_.joinable()) callback_thread_.join();
  source_->Stop();
  running_ = false;
  RethrowError();
}

std::shared_ptr<const FrameContext> Session::Next() {
  IRMOCAP_THROW_CHECK(iterate_) << "Next: call EnableIteration() before Start()";
  IRMOCAP_THROW_CHECK(running_ || pipeline_done_) << "Next: the session was not started";
  while (true) {
    auto item = iteration_queue_->Pop(kPollInterval);
    if (item) return std::move(*item);
    if (iteration_queue_->IsClosedAndEmpty()) {
      if (callback_thread_.joinable()) callback_thread_.join();
      if (pipeline_thread_.joinable()) pipeline_thread_.join();
      running_ = false;
      RethrowError();
      return nullptr;
    }
  }
}

void Session::Seek(uint64_t frame_index) {
  const bool was_running = running_;
  Stop();
  source_->Seek(frame_index);
  pipeline_.Reset();  // the history of the frames before the jump says nothing about the next
  if (was_running) Start();
}

void Session::SetPaused(bool paused) {
  {
    std::lock_guard lock(gate_mutex_);
    if (paused_ == paused) return;
    paused_ = paused;
    step_credit_ = 0;
  }
  if (!paused) source_->RestartPacing();
  gate_changed_.notify_all();
}

bool Session::IsPaused() const {
  std::lock_guard lock(gate_mutex_);
  return paused_;
}

void Session::Step(uint64_t frames) {
  {
    std::lock_guard lock(gate_mutex_);
    step_credit_ += frames;
  }
  gate_changed_.notify_all();
}

bool Session::MayTakeFrame(const std::stop_token& stop) {
  std::unique_lock lock(gate_mutex_);
  return gate_changed_.wait_for(lock, kPollInterval,
                                [&] { return !paused_ || step_credit_ > 0 || stop.stop_requested(); }) &&
         !stop.stop_requested();
}

void Session::RecordError(std::exception_ptr error) {
  std::lock_guard lock(mutex_);
  if (!error_) error_ = error;
}

void Session::RethrowError() {
  std::exception_ptr error;
  {
    std::lock_guard lock(mutex_);
    std::swap(error, error_);
  }
  if (error) std::rethrow_exception(error);
}

void Session::PipelineLoop(std::stop_token stop) {
  NameThisThread("irm-pipeline");
  try {
    const ScopedRealtime realtime(options_.realtime);
    // Idle pooled contexts still reference the frame sets (images) of their last use; those
    // must go back to the source's pool or the source would run dry.
    auto release_idle_frames = [this] { contexts_->ForEachIdle([](FrameContext& fc) { fc.frames.reset(); }); };
    while (!stop.stop_requested()) {
      release_idle_frames();
      if (!MayTakeFrame(stop)) continue;
      std::shared_ptr<const FrameSet> set = source_->WaitForFrameSet(kPollInterval);
      if (!set) {
        if (source_->Finished()) break;
        continue;
      }
      {
        std::lock_guard lock(gate_mutex_);
        if (paused_ && step_credit_ > 0) --step_credit_;  // only this thread takes credit
      }
      std::shared_ptr<FrameContext> context = contexts_->TryAcquire();
      if (!context) {  // consumers hold every pooled context: grow rather than deadlock
        context = std::make_shared<FrameContext>();
        std::lock_guard lock(mutex_);
        ++stats_.context_pool_growth;
      }
      FrameContext& fc = *context;
      fc.Reset(rig_.size(), pipeline_.size());
      fc.index = set->index;
      fc.rig = &rig_;
      fc.delivered_host_ns = set->frames.empty() ? SteadyNowNs() : set->frames[0].host_timestamp_ns;
      for (size_t c = 0; c < set->frames.size() && c < fc.timestamps_ns.size(); ++c) {
        fc.timestamps_ns[c] = set->frames[c].timestamp_ns;
        if (!set->frames[c].valid) {
          fc.events.push_back({EventKind::kCameraDropped, static_cast<int>(c), "no image from " + rig_[c].name});
        }
      }
      fc.frames = std::move(set);
      pipeline_.Run(fc);
      fc.processed_host_ns = SteadyNowNs();
      {
        std::lock_guard lock(mutex_);
        ++stats_.frames_processed;
      }
      std::shared_ptr<const FrameContext> done = std::move(context);
      if (!callbacks_.empty()) callback_queue_->Push(done);
      if (iterate_ && !iteration_queue_->Push(std::move(done))) break;  // closed by Stop()
    }
  } catch (...) {
    RecordError(std::current_exception());
  }
  pipeline_done_ = true;
  iteration_queue_->Close();
  callback_queue_->Close();
}

void Session::CallbackLoop(std::stop_token stop) {
  while (!stop.stop_requested()) {
    auto item = callback_queue_->Pop(kPollInterval);
    if (!item) {
      if (callback_queue_->IsClosedAndEmpty()) break;
      continue;
    }
    for (const auto& callback : callbacks_) {
      try {
        callback(*item);
      } catch (...) {
        RecordError(std::current_exception());
      }
    }
    std::lock_guard lock(mutex_);
    ++stats_.callback_delivered;
  }
}

SessionStats Session::Stats() const {
  SessionStats stats;
  {
    std::lock_guard lock(mutex_);
    stats = stats_;
  }
  stats.callback_dropped = callback_queue_ ? callback_queue_->Dropped() : 0;
  stats.source = source_->Stats();
  return stats;
}

}  // namespace irmocap
