#include "irmocap/source/source_registry.h"

#include <algorithm>
#include <map>
#include <mutex>
#include <sstream>

#include "irmocap/source/replay_source.h"
#include "irmocap/source/v4l2_source.h"
#include "irmocap/util/build_config.h"
#include "irmocap/util/check.h"
#if IRMOCAP_WITH_ARAVIS
#include "irmocap/source/aravis_source.h"
#endif

namespace irmocap {
namespace {

// The schemes of this layer's own backends.
void AddSourceLayerSchemes(std::map<std::string, SourceScheme>& schemes) {
  schemes["replay"] = {"replay", "\"replay:<session folder>\"",
                       [](const std::string& spec, const std::string& rest, const SourceOptions& options) {
                         IRMOCAP_THROW_CHECK(!rest.empty()) << "source '" << spec << "' names no folder";
                         const ReplaySpec replay = ParseReplaySpec(rest);
                         IRMOCAP_THROW_CHECK(!replay.folder.empty()) << "source '" << spec << "' names no folder";
                         return std::make_unique<ReplaySource>(replay.folder, options, replay.options);
                       }};
  schemes["v4l2"] = {"v4l2", "\"v4l2:/dev/video0[,/dev/video1]\"",
                     [](const std::string&, const std::string& rest, const SourceOptions& options) {
                       return std::make_unique<V4l2Source>(ParseV4l2Spec(rest), options);
                     }};
#if IRMOCAP_WITH_ARAVIS
  schemes["aravis"] = {"aravis",
                       "\"aravis:<id>,<id>\" (GigE Vision / USB3 Vision cameras; `irmocap cameras` lists them)",
                       [](const std::string&, const std::string& rest, const SourceOptions& options) {
                         SourceOptions live = options;  // live cameras never wait: a slow consumer loses the oldest sets
                         live.queue_policy = QueueFullPolicy::kDropOldest;
                         return std::make_unique<AravisSource>(ParseAravisSpec(rest), live);
                       }};
#else
  schemes["aravis"] = {"aravis", "\"aravis:<id>,<id>\" (not in this build)",
                       [](const std::string& spec, const std::string&, const SourceOptions&) -> std::unique_ptr<FrameSource> {
                         IRMOCAP_THROW_CHECK(false)
                             << "source '" << spec
                             << "': this irmocap was built without Aravis (IRMOCAP_WITH_ARAVIS=OFF or libaravis-dev "
                                "missing); install libaravis-dev and rebuild to use GigE Vision / USB3 Vision cameras";
                         return nullptr;
                       }};
#endif
}

struct Registry {
  std::mutex mutex;
  std::map<std::string, SourceScheme> schemes;
  Registry() { AddSourceLayerSchemes(schemes); }
};

Registry& TheRegistry() {
  static Registry registry;
  return registry;
}

}  // namespace

void RegisterSourceScheme(SourceScheme scheme) {
  IRMOCAP_THROW_CHECK(!scheme.name.empty() && scheme.name.find(':') == std::string::npos && scheme.name.size() > 1)
      << "RegisterSourceScheme: a scheme name is 2 or more characters without ':', got '" << scheme.name << "'";
  IRMOCAP_THROW_CHECK(static_cast<bool>(scheme.open)) << "RegisterSourceScheme: scheme '" << scheme.name
                                                      << "' has no factory";
  Registry& registry = TheRegistry();
  std::lock_guard lock(registry.mutex);
  const std::string name = scheme.name;
  registry.schemes[name] = std::move(scheme);
}

bool UnregisterSourceScheme(const std::string& name) {
  Registry& registry = TheRegistry();
  std::lock_guard lock(registry.mutex);
  return registry.schemes.erase(name) > 0;
}

bool HasSourceScheme(const std::string& name) {
  Registry& registry = TheRegistry();
  std::lock_guard lock(registry.mutex);
  return registry.schemes.count(name) > 0;
}

std::vector<std::string> SourceSchemeNames() {
  Registry& registry = TheRegistry();
  std::lock_guard lock(registry.mutex);
  std::vector<std::string> names;
  for (const auto& [name, scheme] : registry.schemes) names.push_back(name);
  return names;  // std::map: sorted
}

std::unique_ptr<FrameSource> OpenSourceFromSpec(const std::string& spec, const SourceOptions& options) {
  IRMOCAP_THROW_CHECK(!spec.empty()) << "the source spec is empty: give \"replay:<folder>\", \"synthetic\", ...";
  std::string name = "replay", rest = spec;
  const auto colon = spec.find(':');
  if (colon != std::string::npos && colon > 1) {  // "C:" style paths are not a concern on Linux
    name = spec.substr(0, colon);
    rest = spec.substr(colon + 1);
  }
  SourceFactory open;
  {
    Registry& registry = TheRegistry();
    std::lock_guard lock(registry.mutex);
    auto bare = registry.schemes.find(spec);
    if (colon == std::string::npos && bare != registry.schemes.end() && bare->second.bare) {
      name = spec;
      rest.clear();
    }
    const auto found = registry.schemes.find(name);
    if (found == registry.schemes.end()) {
      // replay (the default: a bare folder is one) first, then the others by name.
      std::vector<const SourceScheme*> listed;
      if (auto replay = registry.schemes.find("replay"); replay != registry.schemes.end()) listed.push_back(&replay->second);
      for (const auto& [scheme_name, scheme] : registry.schemes)
        if (scheme_name != "replay") listed.push_back(&scheme);
      std::ostringstream usages;
      for (size_t i = 0; i < listed.size(); ++i)
        usages << (i == 0 ? "" : i + 1 == listed.size() ? " or " : ", ") << listed[i]->usage;
      IRMOCAP_THROW_CHECK(false) << "unknown source '" << spec << "': use " << usages.str();
    }
    open = found->second.open;  // called outside the lock: a factory may take long (cameras)
  }
  std::unique_ptr<FrameSource> source = open(spec, rest, options);
  IRMOCAP_CHECK(source != nullptr) << "source scheme '" << name << "' opened no source";
  return source;
}

}  // namespace irmocap
