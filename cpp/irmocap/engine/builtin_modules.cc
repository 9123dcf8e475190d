#include "irmocap/engine/builtin_modules.h"

#include <cmath>

#include "irmocap/util/check.h"

namespace irmocap {

DetectModule::DetectModule(BlobDetectorOptions options, bool use_filter, ImageFilterOptions filter)
    : options_(options), use_filter_(use_filter), filter_options_(filter) {
  if (!options_.Check()) throw std::invalid_argument("invalid BlobDetectorOptions (see the message above)");
  if (use_filter_ && !filter_options_.Check()) throw std::invalid_argument("invalid ImageFilterOptions (see above)");
}

void DetectModule::Configure(const ModuleSetup& setup) {
  rig_ = setup.rig;
  IRMOCAP_THROW_CHECK(rig_ != nullptr) << "DetectModule needs a rig";
  detectors_.assign(rig_->size(), BlobDetector(options_));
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
    ImageView image = frame.Image(c);
    if (image.empty()) continue;
    if (use_filter_) {
      filters_[c].Apply(image, &filtered_[c]);
      image = filtered_[c].View();
    }
    detectors_[c].Detect(image, &(*rig_)[c].model, &frame.markers2d[c]);
  }
}

ReconstructModule::ReconstructModule(ReconstructorOptions options) : options_(options) {
  if (!options_.Check()) throw std::invalid_argument("invalid ReconstructorOptions (see the message above)");
}

void ReconstructModule::Configure(const ModuleSetup& setup) {
  IRMOCAP_THROW_CHECK(setup.rig != nullptr) << "ReconstructModule needs a rig";
  reconstructor_ = std::make_unique<Reconstructor>(*setup.rig, options_);
  points_.resize(setup.rig->size());
  index_of_.resize(setup.rig->size());
  merged_.resize(setup.rig->size());
}

void ReconstructModule::Process(FrameContext& frame) {
  for (size_t c = 0; c < points_.size(); ++c) {
    points_[c].clear();
    index_of_[c].clear();
    merged_[c].clear();
    if (c >= frame.markers2d.size()) continue;
    const auto& markers = frame.markers2d[c];
    for (size_t i = 0; i < markers.size(); ++i) {
      if (markers[i].merged) {  // a merged blob is no marker's position, but may hide one
        merged_[c].emplace_back(markers[i].undistorted, std::sqrt(markers[i].area_px / 3.14159265358979));
        continue;
      }
      points_[c].push_back(markers[i].undistorted);
      index_of_[c].push_back(static_cast<uint32_t>(i));
    }
  }
  reconstructor_->Reconstruct(points_, &frame.reconstruction, index_of_, merged_);
}

}  // namespace irmocap
