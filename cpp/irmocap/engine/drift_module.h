#pragma once
// The "drift" stage (issue 19, item 4): watches every camera's residual against the markers the
// other cameras reconstruct (CameraDriftMonitor) and names a camera that moved during the take:
// a kCameraDrift event on the frame where it is named, and Status() for the camera health
// displays. Runs after "reconstruct"; with 2 cameras it can only say that the pair stopped agreeing.
#include <memory>
#include <mutex>
#include <vector>

#include "irmocap/engine/module.h"
#include "irmocap/reconstruct/camera_drift.h"

namespace irmocap {

class DriftModule : public Module {
 public:
  explicit DriftModule(CameraDriftOptions options = {});
  std::string Name() const override { return "drift"; }
  void Configure(const ModuleSetup& setup) override;
  void Process(FrameContext& frame) override;
  void Reset() override;
  // A copy of the latest status (any thread).
  RigDriftStatus Status() const;

 private:
  CameraDriftOptions options_;
  const Rig* rig_ = nullptr;
  std::unique_ptr<CameraDriftMonitor> monitor_;
  std::vector<std::vector<Vec2d>> points_;  // per camera: ideal pixels by detector index (NaN: not used)
  mutable std::mutex status_mutex_;
  RigDriftStatus status_;
};

}  // namespace irmocap
