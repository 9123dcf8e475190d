#include "irmocap/io/point_kinds.h"

#include <array>
#include <cmath>
#include <map>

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

void MarkModelOutputsByShape(std::span<const std::string> labels, std::span<const Vec3d> positions_mm,
                             std::vector<std::string>* kinds) {
  const size_t n = labels.size();
  if (kinds->size() != n || n == 0 || positions_mm.size() % n != 0) return;
  const size_t frames = positions_mm.size() / n;
  auto finite = [](const Vec3d& p) { return std::isfinite(p.x + p.y + p.z); };
  // STEM0..STEM3 named, then judged by shape: axis points at one distance from the origin, at
  // right angles, in every frame that has all four. Markers are never that (names alone would
  // take a tool's "Marker0".."Marker3").
  std::map<std::string_view, size_t> index;
  for (size_t i = 0; i < n; ++i) index.emplace(labels[i], i);
  for (size_t i = 0; i < n; ++i) {
    const std::string_view label = labels[i];
    if ((*kinds)[i] != kMarkerKind || label.size() < 2 || label.back() != '0') continue;
    const std::string stem(label.substr(0, label.size() - 1));
    std::array<size_t, 4> quad{i, 0, 0, 0};
    bool named = true;
    for (size_t k = 1; k < 4 && named; ++k) {
      const auto it = index.find(stem + static_cast<char>('0' + k));
      named = it != index.end() && (*kinds)[it->second] == kMarkerKind;
      if (named) quad[k] = it->second;
    }
    if (!named) continue;
    bool frame_like = true;
    size_t judged = 0;
    for (size_t f = 0; f < frames && frame_like; ++f) {
      const Vec3d& o = positions_mm[f * n + quad[0]];
      std::array<Vec3d, 3> axis;
      bool all = finite(o);
      for (size_t k = 0; k < 3 && all; ++k) {
        const Vec3d& q = positions_mm[f * n + quad[k + 1]];
        all = finite(q);
        axis[k] = q - o;
      }
      if (!all) continue;
      ++judged;
      const double length = glm::length(axis[0]);
      constexpr double kRelative = 1e-3;  // float storage rounds to ~1e-7 of a coordinate
      frame_like = length > 1e-6;
      for (size_t a = 0; a < 3 && frame_like; ++a) {
        frame_like = std::abs(glm::length(axis[a]) - length) <= kRelative * length;
        for (size_t b = a + 1; b < 3 && frame_like; ++b)
          frame_like = std::abs(glm::dot(axis[a], axis[b])) <= kRelative * length * length;
      }
    }
    if (frame_like && judged > 0)
      for (size_t k : quad) (*kinds)[k] = "segment";
  }
  for (size_t i = 0; i < n; ++i) {
    if ((*kinds)[i] != kMarkerKind) continue;
    std::array<bool, 3> zero = {true, true, true};
    bool seen = false;
    for (size_t f = 0; f < frames; ++f) {
      const Vec3d& p = positions_mm[f * n + i];
      if (!finite(p)) continue;
      seen = true;
      for (size_t k = 0; k < 3; ++k) zero[k] = zero[k] && p[static_cast<glm::length_t>(k)] == 0.0;
    }
    if (seen && static_cast<int>(zero[0]) + static_cast<int>(zero[1]) + static_cast<int>(zero[2]) >= 2)
      (*kinds)[i] = "scalar";
  }
}

}  // namespace irmocap
