#pragma once
#include <memory>
#include <string>
#include <vector>

#include "irmocap/engine/module.h"

namespace irmocap {

// Runs modules in an explicit order and times each one.
class Pipeline {
 public:
  void Add(std::shared_ptr<Module> module);
  // Runs `module` just before the module named `before` (std::invalid_argument naming the
  // modules when there is none of that name).
  void Insert(std::shared_ptr<Module> module, const std::string& before);
  void Configure(const ModuleSetup& setup);
  // Runs every module on `frame` (fills module_ns, pipeline_ns; module errors become events).
  void Run(FrameContext& frame);
  // Module::Reset() on every module, in order (the pipeline thread must not be running).
  void Reset();
  const std::vector<std::string>& ModuleNames() const { return names_; }
  size_t size() const { return modules_.size(); }

 private:
  std::vector<std::shared_ptr<Module>> modules_;
  std::vector<std::string> names_;
};

}  // namespace irmocap
