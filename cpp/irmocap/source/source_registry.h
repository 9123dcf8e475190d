#pragma once
// The source schemes: "replay:<folder>", "v4l2:...", "aravis:...", "synthetic[:...]", "dds:..." --
// a scheme name and a factory that opens a FrameSource from the rest of the spec. A backend
// registers its scheme (RegisterSourceScheme) and Session opens any registered one by its spec,
// so a new backend plugs in without Session knowing it.
//
// Who registers: the backends of this layer (replay, v4l2, aravis when built with it) on the
// registry's first use; backends of higher layers (the engine's synthetic source, the dds layer)
// through the build: each layer that has schemes names its registration function with
// irmocap_add_source_schemes() in its CMakeLists.txt, and the engine calls them all before it
// opens a source (engine/linked_source_schemes.cc, generated). Tests and applications may
// register more at run time.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "irmocap/source/frame_source.h"

namespace irmocap {

// Opens a source from `rest` (the spec after "<scheme>:", or "" for a bare "<scheme>").
// `spec` is the whole spec, for error messages. Throws std::invalid_argument on a bad spec.
using SourceFactory =
    std::function<std::unique_ptr<FrameSource>(const std::string& spec, const std::string& rest, const SourceOptions& options)>;

struct SourceScheme {
  std::string name;   // "replay": the spec's part before the first ':'
  std::string usage;  // how a spec looks, for the unknown-scheme message: "replay:<session folder>"
  SourceFactory open;
  bool bare = false;  // the spec may be the name alone ("synthetic")
};

// Adds `scheme`, or replaces the one of the same name. Thread-safe.
void RegisterSourceScheme(SourceScheme scheme);
// Removes a scheme (tests); false when there was none of that name.
bool UnregisterSourceScheme(const std::string& name);
bool HasSourceScheme(const std::string& name);
// Every registered scheme's name, sorted.
std::vector<std::string> SourceSchemeNames();

// "<scheme>:<rest>" -> that scheme's source; a bare name of a scheme that allows it; anything
// else is a session folder for "replay" ("recordings/walk"). An unknown scheme throws
// std::invalid_argument listing the registered ones.
std::unique_ptr<FrameSource> OpenSourceFromSpec(const std::string& spec, const SourceOptions& options);

}  // namespace irmocap
