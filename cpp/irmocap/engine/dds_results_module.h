#pragma once
// DdsResultsModule: publishes every frame's results on DDS with ROS 2 names and types
// (dds/results_publisher.h: rt/irmocap/markers, rt/irmocap/skeleton, rt/tf), for ROS 2 nodes and
// any DDS reader. Add it after the built-in stages: session.AddModule(make_shared<DdsResultsModule>(...)).
// Only in builds with Cyclone DDS (IRMOCAP_WITH_DDS).
#include "irmocap/util/build_config.h"
#if IRMOCAP_WITH_DDS
#include <memory>

#include "irmocap/dds/results_publisher.h"
#include "irmocap/engine/module.h"

namespace irmocap {

class DdsResultsModule : public Module {
 public:
  explicit DdsResultsModule(ResultsPublisherOptions options);
  std::string Name() const override { return "dds_results"; }
  void Process(FrameContext& frame) override;
  uint64_t Published() const { return publisher_.Published(); }

 private:
  ResultsPublisher publisher_;
  std::vector<Vec3d> markers_;
  std::vector<std::optional<Vec3d>> joints_;
  std::vector<ResultsPublisher::ModelPose> models_;
};

}  // namespace irmocap
#endif
