#pragma once
// Every parameter of the actor's configuration (MocapConfig), in one list: its name in the
// .mocap file ("section.key"), its name in Python, unit, allowed range and meaning, and where it
// lives in a MocapConfig. The .mocap reader and writer, the listing, the range checks, the
// Python bindings (MocapConfig.parameters(), get/set by name), `irmocap config` and the studio's
// MoCap panel all read this list: a new parameter is one entry here (and its member; a
// top-level one also gets its line in python/irmocap/_core.pyi, which test_bindings asks for).
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>

#include "irmocap/skeleton/mocap_config.h"

namespace irmocap {

// Where a parameter's value lives; the alternative says its kind.
using MocapParameterRef = std::variant<double*, int*, bool*, Vec3d*, std::string*>;
enum class MocapParameterKind : uint8_t { kNumber = 0, kInteger = 1, kBool = 2, kVector = 3, kText = 4 };

struct MocapParameter {
  const char* name;       // "tolerance_mm.arm": the .mocap table path and key ("actor": top level)
  const char* attribute;  // Python's MocapConfig attribute: "arm_accuracy_mm", "left.elbow_wrist_mm"
  const char* unit;       // "mm", "deg", "frames", "" (a fraction, a factor, a name)
  double min = 0.0, max = 0.0;  // numbers and integers: the allowed range
  bool min_exclusive = false;   // numbers: must be above min (a length of 0 is no length)
  const char* meaning;
  MocapParameterRef (*field)(MocapConfig&);

  MocapParameterKind kind() const;
  std::string_view section() const;  // the TOML table: "tolerance_mm" ("" for "actor")
  std::string_view key() const;      // the key in it: "arm"
  // The value of `config` as text, as the .mocap writes it ("40", "[0, -100, -30]", "\"head\"").
  std::string ValueText(const MocapConfig& config) const;
  // The first problem of this parameter's value in `config`, as "name = value: what is allowed".
  std::optional<std::string> Check(const MocapConfig& config) const;
};

// The list, in the order the .mocap file and the listing show it.
std::span<const MocapParameter> MocapParameters();
// By file name or Python attribute; nullptr when there is none.
const MocapParameter* FindMocapParameter(std::string_view name_or_attribute);

}  // namespace irmocap
