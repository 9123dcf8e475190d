#include "irmocap/io/point_kinds.h"

#include <array>

namespace irmocap {
namespace {

constexpr std::array<std::string_view, 11> kKinds = {"marker",  "angle",   "force",          "moment",
                                                     "power",   "scalar",  "reaction",       "segment",
                                                     "centre of mass", "joint centre", "model output"};

struct KindList {
  std::string_view kind;
  C3dKindList list;
};
constexpr std::array<KindList, 6> kC3dLists = {{{"angle", {"ANGLES", "ANGLE"}},
                                                {"force", {"FORCES", "FORCE"}},
                                                {"moment", {"MOMENTS", "MOMENT"}},
                                                {"power", {"POWERS", "POWER"}},
                                                {"scalar", {"SCALARS", "SCALAR"}},
                                                {"reaction", {"REACTIONS", "REACTION"}}}};

// Plug-in-Gait's segments: each has an origin (O) and points on its anterior (A), lateral (L)
// and proximal (P) axes, stored as the points HEDO, HEDA, HEDL, HEDP, ...
constexpr std::array<std::string_view, 19> kSegments = {"HED", "TRX", "PEL", "LCL", "RCL", "LHU", "RHU",
                                                        "LRA", "RRA", "LHN", "RHN", "LFE", "RFE", "LTI",
                                                        "RTI", "LFO", "RFO", "LTO", "RTO"};

bool EndsWith(std::string_view s, std::string_view end) {
  return s.size() > end.size() && s.substr(s.size() - end.size()) == end;
}

}  // namespace

std::span<const std::string_view> PointKinds() { return kKinds; }

std::optional<C3dKindList> C3dListOf(std::string_view kind) {
  for (const KindList& k : kC3dLists)
    if (k.kind == kind) return k.list;
  return std::nullopt;
}

std::optional<std::string_view> KindOfC3dList(std::string_view parameter) {
  for (const KindList& k : kC3dLists)
    if (k.list.parameter == parameter) return k.kind;
  return std::nullopt;
}

std::string_view PlugInGaitPointKind(std::string_view label) {
  const size_t colon = label.rfind(':');
  const std::string_view name = colon == std::string_view::npos ? label : label.substr(colon + 1);
  // Output names are CamelCase ("LKneeAngles"); a marker label is short and upper case ("LKNE").
  if (EndsWith(name, "Angles") || EndsWith(name, "Angle")) return "angle";
  if (EndsWith(name, "Force") || EndsWith(name, "GRF")) return "force";
  if (EndsWith(name, "Moment")) return "moment";
  if (EndsWith(name, "Power")) return "power";
  if (name.starts_with("CentreOfMass") || name.starts_with("CenterOfMass")) return "centre of mass";
  if (name.size() == 4 && std::string_view("OALP").find(name[3]) != std::string_view::npos) {
    for (std::string_view segment : kSegments)
      if (name.substr(0, 3) == segment) return "segment";
  }
  // Virtual joint centres: L/R + hip, knee, ankle, shoulder, elbow, wrist + JC.
  const bool side = name.size() == 4 && (name[0] == 'L' || name[0] == 'R');
  if (side && std::string_view("HKASEW").find(name[1]) != std::string_view::npos && name.substr(2) == "JC") {
    return "joint centre";
  }
  return kMarkerKind;
}

}  // namespace irmocap
