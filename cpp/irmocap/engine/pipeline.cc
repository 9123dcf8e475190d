#include "irmocap/engine/pipeline.h"

#include <exception>

#include "irmocap/util/check.h"
#include "irmocap/util/clock.h"

namespace irmocap {

void FrameContext::Reset(size_t num_cameras, size_t num_modules) {
  index = 0;
  timestamps_ns.assign(num_cameras, 0);
  frames.reset();
  markers2d.resize(num_cameras);
  for (auto& list : markers2d) list.clear();
  reconstruction.Clear();
  // Keep the model vectors' storage (no allocation per frame); the stages overwrite them.
  for (ModelMatch& model : models) model.found = model.predicted = false;
  model_definitions = nullptr;  // the stage that recognizes the models sets it again
  free_markers.clear();
  has_skeleton = false;
  actor_names = nullptr;  // skeletons keep their storage; the multi-actor stage overwrites them
  module_ns.assign(num_modules, 0);
  pipeline_ns = 0;
  delivered_host_ns = processed_host_ns = 0;
  events.clear();
}

void Pipeline::Add(std::shared_ptr<Module> module) {
  IRMOCAP_THROW_CHECK(module != nullptr) << "Pipeline::Add: null module";
  names_.push_back(module->Name());
  modules_.push_back(std::move(module));
}

void Pipeline::Insert(std::shared_ptr<Module> module, const std::string& before) {
  IRMOCAP_THROW_CHECK(module != nullptr) << "Pipeline::Insert: null module";
  for (size_t i = 0; i < names_.size(); ++i) {
    if (names_[i] != before) continue;
    names_.insert(names_.begin() + static_cast<std::ptrdiff_t>(i), module->Name());
    modules_.insert(modules_.begin() + static_cast<std::ptrdiff_t>(i), std::move(module));
    return;
  }
  std::string known;
  for (const std::string& name : names_) known += (known.empty() ? "" : ", ") + name;
  IRMOCAP_THROW_CHECK(false) << "no module '" << before << "' to run before (the pipeline runs: " << known << ")";
}

void Pipeline::Configure(const ModuleSetup& setup) {
  for (auto& module : modules_) module->Configure(setup);
}

void Pipeline::Reset() {
  for (auto& module : modules_) module->Reset();
}

void Pipeline::Run(FrameContext& frame) {
  frame.module_ns.resize(modules_.size());
  frame.module_names = &names_;
  const int64_t start_ns = SteadyNowNs();
  int64_t t0 = start_ns;
  for (size_t i = 0; i < modules_.size(); ++i) {
    try {
      modules_[i]->Process(frame);
    } catch (const std::exception& e) {
      frame.events.push_back({EventKind::kModuleError, -1, names_[i] + ": " + e.what()});
    } catch (...) {
      frame.events.push_back({EventKind::kModuleError, -1, names_[i] + ": unknown exception"});
    }
    const int64_t t1 = SteadyNowNs();
    frame.module_ns[i] = t1 - t0;
    t0 = t1;
  }
  frame.pipeline_ns = t0 - start_ns;
}

}  // namespace irmocap
