#pragma once
// ResultsPublisher: a session's results on DDS with ROS 2 names and types (ros2_types.idl), so a
// ROS 2 node subscribes with no bridge (rmw_cyclonedds; "rt/" is how ROS 2 prefixes topics):
//   rt/irmocap/markers    geometry_msgs/msg/PoseArray   the confirmed 3D markers (orientation: identity)
//   rt/irmocap/skeleton   geometry_msgs/msg/PoseArray   the 20 joints in JOINT_NAMES order (a joint not
//                                                        found this frame: NaN position)
//   rt/tf                 tf2_msgs/msg/TFMessage        each found rigid model: frame `world_frame` ->
//                                                        child frame = the model's name
// Units and frames as REP 103 asks: metres, right-handed, world Z up (irmocap's world, mm / 1000),
// rotations as unit quaternions. Stamps: the frame set's mid-exposure time, the session's clock.
// QoS: reliable, keep last 64, transient-local (a ROS 2 reader of either durability matches).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "irmocap/geometry/rigid3.h"
#include "irmocap/geometry/types.h"

namespace irmocap {

struct ResultsPublisherOptions {
  int domain = 0;
  std::string world_frame = "world";  // header.frame_id of every message
  // At construction: wait up to this long for a reader on every topic (messages written before
  // a reader matched are not delivered to it). 0: do not wait.
  double wait_for_subscriber_s = 0.0;
};

class ResultsPublisher {
 public:
  explicit ResultsPublisher(ResultsPublisherOptions options);
  ~ResultsPublisher();
  ResultsPublisher(const ResultsPublisher&) = delete;
  ResultsPublisher& operator=(const ResultsPublisher&) = delete;

  void PublishMarkers(int64_t stamp_ns, const std::vector<Vec3d>& markers_mm);
  void PublishSkeleton(int64_t stamp_ns, const std::vector<std::optional<Vec3d>>& joints_mm);
  struct ModelPose {
    std::string name;
    Rigid3 world_from_model;  // translation in mm
  };
  void PublishModels(int64_t stamp_ns, const std::vector<ModelPose>& models);
  uint64_t Published() const { return published_; }  // messages written

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  ResultsPublisherOptions options_;
  uint64_t published_ = 0;
};

}  // namespace irmocap
