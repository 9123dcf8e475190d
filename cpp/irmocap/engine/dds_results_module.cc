#include "irmocap/engine/dds_results_module.h"

#if IRMOCAP_WITH_DDS
#include <utility>

#include "irmocap/engine/frame_context.h"

namespace irmocap {

DdsResultsModule::DdsResultsModule(ResultsPublisherOptions options) : publisher_(std::move(options)) {}

void DdsResultsModule::Process(FrameContext& frame) {
  // The set's mid-exposure time: its first delivered camera's.
  int64_t stamp_ns = 0;
  for (size_t c = 0; c < frame.timestamps_ns.size(); ++c) {
    if (frame.Delivered(c)) {
      stamp_ns = frame.timestamps_ns[c];
      break;
    }
  }
  markers_.clear();
  for (const Marker3D& marker : frame.reconstruction.markers)
    if (marker.status == MarkerStatus::kConfirmed) markers_.push_back(marker.position);
  publisher_.PublishMarkers(stamp_ns, markers_);
  if (frame.model_definitions != nullptr) {
    models_.clear();
    for (size_t m = 0; m < frame.models.size() && m < frame.model_definitions->size(); ++m)
      if (frame.models[m].found) models_.push_back({(*frame.model_definitions)[m].name, frame.models[m].world_from_model});
    publisher_.PublishModels(stamp_ns, models_);
  }
  if (frame.has_skeleton) {
    joints_.clear();
    for (size_t j = 0; j < kNumJoints; ++j) joints_.push_back(frame.skeleton.skeleton.Get(static_cast<Joint>(j)));
    publisher_.PublishSkeleton(stamp_ns, joints_);
  }
}

}  // namespace irmocap
#endif
