#include "irmocap/engine/stream_module.h"

#include "irmocap/util/clock.h"

namespace irmocap {

namespace {

void FillStreamSkeleton(const SkeletonFit& fit, StreamSkeleton* out) {
  out->has_skeleton = true;
  for (size_t j = 0; j < kNumJoints; ++j) {
    const auto p = fit.skeleton.Get(static_cast<Joint>(j));
    out->joint_known[j] = p.has_value() && fit.rotations.known[j];
    out->joint_mm[j] = p.value_or(Vec3d(0.0));
    out->joint_rotation[j] = fit.rotations.known[j] ? glm::quat_cast(fit.rotations.world_from_joint[j])
                                                    : Quatd(1.0, 0.0, 0.0, 0.0);
  }
}

}  // namespace

void FillStreamFrame(const FrameContext& frame, StreamFrame* out) {
  out->frame_number = frame.index;
  out->timestamp_ns = frame.timestamps_ns.empty() ? 0 : frame.timestamps_ns.front();
  out->processed_host_ns = frame.processed_host_ns;
  out->rigid_bodies.resize(frame.models.size());
  for (size_t i = 0; i < frame.models.size(); ++i) {
    const ModelMatch& m = frame.models[i];
    StreamRigidBody& body = out->rigid_bodies[i];
    body.id = static_cast<int32_t>(i + 1);
    body.tracked = m.found;
    body.position_mm = m.position_mm;
    body.rotation = glm::quat_cast(m.world_from_model.rotation);
    body.error_mm = m.rms_mm;
  }
  out->markers.resize(frame.reconstruction.markers.size());
  for (size_t i = 0; i < frame.reconstruction.markers.size(); ++i) {
    out->markers[i].id = 0;
    out->markers[i].position_mm = frame.reconstruction.markers[i].position;
  }
  // Several actors: each actor's fit, in the actors' order; one actor: frame.skeleton.
  const size_t num_actors = frame.actor_names != nullptr ? frame.skeletons.size() : 0;
  out->more_skeletons.resize(num_actors > 1 ? num_actors - 1 : 0);
  if (num_actors > 0) {
    for (size_t a = 0; a < num_actors; ++a) FillStreamSkeleton(frame.skeletons[a], &out->skeleton(a));
  } else {
    out->has_skeleton = frame.has_skeleton;
    if (frame.has_skeleton) FillStreamSkeleton(frame.skeleton, out);
  }
}

StreamDescription DescribeStream(const std::vector<RigidModel>& models, bool has_skeleton) {
  return DescribeStream(models, has_skeleton ? std::vector<std::string>{"actor"} : std::vector<std::string>{});
}

StreamDescription DescribeStream(const std::vector<RigidModel>& models, const std::vector<std::string>& skeletons) {
  StreamDescription d;
  for (const RigidModel& m : models) {
    d.rigid_bodies.push_back(m.name);
    // Offsets from the body's position (what ModelMatch::position_mm reports) in model axes.
    Vec3d pivot(0.0);
    if (m.position_marker >= 0) {
      pivot = m.markers_mm[static_cast<size_t>(m.position_marker)];
    } else {
      for (const Vec3d& x : m.markers_mm) pivot += x / static_cast<double>(m.markers_mm.size());
    }
    auto& markers = d.rigid_body_markers.emplace_back();
    for (size_t i = 0; i < m.markers_mm.size(); ++i) {
      markers.push_back(StreamBodyMarker{m.marker_names.empty() ? "M" + std::to_string(i + 1) : m.marker_names[i],
                                         m.markers_mm[i] - pivot});
    }
  }
  d.skeleton_name = skeletons.empty() ? "" : skeletons.front();
  if (skeletons.size() > 1) d.more_skeletons.assign(skeletons.begin() + 1, skeletons.end());
  return d;
}

StreamModule::StreamModule(std::vector<std::shared_ptr<StreamServer>> servers) : servers_(std::move(servers)) {}

void StreamModule::Process(FrameContext& frame) {
  // processed_host_ns is set after the last module; stamp "now" for the latency measurement.
  FillStreamFrame(frame, &scratch_);
  scratch_.processed_host_ns = SteadyNowNs();
  for (const auto& server : servers_) server->Publish(scratch_);
}

}  // namespace irmocap
