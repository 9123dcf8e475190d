#include "irmocap/skeleton/mocap_config.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"
#include "irmocap/util/internal/toml_helpers.h"

namespace irmocap {
namespace {

// One scalar parameter: where it lives in the file, what it means, and its smallest value.
struct NumberParameter {
  const char* section;
  const char* key;
  double MocapConfig::*member;
  double LimbDistances::*limb;  // with section "distances_mm.left/right"
  double MaxStep::*step;        // with section "history.max_step_mm"
  const char* meaning;
  double SegmentTolerances::*segment = nullptr;  // with section "tolerance_mm.segments"
};

std::vector<NumberParameter> NumberParameters() {
  std::vector<NumberParameter> p;
  auto top = [&](const char* section, const char* key, double MocapConfig::*m, const char* meaning) {
    p.push_back({section, key, m, nullptr, nullptr, meaning});
  };
  top("spine", "vt10_fraction", &MocapConfig::vt10_fraction, "vt10 at this fraction of vc7 -> sacroiliac");
  top("spine", "vl15_fraction", &MocapConfig::vl15_fraction, "vl15 at this fraction of vc7 -> sacroiliac");
  top("spine", "curve_mm", &MocapConfig::spine_curve_mm, "vt10/vl15 shift along body Z (spine curve)");
  top("tolerance_mm", "arm", &MocapConfig::arm_accuracy_mm, "arm accuracy: sphere-shell tolerance");
  top("tolerance_mm", "leg", &MocapConfig::leg_accuracy_mm, "leg accuracy: sphere-shell tolerance");
  top("filter", "vest_radius_mm", &MocapConfig::vest_filter_radius_mm, "free-marker filter radius");
  top("history", "factor", &MocapConfig::history_factor, "allowed step = max step x age x factor");
  top("history", "identity_gate_mm", &MocapConfig::identity_gate_mm, "same marker: within this of its prediction");
  top("body", "tilt_max_deg", &MocapConfig::tilt_max_deg, "reject the body model beyond this tilt");
  for (const char* side : {"distances_mm.left", "distances_mm.right"}) {
    auto limb = [&](const char* key, double LimbDistances::*m, const char* meaning) {
      p.push_back({side, key, nullptr, m, nullptr, meaning});
    };
    limb("shoulder_elbow", &LimbDistances::shoulder_elbow_mm, "shoulder to elbow marker");
    limb("elbow_wrist", &LimbDistances::elbow_wrist_mm, "elbow to wrist marker");
    limb("hip_knee", &LimbDistances::hip_knee_mm, "hip to knee marker");
    limb("knee_ankle", &LimbDistances::knee_ankle_mm, "knee to ankle marker");
    limb("ankle_foot", &LimbDistances::ankle_foot_mm, "ankle to foot marker");
    limb("wrist_band", &LimbDistances::wrist_band_mm, "two-marker wrist band: their distance (0: one marker)");
  }
  auto segment = [&](const char* key, double SegmentTolerances::*m) {
    p.push_back({"tolerance_mm.segments", key, nullptr, nullptr, nullptr, "shell tolerance of this segment (0: arm/leg)", m});
  };
  segment("shoulder_elbow", &SegmentTolerances::shoulder_elbow_mm);
  segment("elbow_wrist", &SegmentTolerances::elbow_wrist_mm);
  segment("hip_knee", &SegmentTolerances::hip_knee_mm);
  segment("knee_ankle", &SegmentTolerances::knee_ankle_mm);
  segment("ankle_foot", &SegmentTolerances::ankle_foot_mm);
  segment("wrist_band", &SegmentTolerances::wrist_band_mm);
  auto step = [&](const char* key, double MaxStep::*m) {
    p.push_back({"history.max_step_mm", key, nullptr, nullptr, m, "largest movement per frame"});
  };
  step("head", &MaxStep::head_mm);
  step("body", &MaxStep::body_mm);
  step("elbow", &MaxStep::elbow_mm);
  step("wrist", &MaxStep::wrist_mm);
  step("knee", &MaxStep::knee_mm);
  step("ankle", &MaxStep::ankle_mm);
  step("foot", &MaxStep::foot_mm);
  return p;
}

double& Value(MocapConfig& c, const NumberParameter& p) {
  if (p.member) return c.*(p.member);
  if (p.segment) return c.segment_tolerance.*(p.segment);
  if (p.limb) return std::string(p.section).ends_with("left") ? c.left.*(p.limb) : c.right.*(p.limb);
  return c.max_step.*(p.step);
}
double Value(const MocapConfig& c, const NumberParameter& p) { return Value(const_cast<MocapConfig&>(c), p); }

struct VectorParameter {
  const char* section;
  const char* key;
  Vec3d MocapConfig::*member;
  const char* meaning;
};
const VectorParameter kVectors[] = {
    {"head", "offset_mm", &MocapConfig::head_offset_mm, "skullbase = head centroid + offset (head frame)"},
    {"head", "rotation_deg", &MocapConfig::head_rotation_deg, "head rotation offset, Euler X Y Z"},
    {"spine", "root_offset_mm", &MocapConfig::root_offset_mm, "humanoidroot = body origin + offset (body frame)"},
    {"body", "world_up", &MocapConfig::world_up, "the data's up direction (tilt rule, models' max tilt)"},
};

struct StringParameter {
  const char* section;
  const char* key;
  std::string MocapConfig::*member;
  const char* meaning;
};
const StringParameter kStrings[] = {
    {"models", "head", &MocapConfig::head_model, "head model (models.toml name)"},
    {"models", "body", &MocapConfig::body_model, "rigid vest model"},
    {"models", "chest", &MocapConfig::chest_model, "chest model (with pelvis: two torso models)"},
    {"models", "pelvis", &MocapConfig::pelvis_model, "pelvis model (with chest: two torso models)"},
    {"body", "left_shoulder_marker", &MocapConfig::left_shoulder_marker, "marker name; empty: largest local Y"},
    {"body", "right_shoulder_marker", &MocapConfig::right_shoulder_marker, "marker name; empty: largest local Y"},
    {"body", "left_hip_marker", &MocapConfig::left_hip_marker, "marker name; empty: smallest local Y"},
    {"body", "right_hip_marker", &MocapConfig::right_hip_marker, "marker name; empty: smallest local Y"},
};

std::string Name(const char* section, const char* key) { return std::string(section) + "." + key; }

const toml::table* Section(const toml::table& root, const std::string& dotted) {
  const toml::table* t = &root;
  std::istringstream in(dotted);
  std::string part;
  while (std::getline(in, part, '.')) {
    const toml::node* node = t->get(part);
    if (node == nullptr) return nullptr;
    t = node->as_table();
    if (t == nullptr) return nullptr;
  }
  return t;
}

}  // namespace

std::optional<std::string> MocapConfig::Validate() const {
  for (const NumberParameter& p : NumberParameters()) {
    const double v = Value(*this, p);
    if (!std::isfinite(v)) return Name(p.section, p.key) + ": must be a finite number";
    const std::string section = p.section;
    const bool may_be_negative = std::string(p.key) == "curve_mm";
    const bool may_be_zero =
        section == "filter" || section == "tolerance_mm.segments" || std::string(p.key) == "wrist_band";
    if (!may_be_negative && v <= 0.0 && !may_be_zero) {
      return Name(p.section, p.key) + " = " + std::to_string(v) + ": must be positive";
    }
    if (may_be_zero && v < 0.0) return Name(p.section, p.key) + ": must not be negative";
  }
  for (const VectorParameter& p : kVectors) {
    const Vec3d& v = this->*(p.member);
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) return Name(p.section, p.key) + ": must be finite";
  }
  if (glm::length(world_up) < 1e-6) return "body.world_up: must be a direction, e.g. [0, 0, 1] (Z up) or [0, 1, 0]";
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
  }
  if (predict_frames < 0) return "history.predict_frames: must not be negative (0 disables the prediction)";
  if (predict_frames > MocapConfig::kMaxHistoryDepth) {
    return "history.predict_frames: at most " + std::to_string(MocapConfig::kMaxHistoryDepth);
  }
  if (history_depth > MocapConfig::kMaxHistoryDepth) {
    return "history.depth: " + std::to_string(history_depth) + " past skeletons; at most " +
           std::to_string(MocapConfig::kMaxHistoryDepth) + " (about 7 minutes at 240 frames/s)";
  }
  if (head_model.empty()) return "models.head: must name the head model";
  if (!TwoTorsoModels() && body_model.empty()) {
    return "models: name the rigid vest (models.body) or both torso models (models.chest and models.pelvis)";
  }
  if (chest_model.empty() != pelvis_model.empty()) {
    return "models: two torso models need both models.chest and models.pelvis (or neither, for the vest)";
  }
  if (tilt_max_deg > 180.0) return "body.tilt_max_deg: must be at most 180";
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
  top.WarnUnknownKeys(
      {"format", "actor", "head", "spine", "distances_mm", "tolerance_mm", "filter", "history", "ik", "body", "models",
       "limb_model"});
  if (const toml::array* limbs = root["limb_model"].as_array()) {
    for (size_t i = 0; i < limbs->size(); ++i) {
      const toml::table* table = (*limbs)[i].as_table();
      if (table == nullptr) IRMOCAP_THROW(FileError) << path.string() << ": limb_model " << i << " is not a table";
      const internal::TableReader reader(*table, StrCat(path.string(), ": limb_model ", i));
      reader.WarnUnknownKeys({"joint", "model", "joint_in_model_mm"});
      LimbModel limb;
      limb.joint = reader.RequireString("joint");
      limb.model = reader.RequireString("model");
      const auto o = reader.RequireNumbers("joint_in_model_mm", 3);
      limb.joint_in_model_mm = Vec3d(o[0], o[1], o[2]);
      config.limb_models.push_back(std::move(limb));
    }
  }
  if (top.Has("actor")) config.actor = top.RequireString("actor");
  // Known keys per section, for the unknown-key warnings.
  std::map<std::string, std::set<std::string>> known;
  for (const NumberParameter& p : NumberParameters()) {
    known[p.section].insert(p.key);
    const toml::table* section = Section(root, p.section);
    if (section == nullptr) continue;
    const internal::TableReader reader(*section, path.string() + ": [" + p.section + "]");
    if (reader.Has(p.key)) Value(config, p) = reader.RequireNumber(p.key);
  }
  for (const VectorParameter& p : kVectors) {
    known[p.section].insert(p.key);
    const toml::table* section = Section(root, p.section);
    if (section == nullptr) continue;
    const internal::TableReader reader(*section, path.string() + ": [" + p.section + "]");
    if (!reader.Has(p.key)) continue;
    const auto v = reader.RequireNumbers(p.key, 3);
    config.*(p.member) = Vec3d(v[0], v[1], v[2]);
  }
  for (const StringParameter& p : kStrings) {
    known[p.section].insert(p.key);
    const toml::table* section = Section(root, p.section);
    if (section == nullptr) continue;
    const internal::TableReader reader(*section, path.string() + ": [" + p.section + "]");
    if (reader.Has(p.key)) config.*(p.member) = reader.RequireString(p.key);
  }
  known["history"].insert({"depth", "max_step_mm", "prefer_continuity", "predict_frames"});
  known["ik"].insert("enabled");
  known["distances_mm"] = {"left", "right"};
  known["tolerance_mm"].insert("segments");
  if (const toml::table* history = Section(root, "history")) {
    const internal::TableReader reader(*history, path.string() + ": [history]");
    if (reader.Has("depth")) {
      config.history_depth = static_cast<int>(reader.RequireIntegerIn("depth", -1, MocapConfig::kMaxHistoryDepth));
    }
    if (reader.Has("prefer_continuity")) config.prefer_continuity = reader.RequireBool("prefer_continuity");
    if (reader.Has("predict_frames")) {
      config.predict_frames = static_cast<int>(reader.RequireIntegerIn("predict_frames", 0, MocapConfig::kMaxHistoryDepth));
    }
  }
  if (const toml::table* ik = Section(root, "ik")) {
    const internal::TableReader reader(*ik, path.string() + ": [ik]");
    if (reader.Has("enabled")) config.ik_enabled = reader.RequireBool("enabled");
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
  out << std::setprecision(17) << "format = \"irmocap.mocap/1\"\nactor = \"" << actor << "\"\n";
  const std::vector<NumberParameter> numbers = NumberParameters();
  for (const std::string section : {"head", "spine", "distances_mm.left", "distances_mm.right", "tolerance_mm",
                                    "tolerance_mm.segments", "filter",
                                    "history", "history.max_step_mm", "ik", "body", "models"}) {
    out << "\n[" << section << "]\n";
    for (const VectorParameter& p : kVectors) {
      if (section != p.section) continue;
      const Vec3d& v = this->*(p.member);
      out << p.key << " = [" << v.x << ", " << v.y << ", " << v.z << "]  # " << p.meaning << "\n";
    }
    for (const NumberParameter& p : numbers) {
      if (section == p.section) out << p.key << " = " << Value(*this, p) << "  # " << p.meaning << "\n";
    }
    for (const StringParameter& p : kStrings) {
      if (section == p.section) out << p.key << " = \"" << this->*(p.member) << "\"  # " << p.meaning << "\n";
    }
    if (section == "history") {
      out << "depth = " << history_depth << "  # past skeletons kept; <= 0 disables the check\n";
      out << "prefer_continuity = " << (prefer_continuity ? "true" : "false")
          << "  # keep limb markers from frame to frame\n";
      out << "predict_frames = " << predict_frames << "  # hidden limb markers predicted this long; 0 = off\n";
    }
    if (section == "ik") out << "enabled = " << (ik_enabled ? "true" : "false") << "  # elbow by two-bone IK\n";
  }
  for (const LimbModel& limb : limb_models) {
    const Vec3d& o = limb.joint_in_model_mm;
    out << "\n[[limb_model]]  # a rigid model on a limb gives this joint\njoint = \"" << limb.joint << "\"\nmodel = \""
        << limb.model << "\"\njoint_in_model_mm = [" << o.x << ", " << o.y << ", " << o.z << "]\n";
  }
  return out.str();
}

void MocapConfig::Save(const std::filesystem::path& path) const {
  if (auto problem = Validate()) IRMOCAP_THROW_CHECK(false) << "MocapConfig::Save: " << *problem;
  WriteFileAtomically(path, ToToml());
}

std::string MocapConfig::Listing() const {
  std::ostringstream out;
  out << "MoCap configuration for actor '" << actor << "'\n";
  for (const VectorParameter& p : kVectors) {
    const Vec3d& v = this->*(p.member);
    out << "  " << std::left << std::setw(34) << Name(p.section, p.key) << std::setw(28)
        << StrCat(v.x, " ", v.y, " ", v.z) << p.meaning << "\n";
  }
  for (const NumberParameter& p : NumberParameters()) {
    out << "  " << std::left << std::setw(34) << Name(p.section, p.key) << std::setw(28) << Value(*this, p) << p.meaning
        << "\n";
  }
  out << "  " << std::left << std::setw(34) << "history.depth" << std::setw(28) << history_depth
      << "past skeletons kept (<= 0: off)\n";
  out << "  " << std::left << std::setw(34) << "history.prefer_continuity" << std::setw(28)
      << (prefer_continuity ? "true" : "false") << "keep limb markers from frame to frame\n";
  out << "  " << std::left << std::setw(34) << "history.predict_frames" << std::setw(28) << predict_frames
      << "hidden limb markers predicted this long (0: off)\n";
  for (const StringParameter& p : kStrings) {
    out << "  " << std::left << std::setw(34) << Name(p.section, p.key) << std::setw(28)
        << ("\"" + this->*(p.member) + "\"") << p.meaning << "\n";
  }
  for (const LimbModel& limb : limb_models) {
    out << "  " << std::left << std::setw(34) << ("limb_model." + limb.joint) << std::setw(28) << ("\"" + limb.model + "\"")
        << "rigid model giving this joint\n";
  }
  out << "  " << std::left << std::setw(34) << "ik.enabled" << std::setw(28) << (ik_enabled ? "true" : "false")
      << "elbow by two-bone IK\n";
  return out.str();
}

}  // namespace irmocap
