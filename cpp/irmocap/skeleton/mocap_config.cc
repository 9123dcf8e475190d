#include "irmocap/skeleton/mocap_config.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "irmocap/skeleton/mocap_parameters.h"
#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"
#include "irmocap/util/internal/toml_helpers.h"

namespace irmocap {
namespace {

const toml::table* Section(const toml::table& root, std::string_view dotted) {
  const toml::table* t = &root;
  std::istringstream in{std::string(dotted)};
  std::string part;
  while (std::getline(in, part, '.')) {
    const toml::node* node = t->get(part);
    if (node == nullptr) return nullptr;
    t = node->as_table();
    if (t == nullptr) return nullptr;
  }
  return t;
}

// The sections of the parameter list, in the order they first appear.
std::vector<std::string> Sections() {
  std::vector<std::string> sections;
  for (const MocapParameter& p : MocapParameters()) {
    const std::string section(p.section());
    if (!section.empty() && std::find(sections.begin(), sections.end(), section) == sections.end()) {
      sections.push_back(section);
    }
  }
  return sections;
}

}  // namespace

std::optional<std::string> MocapConfig::Validate() const {
  for (const MocapParameter& p : MocapParameters()) {
    if (auto problem = p.Check(*this)) return problem;
  }
  if (!(vt10_fraction < vl15_fraction && vl15_fraction < 1.0)) {
    return "spine: need 0 < vt10_fraction < vl15_fraction < 1 (vt10 lies above vl15)";
  }
  static const std::set<std::string> kLimbJoints = {"l_elbow", "r_elbow", "l_wrist", "r_wrist", "l_knee", "r_knee",
                                                    "l_ankle", "r_ankle", "l_metatarsal", "r_metatarsal"};
  std::set<std::string> limb_joints_seen;
  for (const LimbModel& limb : limb_models) {
    if (!kLimbJoints.count(limb.joint)) {
      return "limb_model: joint '" + limb.joint + "' is not a limb joint (l_/r_ elbow, wrist, knee, ankle, metatarsal)";
    }
    if (!limb_joints_seen.insert(limb.joint).second) return "limb_model: two models give joint '" + limb.joint + "'";
    if (limb.model.empty()) return "limb_model '" + limb.joint + "': name its model";
    const Vec3d& o = limb.joint_in_model_mm;
    if (!std::isfinite(o.x) || !std::isfinite(o.y) || !std::isfinite(o.z)) {
      return "limb_model '" + limb.joint + "': joint_in_model_mm must be finite";
    }
    if (const auto& q = limb.parent_in_model_mm; q && !(std::isfinite(q->x) && std::isfinite(q->y) && std::isfinite(q->z)))
      return "limb_model '" + limb.joint + "': parent_in_model_mm must be finite";
  }
  // models.head may be empty: a set without head markers (no skullbase).
  if (!TwoTorsoModels() && body_model.empty()) {
    return "models: name the rigid vest (models.body) or both torso models (models.chest and models.pelvis)";
  }
  if (chest_model.empty() != pelvis_model.empty()) {
    return "models: two torso models need both models.chest and models.pelvis (or neither, for the vest)";
  }
  static const char* const kArmSegments[] = {"shoulder_elbow", "elbow_wrist"};
  static const char* const kLegSegments[] = {"hip_knee", "knee_ankle", "ankle_foot"};
  for (const auto* limbs : {&left, &right}) {
    const char* side = limbs == &left ? "left" : "right";
    const std::array<double, 2> arm = {limbs->shoulder_elbow_mm, limbs->elbow_wrist_mm};
    const std::array<double, 3> leg = {limbs->hip_knee_mm, limbs->knee_ankle_mm, limbs->ankle_foot_mm};
    for (size_t i = 0; i < arm.size(); ++i) {
      if (ArmTolerances()[i] >= arm[i]) {
        return StrCat("the ", kArmSegments[i], " tolerance (", ArmTolerances()[i], " mm, tolerance_mm.arm or .segments) ",
                      "is not smaller than the ", side, " ", kArmSegments[i], " distance (", arm[i],
                      " mm): the inner shell radius would vanish");
      }
    }
    for (size_t i = 0; i < leg.size(); ++i) {
      if (LegTolerances()[i] >= leg[i]) {
        return StrCat("the ", kLegSegments[i], " tolerance (", LegTolerances()[i], " mm, tolerance_mm.leg or .segments) ",
                      "is not smaller than the ", side, " ", kLegSegments[i], " distance (", leg[i],
                      " mm): the inner shell radius would vanish");
      }
    }
  }
  return std::nullopt;
}

std::array<double, 2> MocapConfig::ArmTolerances() const {
  auto pick = [&](double segment) { return segment > 0.0 ? segment : arm_accuracy_mm; };
  return {pick(segment_tolerance.shoulder_elbow_mm), pick(segment_tolerance.elbow_wrist_mm)};
}

std::array<double, 3> MocapConfig::LegTolerances() const {
  auto pick = [&](double segment) { return segment > 0.0 ? segment : leg_accuracy_mm; };
  return {pick(segment_tolerance.hip_knee_mm), pick(segment_tolerance.knee_ankle_mm),
          pick(segment_tolerance.ankle_foot_mm)};
}

static MocapConfig MocapConfigLoadUnchecked(const std::filesystem::path& path);

// Whatever goes wrong reading it (memory, a length, a stream) is a FileError naming the file.
MocapConfig MocapConfig::Load(const std::filesystem::path& path) {
  return ReadingFile(path, [&] { return MocapConfigLoadUnchecked(path); });
}

static MocapConfig MocapConfigLoadUnchecked(const std::filesystem::path& path) {
  const toml::table root = internal::ParseTomlFile(path);
  internal::CheckFormat(root, path, "irmocap.mocap", 1);
  MocapConfig config;
  const internal::TableReader top(root, path.string());
  std::set<std::string> top_keys = {"format", "limb_model"};
  for (const MocapParameter& p : MocapParameters()) {
    const std::string name(p.name);
    top_keys.insert(name.substr(0, name.find('.')));
  }
  top.WarnUnknownKeys(top_keys);
  if (const toml::array* limbs = root["limb_model"].as_array()) {
    for (size_t i = 0; i < limbs->size(); ++i) {
      const toml::table* table = (*limbs)[i].as_table();
      if (table == nullptr) IRMOCAP_THROW(FileError) << path.string() << ": limb_model " << i << " is not a table";
      const internal::TableReader reader(*table, StrCat(path.string(), ": limb_model ", i));
      reader.WarnUnknownKeys({"joint", "model", "joint_in_model_mm", "parent_in_model_mm"});
      LimbModel limb;
      limb.joint = reader.RequireString("joint");
      limb.model = reader.RequireString("model");
      const auto o = reader.RequireNumbers("joint_in_model_mm", 3);
      limb.joint_in_model_mm = Vec3d(o[0], o[1], o[2]);
      if (reader.Has("parent_in_model_mm")) {
        const auto q = reader.RequireNumbers("parent_in_model_mm", 3);
        limb.parent_in_model_mm = Vec3d(q[0], q[1], q[2]);
      }
      config.limb_models.push_back(std::move(limb));
    }
  }
  // Every parameter by its kind; the keys each table may hold, for the unknown-key warnings.
  std::map<std::string, std::set<std::string>> known;
  for (const MocapParameter& p : MocapParameters()) {
    const std::string section(p.section()), key(p.key());
    if (section.empty()) continue;  // top-level keys are checked above
    known[section].insert(key);
    // A nested table is a key of its parent ("segments" in [tolerance_mm]).
    for (size_t dot = section.rfind('.'); dot != std::string::npos; dot = section.rfind('.', dot - 1)) {
      const std::string parent = section.substr(0, dot);
      const std::string rest = section.substr(dot + 1);
      known[parent].insert(rest.substr(0, rest.find('.')));
      if (dot == 0) break;
    }
  }
  for (const MocapParameter& p : MocapParameters()) {
    const std::string section(p.section()), key(p.key());
    const toml::table* table = section.empty() ? &root : Section(root, section);
    if (table == nullptr) continue;
    const internal::TableReader reader(*table, section.empty() ? path.string() : path.string() + ": [" + section + "]");
    if (!reader.Has(key)) continue;
    const MocapParameterRef ref = p.field(config);
    if (auto* d = std::get_if<double*>(&ref)) {
      **d = reader.RequireNumber(key);
    } else if (auto* i = std::get_if<int*>(&ref)) {
      **i = static_cast<int>(reader.RequireIntegerIn(key, static_cast<int64_t>(p.min), static_cast<int64_t>(p.max)));
    } else if (auto* b = std::get_if<bool*>(&ref)) {
      **b = reader.RequireBool(key);
    } else if (auto* v = std::get_if<Vec3d*>(&ref)) {
      const auto xyz = reader.RequireNumbers(key, 3);
      **v = Vec3d(xyz[0], xyz[1], xyz[2]);
    } else {
      **std::get_if<std::string*>(&ref) = reader.RequireString(key);
    }
  }
  for (const auto& [section, keys] : known) {
    if (const toml::table* table = Section(root, section)) {
      internal::TableReader(*table, path.string() + ": [" + section + "]").WarnUnknownKeys(keys);
    }
  }
  if (auto problem = config.Validate()) IRMOCAP_THROW(FileError) << path.string() << ": " << *problem;
  return config;
}

std::string MocapConfig::ToToml() const {
  std::ostringstream out;
  out << "format = \"irmocap.mocap/1\"\n";
  for (const MocapParameter& p : MocapParameters()) {
    if (p.section().empty()) out << p.key() << " = " << p.ValueText(*this) << "\n";
  }
  for (const std::string& section : Sections()) {
    out << "\n[" << section << "]\n";
    for (const MocapParameter& p : MocapParameters()) {
      if (p.section() == section) out << p.key() << " = " << p.ValueText(*this) << "  # " << p.meaning << "\n";
    }
  }
  for (const LimbModel& limb : limb_models) {
    const Vec3d& o = limb.joint_in_model_mm;
    out << "\n[[limb_model]]  # a rigid model on a limb gives this joint\njoint = \"" << limb.joint << "\"\nmodel = \""
        << limb.model << "\"\njoint_in_model_mm = [" << o.x << ", " << o.y << ", " << o.z << "]\n";
    if (const auto& q = limb.parent_in_model_mm)
      out << "parent_in_model_mm = [" << q->x << ", " << q->y << ", " << q->z << "]  # the joint above, in this model\n";
  }
  return out.str();
}

void MocapConfig::Save(const std::filesystem::path& path) const {
  if (auto problem = Validate()) IRMOCAP_THROW_CHECK(false) << "MocapConfig::Save: " << *problem;
  WriteFileAtomically(path, ToToml());
}

std::string MocapConfig::Listing() const {
  struct Row {
    std::string name, value, meaning;
  };
  std::vector<Row> rows;
  for (const MocapParameter& p : MocapParameters()) {
    if (p.section().empty()) continue;  // the actor, named above
    rows.push_back({p.name, p.ValueText(*this) + (p.unit[0] ? std::string(" ") + p.unit : ""), p.meaning});
  }
  for (const LimbModel& limb : limb_models)
    rows.push_back({"limb_model." + limb.joint, "\"" + limb.model + "\"", "rigid model giving this joint"});
  // Each column as wide as its widest entry and two spaces more: a name never runs into its value.
  size_t name_width = 0, value_width = 0;
  for (const Row& row : rows) {
    name_width = std::max(name_width, row.name.size() + 2);
    value_width = std::max(value_width, row.value.size() + 2);
  }
  std::ostringstream out;
  out << "MoCap configuration for actor '" << actor << "'\n";
  for (const Row& row : rows) {
    out << "  " << std::left << std::setw(static_cast<int>(name_width)) << row.name
        << std::setw(static_cast<int>(value_width)) << row.value << row.meaning << "\n";
  }
  return out.str();
}

}  // namespace irmocap
