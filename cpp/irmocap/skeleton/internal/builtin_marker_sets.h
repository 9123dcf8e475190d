#pragma once
// The built-in marker sets (markersets/*.toml), compiled into the library by CMake
// (builtin_marker_sets.cc.in), so C++ and Python users have them without a data folder.
#include <span>
#include <string_view>

namespace irmocap::internal {

struct BuiltinMarkerSetFile {
  std::string_view name;  // the file's stem: "plug-in-gait", ...
  std::string_view text;  // its TOML
};
std::span<const BuiltinMarkerSetFile> BuiltinMarkerSetFiles();

}  // namespace irmocap::internal
