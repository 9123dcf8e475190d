#pragma once
// The built-in stages as modules: detection (filter + blobs + undistortion) and 3D reconstruction.
#include <memory>
#include <vector>

#include "irmocap/detect/blob_detector.h"
#include "irmocap/detect/image_filter.h"
#include "irmocap/engine/module.h"
#include "irmocap/reconstruct/marker_continuation.h"
#include "irmocap/reconstruct/marker_predictor.h"
#include "irmocap/reconstruct/reconstructor.h"
#include "irmocap/skeleton/multi_actor_fitter.h"
#include "irmocap/skeleton/skeleton_fitter.h"
#include "irmocap/track/model_recognizer.h"

#include <mutex>
#include <optional>

namespace irmocap {

class DetectModule : public Module {
 public:
  // `predictor` (optional, shared with the ReconstructModule that updates it): the previous
  // frames' markers projected into each camera guide the splitting of merged blobs.
  DetectModule(BlobDetectorOptions options, bool use_filter = false, ImageFilterOptions filter = {},
               std::shared_ptr<const MarkerPredictor> predictor = nullptr);
  std::string Name() const override { return "detect"; }
  void Configure(const ModuleSetup& setup) override;
  void Process(FrameContext& frame) override;
  // Background learning for the filter (frames of the empty volume), per camera.
  void LearnBackground(size_t camera, const ImageView& image);

 private:
  BlobDetectorOptions options_;
  bool use_filter_;
  ImageFilterOptions filter_options_;
  const Rig* rig_ = nullptr;
  std::vector<BlobDetector> detectors_;
  std::vector<ImageFilter> filters_;
  std::vector<FrameBuffer> filtered_;
  std::shared_ptr<const MarkerPredictor> predictor_;
  std::vector<Vec2d> predicted_px_;
};

class ReconstructModule : public Module {
 public:
  // `predictor` (optional): follows every frame's confirmed markers (for the DetectModule).
  explicit ReconstructModule(ReconstructorOptions options, std::shared_ptr<MarkerPredictor> predictor = nullptr);
  std::string Name() const override { return "reconstruct"; }
  void Configure(const ModuleSetup& setup) override;
  void Process(FrameContext& frame) override;
  void Reset() override;

 private:
  ReconstructorOptions options_;
  std::shared_ptr<MarkerPredictor> predictor_;
  MarkerContinuation continuation_;
  std::vector<TrackPrediction> predictions_;
  std::unique_ptr<Reconstructor> reconstructor_;
  std::vector<std::vector<Vec2d>> points_;
  std::vector<std::vector<uint32_t>> index_of_;
  std::vector<std::vector<Vec3d>> merged_;  // per camera: merged blobs (x, y, radius), ideal pixels
  std::vector<std::vector<double>> uncertainty_;  // per camera: each point's stated uncertainty (split markers)
  std::vector<std::vector<double>> width_;        // per camera: each blob's half width (BlobWidthPx), to tell cut views
  std::vector<std::vector<double>> flux_;         // per camera: each blob's flux, to tell a recentred sliver
  std::vector<std::vector<uint8_t>> recentred_;   // per camera: 1 = a cut disc the detector recentred (truncated, not split)
  std::vector<std::vector<Vec2d>> cut_shift_;     // per camera: of a view of unknown centre, Marker2D::cut_shift_px in ideal pixels
};

// Recognizes the rigid models among the frame's 3D markers (SYSTEM.md §2.5): frame.models,
// frame.free_markers. For sessions with models but no actor.
class TrackModule : public Module {
 public:
  explicit TrackModule(std::vector<RigidModel> models, ModelRecognizerOptions options = {});
  std::string Name() const override { return "track"; }
  void Reset() override { recognizer_.ResetTracking(); }
  void Process(FrameContext& frame) override;
  const std::vector<RigidModel>& models() const { return recognizer_.models(); }
  // Between frames (the pipeline thread): the world's up that the models' tilt limits use.
  void SetUp(const Vec3d& up);

 private:
  ModelRecognizer recognizer_;
  std::vector<Vec3d> points_;
  std::vector<ModelMatch> matches_;
};

// The MoCap module (SYSTEM.md §2.6, §5): the skeleton of one actor: frame.skeleton. It fits the
// models a TrackModule before it found (frame.models, same models in the same order), so a user
// module between the two can change them; without one before it, it recognizes them itself
// (frame.models, frame.free_markers). Its configuration may change while the session runs
// (SetConfig from any thread; applied before the next frame; a new world_up reaches `track`).
class MocapModule : public Module {
 public:
  MocapModule(std::vector<RigidModel> models, MocapConfig config, ModelRecognizerOptions options = {},
              std::shared_ptr<TrackModule> track = nullptr);
  std::string Name() const override { return "mocap"; }
  void Reset() override { fitter_.Reset(); }  // the history and tracking of the previous frames
  void Process(FrameContext& frame) override;
  // Validates now (std::invalid_argument); takes effect at the next frame.
  void SetConfig(MocapConfig config);
  MocapConfig config() const;  // the configuration in use (or pending)
  const std::vector<RigidModel>& models() const { return fitter_.models(); }

 private:
  SkeletonFitter fitter_;
  std::shared_ptr<TrackModule> track_;
  mutable std::mutex config_mutex_;
  std::optional<MocapConfig> pending_;
  MocapConfig current_;
  std::vector<Vec3d> points_;
};

// Several actors (SessionOptions::actors; issue 20): every actor's skeleton every frame with a
// MultiActorFitter (each actor recognizes its own models; a marker one actor took is not offered
// to another). Sets frame.skeletons (by actor, declared order), frame.actor_names,
// frame.skeleton (the first actor's, for the outputs that know one actor), frame.models (every
// actor's models, actor after actor, named "<actor>:<model>" as Vicon names a subject's
// segments, then the props) and frame.free_markers. No allocation per frame after warm-up.
// Props (models that belong to no actor: a stick, a controller) are recognized among the markers
// no actor took, after the actors, and keep their own names.
class MultiActorModule : public Module {
 public:
  explicit MultiActorModule(std::vector<ActorSpec> actors, ModelRecognizerOptions options = {},
                            std::vector<RigidModel> props = {});
  std::string Name() const override { return "mocap"; }
  void Reset() override {
    fitter_.Reset();
    props_.ResetTracking();
  }
  void Process(FrameContext& frame) override;
  const std::vector<std::string>& actor_names() const { return names_; }
  // Every actor's models, prefixed with its name, then the props, in the order of frame.models.
  const std::vector<RigidModel>& models() const { return models_; }
  size_t num_props() const { return props_.models().size(); }
  const MultiActorFitter& fitter() const { return fitter_; }
  // Models that recognition could confuse, in words: an actor's with another actor's
  // (MultiActorFitter::problems), and a prop with an actor's model or with another prop
  // (CheckDistinct). Tracking keeps them apart once found, so these are warnings for the user.
  const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> names_;
  std::vector<RigidModel> models_;
  std::vector<std::string> problems_;
  MultiActorFitter fitter_;
  ModelRecognizer props_;
  std::vector<Vec3d> points_;
  std::vector<Vec3d> unclaimed_points_;    // the points no actor took (the props' candidates)
  std::vector<int32_t> unclaimed_index_;   // their index in points_
  std::vector<uint8_t> claimed_;           // per point: an actor took it
  std::vector<ModelMatch> prop_matches_;
};

}  // namespace irmocap
