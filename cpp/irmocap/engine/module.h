#pragma once
// Module: the pluggable per-frame interface. Built-in stages (detect, reconstruct) are modules;
// users add their own (C++ subclass here, Python subclass or callable through the bindings).
#include <string>

#include "irmocap/camera/rig.h"
#include "irmocap/engine/frame_context.h"

namespace irmocap {

// What a module may look at when the session starts.
struct ModuleSetup {
  const Rig* rig = nullptr;
  double nominal_fps = 0.0;
};

class Module {
 public:
  virtual ~Module() = default;
  virtual std::string Name() const = 0;
  // Called once before the first frame (on the pipeline thread's owner, before it starts).
  virtual void Configure(const ModuleSetup& /*setup*/) {}
  // Runs on the pipeline thread for every frame set, in pipeline order. Should not throw:
  // report per-frame problems as events. If it throws anyway, the pipeline records a
  // kModuleError event and carries on with the next module.
  virtual void Process(FrameContext& frame) = 0;
  // The stream jumped (Session::Seek, a replay started again): forget what was learnt from past
  // frames (tracking, history). Called while the pipeline is stopped.
  virtual void Reset() {}
};

}  // namespace irmocap
