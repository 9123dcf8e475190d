#pragma once
// The pipeline's end for live streaming: every frame, the models, the 3D markers and the skeleton
// go into one StreamFrame (reused, no allocation once warm) that each attached server publishes
// from its own thread (net/stream_server.h). Runs after the MoCap module.
#include <memory>
#include <vector>

#include "irmocap/engine/module.h"
#include "irmocap/net/stream_server.h"

namespace irmocap {

// The frame's results as a stream frame (the timestamp is the first camera's mid-exposure time).
void FillStreamFrame(const FrameContext& frame, StreamFrame* out);

// Names of what a session streams: the rigid models' names and whether there is a skeleton.
StreamDescription DescribeStream(const std::vector<RigidModel>& models, bool has_skeleton);
// Several actors: the models of every actor ("<actor>:<model>") and the props, one skeleton per
// name (the actors' names, in their order; empty: none).
StreamDescription DescribeStream(const std::vector<RigidModel>& models, const std::vector<std::string>& skeletons);

class StreamModule : public Module {
 public:
  explicit StreamModule(std::vector<std::shared_ptr<StreamServer>> servers);
  std::string Name() const override { return "stream"; }
  void Process(FrameContext& frame) override;
  const std::vector<std::shared_ptr<StreamServer>>& servers() const { return servers_; }

 private:
  std::vector<std::shared_ptr<StreamServer>> servers_;
  StreamFrame scratch_;
};

}  // namespace irmocap
