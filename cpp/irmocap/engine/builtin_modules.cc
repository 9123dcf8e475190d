#include "irmocap/engine/builtin_modules.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "irmocap/track/model_teaching.h"
#include "irmocap/util/check.h"

namespace irmocap {

DetectModule::DetectModule(BlobDetectorOptions options, bool use_filter, ImageFilterOptions filter,
                           std::shared_ptr<const MarkerPredictor> predictor)
    : options_(options), use_filter_(use_filter), filter_options_(filter), predictor_(std::move(predictor)) {
  predicted_px_.reserve(256);
  options_.Check();
  if (use_filter_) filter_options_.Check();
}

void DetectModule::Configure(const ModuleSetup& setup) {
  rig_ = setup.rig;
  IRMOCAP_THROW_CHECK(rig_ != nullptr) << "DetectModule needs a rig";
  detectors_.assign(rig_->size(), BlobDetector(options_));
  for (size_t c = 0; c < rig_->size(); ++c) detectors_[c].set_mask((*rig_)[c].mask);
  if (use_filter_ && filters_.size() != rig_->size()) filters_.assign(rig_->size(), ImageFilter(filter_options_));
  filtered_.resize(rig_->size());
}

void DetectModule::LearnBackground(size_t camera, const ImageView& image) {
  IRMOCAP_THROW_CHECK(use_filter_) << "LearnBackground: the image filter is off";
  IRMOCAP_THROW_CHECK(camera < filters_.size()) << "LearnBackground: no camera " << camera;
  filters_[camera].LearnBackground(image);
}

void DetectModule::Process(FrameContext& frame) {
  for (size_t c = 0; c < frame.NumCameras() && c < detectors_.size(); ++c) {
    if (frame.frames && c < frame.frames->frames.size() && frame.frames->frames[c].markers2d) {
      // Detected on the camera's host (a camera node): its blobs, undistorted with this rig.
      std::vector<Marker2D>& markers = frame.markers2d[c];
      markers = *frame.frames->frames[c].markers2d;
      for (Marker2D& marker : markers) marker.undistorted = (*rig_)[c].model.UndistortPixel(marker.pixel);
      continue;
    }
    ImageView image = frame.Image(c);
    if (image.empty()) continue;
    if (use_filter_) {
      filters_[c].Apply(image, &filtered_[c]);
      image = filtered_[c].View();
    }
    const std::vector<Vec2d>* predicted = nullptr;
    if (predictor_ != nullptr && predictor_->NumTracks() > 0 && c < frame.timestamps_ns.size()) {
      predictor_->PredictInImage(frame.timestamps_ns[c], (*rig_)[c], &predicted_px_);
      predicted = &predicted_px_;
    }
    detectors_[c].Detect(image, &(*rig_)[c].model, &frame.markers2d[c], predicted);
  }
}

namespace {

// The frame set's mid-exposure time: its first delivered image's (a camera that delivered none
// has no time), or none at all.
std::optional<int64_t> FrameSetTimeNs(const FrameContext& frame) {
  for (size_t c = 0; c < frame.timestamps_ns.size(); ++c)
    if (frame.Delivered(c)) return frame.timestamps_ns[c];
  return std::nullopt;
}

}  // namespace

ReconstructModule::ReconstructModule(ReconstructorOptions options, std::shared_ptr<MarkerPredictor> predictor)
    : options_(options), predictor_(std::move(predictor)) {
  options_.Check();
  predictions_.reserve(256);
}

void ReconstructModule::Reset() {
  if (predictor_ != nullptr) predictor_->Reset();
}

void ReconstructModule::Configure(const ModuleSetup& setup) {
  IRMOCAP_THROW_CHECK(setup.rig != nullptr) << "ReconstructModule needs a rig";
  reconstructor_ = std::make_unique<Reconstructor>(*setup.rig, options_);
  points_.resize(setup.rig->size());
  index_of_.resize(setup.rig->size());
  merged_.resize(setup.rig->size());
  uncertainty_.resize(setup.rig->size());
  width_.resize(setup.rig->size());
  flux_.resize(setup.rig->size());
  recentred_.resize(setup.rig->size());
  cut_shift_.resize(setup.rig->size());
}

void ReconstructModule::Process(FrameContext& frame) {
  for (size_t c = 0; c < points_.size(); ++c) {
    points_[c].clear();
    index_of_[c].clear();
    merged_[c].clear();
    uncertainty_[c].clear();
    width_[c].clear();
    flux_[c].clear();
    recentred_[c].clear();
    cut_shift_[c].clear();
    if (c >= frame.markers2d.size()) continue;
    const auto& markers = frame.markers2d[c];
    for (size_t i = 0; i < markers.size(); ++i) {
      const bool may_be_one = markers[i].MayBeOneCutDisc();
      if (markers[i].merged) {  // a merged blob is no marker's position, but may hide one
        merged_[c].emplace_back(markers[i].undistorted, std::sqrt(markers[i].area_px / 3.14159265358979));
        // One that may be one cut disc is also a view of unknown centre (kCentreUnknown): it makes
        // no two-view point confirmed either way.
        if (!may_be_one) continue;
      }
      points_[c].push_back(markers[i].undistorted);
      index_of_[c].push_back(static_cast<uint32_t>(i));
      uncertainty_[c].push_back(markers[i].uncertainty_px);
      width_[c].push_back(BlobWidthPx(markers[i].area_px, markers[i].roundness));
      flux_[c].push_back(markers[i].flux);
      // (Its narrow axis and the model's shift, in ideal pixels: the other view's epipolar line may place
      // its centre on that axis, Reconstructor::PlaceCentresOnTheirAxes.)
      cut_shift_[c].push_back(may_be_one && (markers[i].cut_shift_px.x != 0.0 || markers[i].cut_shift_px.y != 0.0)
                                  ? reconstructor_->rig()[c].model.UndistortPixel(markers[i].pixel + markers[i].cut_shift_px) -
                                        markers[i].undistorted
                                  : Vec2d(0.0));
      recentred_[c].push_back(may_be_one                                   ? kCentreUnknown
                              : markers[i].truncated && !markers[i].split ? kRecentred
                                                                           : kNotRecentred);
    }
  }
  reconstructor_->Reconstruct(points_, &frame.reconstruction, index_of_, merged_, uncertainty_, width_, flux_, recentred_, cut_shift_);
  const std::optional<int64_t> t_ns = FrameSetTimeNs(frame);
  if (predictor_ != nullptr && t_ns) {
    // Markers one camera lost continue along the other's ray for a few frames (kPredicted).
    predictor_->Predict(*t_ns, &predictions_);
    continuation_.Continue(reconstructor_->rig(), points_, index_of_, predictions_, &frame.reconstruction);
    predictor_->Update(frame.reconstruction, *t_ns);
  }
}

namespace {

void CopyPositions(const Reconstruction& reconstruction, std::vector<Vec3d>* points) {
  points->clear();
  for (const Marker3D& marker : reconstruction.markers) points->push_back(marker.position);
}

// The markers no model claims (found or predicted).
void UnclaimedMarkers(size_t num_points, const std::vector<ModelMatch>& models, std::vector<int32_t>* free_markers) {
  free_markers->clear();
  for (size_t p = 0; p < num_points; ++p) {
    bool claimed = false;
    for (const ModelMatch& model : models) {
      if (!model.found) continue;
      for (int32_t q : model.point_of_marker) claimed |= q == static_cast<int32_t>(p);
    }
    if (!claimed) free_markers->push_back(static_cast<int32_t>(p));
  }
}

}  // namespace

TrackModule::TrackModule(std::vector<RigidModel> models, ModelRecognizerOptions options)
    : recognizer_(std::move(models), options) {
  points_.reserve(256);
}

void TrackModule::SetUp(const Vec3d& up) {
  ModelRecognizerOptions options = recognizer_.options();
  options.up = up;
  recognizer_ = ModelRecognizer(recognizer_.models(), options);
}

void TrackModule::Process(FrameContext& frame) {
  CopyPositions(frame.reconstruction, &points_);
  recognizer_.Recognize(points_, &matches_);
  frame.models = matches_;  // element-wise copy: the frame's vectors keep their storage
  frame.model_definitions = &recognizer_.models();
  UnclaimedMarkers(points_.size(), frame.models, &frame.free_markers);
}

MocapModule::MocapModule(std::vector<RigidModel> models, MocapConfig config, ModelRecognizerOptions options,
                         std::shared_ptr<TrackModule> track)
    : fitter_(std::move(models), config, options), track_(std::move(track)), current_(std::move(config)) {
  points_.reserve(256);
}

void MocapModule::SetConfig(MocapConfig config) {
  if (auto problem = config.Validate()) IRMOCAP_THROW_CHECK(false) << "MocapModule::SetConfig: " << *problem;
  std::lock_guard lock(config_mutex_);
  pending_ = std::move(config);
}

MocapConfig MocapModule::config() const {
  std::lock_guard lock(config_mutex_);
  return pending_ ? *pending_ : current_;
}

void MocapModule::Process(FrameContext& frame) {
  {
    std::unique_lock lock(config_mutex_, std::try_to_lock);  // never wait on the frame path
    if (lock.owns_lock() && pending_) {
      try {
        const bool new_up = pending_->world_up != current_.world_up;
        fitter_.SetConfig(*pending_);
        current_ = std::move(*pending_);
        if (new_up && track_) track_->SetUp(current_.world_up);
      } catch (const std::exception& e) {
        frame.events.push_back({EventKind::kWarning, -1, std::string("mocap: configuration not applied: ") + e.what()});
      }
      pending_.reset();
    }
  }
  CopyPositions(frame.reconstruction, &points_);
  // The models as our TrackModule found them (or a module after it changed them).
  const bool recognized = track_ != nullptr && frame.model_definitions == &track_->models() &&
                          frame.models.size() == fitter_.models().size();
  if (recognized) {
    frame.skeleton = fitter_.FitRecognized(points_, frame.models, frame.index);
  } else {
    frame.skeleton = fitter_.Fit(points_, frame.index);
    frame.models = fitter_.matches();
    frame.model_definitions = &fitter_.models();
    UnclaimedMarkers(points_.size(), frame.models, &frame.free_markers);
  }
  frame.has_skeleton = true;
}

namespace {

std::vector<std::string> ActorNamesOf(const std::vector<ActorSpec>& actors) {
  std::vector<std::string> names;
  for (const ActorSpec& actor : actors) names.push_back(actor.name);
  return names;
}

std::vector<RigidModel> ActorPrefixedModels(const std::vector<ActorSpec>& actors, const std::vector<RigidModel>& props) {
  std::vector<RigidModel> models;
  for (const ActorSpec& actor : actors)
    for (RigidModel model : actor.models) {
      model.name = actor.name + ":" + model.name;
      models.push_back(std::move(model));
    }
  for (const RigidModel& prop : props) {
    for (const RigidModel& other : models)
      IRMOCAP_THROW_CHECK(other.name != prop.name)
          << "MultiActorModule: two models are called '" << prop.name << "'; rename the prop";
    models.push_back(prop);
  }
  return models;
}

}  // namespace

MultiActorModule::MultiActorModule(std::vector<ActorSpec> actors, ModelRecognizerOptions options,
                                   std::vector<RigidModel> props)
    : names_(ActorNamesOf(actors)),
      models_(ActorPrefixedModels(actors, props)),
      fitter_(std::move(actors), options),
      props_(std::move(props), options) {
  problems_ = fitter_.problems();
  // A prop that fits an actor's model or another prop could be taken for it.
  const std::vector<RigidModel>& props_models = props_.models();
  for (size_t p = 0; p < props_models.size(); ++p) {
    std::vector<RigidModel> others;
    for (size_t a = 0; a < fitter_.size(); ++a) {
      const std::vector<RigidModel>& actor_models = fitter_.fitter(a).models();
      others.insert(others.end(), actor_models.begin(), actor_models.end());
    }
    for (size_t q = 0; q < props_models.size(); ++q)
      if (q != p) others.push_back(props_models[q]);
    const std::vector<std::string> alone = CheckDistinct(props_models[p]);  // its own symmetry
    for (const std::string& problem : CheckDistinct(props_models[p], others))
      if (std::find(alone.begin(), alone.end(), problem) == alone.end())
        problems_.push_back("prop '" + props_models[p].name + "': " + problem);
  }
  points_.reserve(256);
  unclaimed_points_.reserve(256);
  unclaimed_index_.reserve(256);
  claimed_.reserve(256);
}

void MultiActorModule::Process(FrameContext& frame) {
  CopyPositions(frame.reconstruction, &points_);
  fitter_.Fit(points_, frame.index);
  frame.skeletons.resize(fitter_.size());  // the same size every frame: allocates once per context
  size_t num_models = 0;
  for (size_t a = 0; a < fitter_.size(); ++a) {
    frame.skeletons[a] = fitter_.fit(a);
    num_models += fitter_.matches(a).size();
  }
  frame.models.resize(num_models + props_.models().size());
  size_t m = 0;
  for (size_t a = 0; a < fitter_.size(); ++a)
    for (const ModelMatch& match : fitter_.matches(a)) frame.models[m++] = match;  // keeps the storage
  if (!props_.models().empty()) {
    // The props among the markers no actor took (its models' and its limbs' points); their
    // point indices back into the frame's.
    claimed_.assign(points_.size(), 0);
    auto claim = [&](int32_t p) {
      if (p >= 0 && static_cast<size_t>(p) < claimed_.size()) claimed_[static_cast<size_t>(p)] = 1;
    };
    for (size_t i = 0; i < num_models; ++i)
      if (frame.models[i].found)
        for (int32_t p : frame.models[i].point_of_marker) claim(p);
    for (const SkeletonFit& fit : frame.skeletons) {
      for (int32_t p : fit.point_of_joint) claim(p);
      for (int32_t p : fit.wrist_band_partner) claim(p);
    }
    unclaimed_index_.clear();
    unclaimed_points_.clear();
    for (size_t p = 0; p < points_.size(); ++p) {
      if (claimed_[p]) continue;
      unclaimed_index_.push_back(static_cast<int32_t>(p));
      unclaimed_points_.push_back(points_[p]);
    }
    props_.Recognize(unclaimed_points_, &prop_matches_);
    frame.models.resize(num_models + prop_matches_.size());
    for (const ModelMatch& match : prop_matches_) {
      ModelMatch& out = frame.models[m++];
      out = match;
      for (int32_t& q : out.point_of_marker)
        if (q >= 0) q = unclaimed_index_[static_cast<size_t>(q)];
    }
  }
  frame.model_definitions = &models_;
  frame.actor_names = &names_;
  frame.skeleton = frame.skeletons.front();
  frame.has_skeleton = true;
  UnclaimedMarkers(points_.size(), frame.models, &frame.free_markers);
}

}  // namespace irmocap
