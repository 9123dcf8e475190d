#pragma once
// The optional engines of this build (Aravis, Cyclone DDS, libdeflate), as `irmocap --version`
// reports them. Which ones a build has is decided at configure time (IRMOCAP_WITH_<NAME>).
#include <string>
#include <vector>

namespace irmocap {

struct BuildFeature {
  std::string name;         // "aravis", "dds", "libdeflate"
  bool enabled = false;     // built with it
  std::string description;  // what it gives, and the engine's version when built with it
};

// Every optional engine, enabled or not, in a fixed order.
std::vector<BuildFeature> BuildFeatures();

}  // namespace irmocap
