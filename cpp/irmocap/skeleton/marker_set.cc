#include "irmocap/skeleton/marker_set.h"

#include <algorithm>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "irmocap/skeleton/internal/builtin_marker_sets.h"
#include "irmocap/util/check.h"
#include "irmocap/util/internal/toml_helpers.h"
#include "irmocap/util/regular_file.h"

namespace irmocap {
namespace {

constexpr int kFormatVersion = 1;
constexpr const char* kFormat = "irmocap.markerset";

// Messages name the file and the line: "markerset.toml:12: models.chest: ...".
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const toml::node* node, const std::string& what) const {
    if (node != nullptr && node->source().begin.line > 0) {
      throw FileError(StrCat(source_, ":", node->source().begin.line, ": ", what));
    }
    throw FileError(StrCat(source_, ": ", what));
  }

  std::string String(const toml::table& table, const std::string& key, const std::string& path, bool required) const {
    const toml::node* node = table.get(key);
    if (node == nullptr) {
      if (required) Fail(&table, StrCat("missing key '", path, "'"));
      return {};
    }
    const auto v = node->value_exact<std::string>();
    if (!v) Fail(node, StrCat(path, " must be a string"));
    return *v;
  }

  // A label or an array of labels; each must be a known marker (when `known` is given).
  std::vector<std::string> Labels(const toml::table& table, const std::string& key, const std::string& path,
                                  bool required, const std::set<std::string>* known) const {
    const toml::node* node = table.get(key);
    if (node == nullptr) {
      if (required) Fail(&table, StrCat("missing key '", path, "'"));
      return {};
    }
    std::vector<std::string> out;
    auto take = [&](const toml::node& element) {
      const auto v = element.value_exact<std::string>();
      if (!v || v->empty()) Fail(&element, StrCat(path, " must be a marker label or an array of labels"));
      if (known != nullptr && !known->count(*v)) {
        Fail(&element, StrCat(path, ": unknown label '", *v, "' (not in the set's `markers`); add it there or fix the "
                              "spelling"));
      }
      if (std::find(out.begin(), out.end(), *v) != out.end()) Fail(&element, StrCat(path, ": '", *v, "' is named twice"));
      out.push_back(*v);
    };
    if (const toml::array* array = node->as_array()) {
      for (const toml::node& element : *array) take(element);
    } else {
      take(*node);
    }
    if (required && out.empty()) Fail(node, StrCat(path, " is empty"));
    return out;
  }

  void WarnUnknownKeys(const toml::table& table, const std::string& path, const std::set<std::string>& known) const {
    for (const auto& [key, value] : table) {
      if (!known.count(std::string(key.str()))) {
        std::cerr << "irmocap: warning: " << source_ << ":" << value.source().begin.line << ": unknown key '"
                  << (path.empty() ? "" : path + ".") << key.str() << "' ignored\n";
      }
    }
  }

 private:
  std::string source_;
};

std::optional<ModelRole> RoleFromName(std::string_view name) {
  for (ModelRole role : {ModelRole::kHead, ModelRole::kChest, ModelRole::kPelvis, ModelRole::kBody, ModelRole::kSegment})
    if (ModelRoleName(role) == name) return role;
  return std::nullopt;
}

bool Contains(const std::vector<std::string>& list, const std::string& label) {
  return std::find(list.begin(), list.end(), label) != list.end();
}

}  // namespace

std::string_view ModelRoleName(ModelRole role) {
  switch (role) {
    case ModelRole::kHead: return "head";
    case ModelRole::kChest: return "chest";
    case ModelRole::kPelvis: return "pelvis";
    case ModelRole::kBody: return "body";
    case ModelRole::kSegment: return "segment";
  }
  return "?";
}

const MarkerSetModel* MarkerSet::ModelWithRole(ModelRole role) const {
  for (const MarkerSetModel& m : models)
    if (m.role == role) return &m;
  return nullptr;
}

const std::vector<std::string>& MarkerSet::JointMarkers(Joint joint) const {
  for (size_t i = 0; i < kMarkerSetJoints.size(); ++i)
    if (kMarkerSetJoints[i] == joint) return joint_markers[i];
  IRMOCAP_THROW_CHECK(false) << "MarkerSet::JointMarkers: " << JointName(joint) << " is not a limb joint of a marker set";
  return joint_markers[0];
}

const std::string& MarkerSet::JointCluster(Joint joint) const {
  for (size_t i = 0; i < kMarkerSetJoints.size(); ++i)
    if (kMarkerSetJoints[i] == joint) return joint_cluster[i];
  IRMOCAP_THROW_CHECK(false) << "MarkerSet::JointCluster: " << JointName(joint) << " is not a limb joint of a marker set";
  return joint_cluster[0];
}

std::vector<std::string> MarkerSet::RequiredLabels() const {
  std::vector<std::string> out;
  auto add = [&](const std::string& label) {
    if (!Contains(out, label)) out.push_back(label);
  };
  for (const MarkerSetModel& m : models)
    for (const std::string& label : m.markers) add(label);
  for (const auto& joint : joint_markers)
    for (const std::string& label : joint) add(label);
  return out;
}

std::vector<std::string> MarkerSet::OtherMarkers() const {
  const std::vector<std::string> required = RequiredLabels();
  std::vector<std::string> out;
  for (const std::string& label : markers)
    if (!Contains(required, label)) out.push_back(label);
  return out;
}

std::vector<std::string> MarkerSet::MissingLabels(std::span<const std::string> labels) const {
  std::vector<std::string> out;
  for (const std::string& label : RequiredLabels())
    if (std::find(labels.begin(), labels.end(), label) == labels.end()) out.push_back(label);
  return out;
}

MarkerSet MarkerSet::Load(const std::filesystem::path& path) {
  RequireRegularFile(path, internal::kMaxTomlBytes, "marker set");
  std::ifstream in(path, std::ios::binary);
  if (!in) IRMOCAP_THROW(FileError) << path.string() << ": cannot open the marker set";
  std::ostringstream text;
  text << in.rdbuf();
  return Parse(text.str(), path.string());
}

MarkerSet MarkerSet::Parse(std::string_view toml_text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    throw FileError(StrCat(source, ":", e.source().begin.line, ":", e.source().begin.column,
                           ": not valid TOML: ", e.description()));
  }
  const Reader r(source);
  const std::string expected = std::string(kFormat) + "/" + std::to_string(kFormatVersion);
  const std::string format = r.String(root, "format", "format", true);
  if (format != expected) {
    r.Fail(root.get("format"), StrCat("format is \"", format, "\" but this reader understands \"", expected, "\""));
  }
  r.WarnUnknownKeys(root, "", {"format", "name", "family", "description", "markers", "models", "joints"});
  MarkerSet set;
  set.source = source;
  set.name = r.String(root, "name", "name", true);
  set.family = r.String(root, "family", "family", false);
  set.description = r.String(root, "description", "description", false);
  set.markers = r.Labels(root, "markers", "markers", true, nullptr);
  const std::set<std::string> known(set.markers.begin(), set.markers.end());

  // Models.
  const toml::node* models_node = root.get("models");
  const toml::table* models = models_node ? models_node->as_table() : nullptr;
  if (models == nullptr) r.Fail(models_node ? models_node : &root, "missing table [models.<name>] (the rigid models)");
  std::map<std::string, std::string> model_of_marker;
  // toml++ keeps keys sorted; the models are taken in the file's order.
  std::vector<std::pair<std::string, const toml::node*>> in_file_order;
  for (const auto& [key, node] : *models) in_file_order.emplace_back(std::string(key.str()), &node);
  std::stable_sort(in_file_order.begin(), in_file_order.end(), [](const auto& a, const auto& b) {
    return a.second->source().begin.line < b.second->source().begin.line;
  });
  for (const auto& [name, model_node] : in_file_order) {
    const toml::node& node = *model_node;
    const std::string path = "models." + name;
    const toml::table* t = node.as_table();
    if (t == nullptr) r.Fail(&node, StrCat(path, " must be a table"));
    r.WarnUnknownKeys(*t, path, {"role", "markers", "origin", "left", "right", "loose", "hip_centres"});
    MarkerSetModel m;
    m.name = name;
    const std::string role = r.String(*t, "role", path + ".role", true);
    const auto parsed = RoleFromName(role);
    if (!parsed) {
      r.Fail(t->get("role"), StrCat(path, ".role = \"", role, "\": use head, chest, pelvis, body or segment (a limb "
                                    "cluster)"));
    }
    m.role = *parsed;
    if (m.role != ModelRole::kSegment && set.ModelWithRole(m.role)) {
      r.Fail(t->get("role"), StrCat(path, ": a second model with role '", role, "'"));
    }
    m.markers = r.Labels(*t, "markers", path + ".markers", true, &known);
    if (m.markers.size() < 3) {
      r.Fail(t->get("markers"), StrCat(path, " has ", m.markers.size(),
                                       " markers; a rigid model needs at least 3 (its pose needs three points)"));
    }
    for (const std::string& label : m.markers) {
      auto [it, fresh] = model_of_marker.emplace(label, name);
      if (!fresh) r.Fail(t->get("markers"), StrCat(path, ": '", label, "' is already a marker of model '", it->second, "'"));
    }
    auto in_model = [&](const char* field, bool required) {
      std::vector<std::string> labels = r.Labels(*t, field, path + "." + field, required, &known);
      for (const std::string& label : labels) {
        if (!Contains(m.markers, label)) {
          r.Fail(t->get(field), StrCat(path, ".", field, ": '", label, "' is not one of the model's markers"));
        }
      }
      return labels;
    };
    const bool segment = m.role == ModelRole::kSegment;
    if (segment) {
      // A limb cluster's frame is its markers' own (any frame carries the joint's point); it has
      // no left or right, and every marker is rigid on the segment.
      for (const char* field : {"origin", "left", "right", "loose"}) {
        if (t->get(field) != nullptr) {
          r.Fail(t->get(field), StrCat(path, ".", field, ": a limb cluster (role = \"segment\") takes its frame from "
                                       "its markers, all rigid: leave out origin, left, right and loose"));
        }
      }
    }
    m.origin = in_model("origin", !segment);
    m.left = in_model("left", !segment);
    m.right = in_model("right", !segment);
    m.loose = in_model("loose", false);
    // Recognition finds a model's pose from its rigid markers (RigidModel::Validate): say so here,
    // with the line, rather than when the static is taught.
    if (m.markers.size() - m.loose.size() < 3) {
      r.Fail(t->get("loose"), StrCat(path, ": ", m.loose.size(), " of its ", m.markers.size(), " markers are loose, ",
                                     m.markers.size() - m.loose.size(), " rigid; recognition needs at least 3 rigid "
                                     "markers (loose ones do not count): add markers that move with the ", role,
                                     " or make fewer of them loose"));
    }
    m.hip_centres = r.String(*t, "hip_centres", path + ".hip_centres", false);
    if (!m.hip_centres.empty() && m.hip_centres != "harrington") {
      r.Fail(t->get("hip_centres"), StrCat(path, ".hip_centres = \"", m.hip_centres,
                                           "\": use \"harrington\" (or leave it out: the hip markers are the joints)"));
    }
    if (!m.hip_centres.empty() && m.role != ModelRole::kPelvis) {
      r.Fail(t->get("hip_centres"), StrCat(path, ".hip_centres: only the pelvis model (role = \"pelvis\") has them"));
    }
    set.models.push_back(std::move(m));
  }
  // A head model is optional: many labs' sets have no head markers (OpenSim's Rajagopal 2016 set);
  // the skeleton then has no skullbase.
  const bool body = set.ModelWithRole(ModelRole::kBody) != nullptr;
  const bool chest = set.ModelWithRole(ModelRole::kChest) != nullptr;
  const bool pelvis = set.ModelWithRole(ModelRole::kPelvis) != nullptr;
  if (body == (chest || pelvis) || chest != pelvis) {
    r.Fail(models, "the torso is either one model with role = \"body\" or two, role = \"chest\" and role = \"pelvis\"");
  }

  // Joints.
  const toml::node* joints_node = root.get("joints");
  const toml::table* joints = joints_node ? joints_node->as_table() : nullptr;
  if (joints == nullptr) r.Fail(joints_node ? joints_node : &root, "missing table [joints]");
  std::map<std::string, std::string> joint_of_marker;
  for (const auto& [key, node] : *joints) {
    const std::string name(key.str());
    const auto joint = JointFromName(name);
    const auto it = joint ? std::find(kMarkerSetJoints.begin(), kMarkerSetJoints.end(), *joint) : kMarkerSetJoints.end();
    if (it == kMarkerSetJoints.end()) {
      r.Fail(&node, StrCat("joints.", name, ": not a limb joint; use l_/r_ shoulder, hip, elbow, wrist, knee, ankle, "
                           "metatarsal"));
    }
    const size_t index = static_cast<size_t>(it - kMarkerSetJoints.begin());
    std::vector<std::string> labels;
    if (const toml::table* point = node.as_table()) {
      // A point of a limb cluster: { cluster = "r_shank", at = ["R.Ankle.Lat", "R.Ankle.Med"] }.
      const std::string path = "joints." + name;
      r.WarnUnknownKeys(*point, path, {"cluster", "at"});
      const std::string cluster = r.String(*point, "cluster", path + ".cluster", true);
      const auto model = std::find_if(set.models.begin(), set.models.end(),
                                      [&](const MarkerSetModel& m) { return m.name == cluster; });
      if (model == set.models.end() || model->role != ModelRole::kSegment) {
        std::string clusters;
        for (const MarkerSetModel& m : set.models)
          if (m.role == ModelRole::kSegment) clusters += (clusters.empty() ? "'" : ", '") + m.name + "'";
        r.Fail(point->get("cluster"),
               StrCat(path, ".cluster = \"", cluster, "\": ",
                      model == set.models.end() ? "no model of that name"
                                                : StrCat("model '", cluster, "' has role = \"", ModelRoleName(model->role),
                                                         "\", not a limb cluster"),
                      "; the set's limb clusters (role = \"segment\") are ",
                      clusters.empty() ? std::string("none: add [models.") + cluster + "] with role = \"segment\"" : clusters));
      }
      if (*joint == Joint::kLShoulder || *joint == Joint::kRShoulder || *joint == Joint::kLHip || *joint == Joint::kRHip) {
        r.Fail(&node, StrCat(path, ": shoulders and hips are markers of the torso models, not points of a limb cluster"));
      }
      labels = r.Labels(*point, "at", path + ".at", true, &known);
      set.joint_cluster[index] = cluster;
    } else {
      labels = r.Labels(*joints, name, "joints." + name, true, &known);
    }
    if (labels.size() > 2) r.Fail(&node, StrCat("joints.", name, ": one marker, or the two whose centre is the joint"));
    for (const std::string& label : labels) {
      auto [other, fresh] = joint_of_marker.emplace(label, name);
      if (!fresh) r.Fail(&node, StrCat("joints.", name, ": '", label, "' is already the marker of ", other->second));
    }
    const bool shoulder = *joint == Joint::kLShoulder || *joint == Joint::kRShoulder;
    const bool hip = *joint == Joint::kLHip || *joint == Joint::kRHip;
    if (shoulder || hip) {
      const MarkerSetModel* torso = set.ModelWithRole(body ? ModelRole::kBody : (shoulder ? ModelRole::kChest : ModelRole::kPelvis));
      if (labels.size() != 1 || !Contains(torso->markers, labels[0])) {
        r.Fail(&node, StrCat("joints.", name, " must be one marker of model '", torso->name, "'"));
      }
    } else {
      for (const std::string& label : labels) {
        if (model_of_marker.count(label)) {
          r.Fail(&node, StrCat("joints.", name, ": '", label, "' is a marker of model '", model_of_marker[label],
                               "'; a limb joint's marker moves with the limb"));
        }
      }
    }
    set.joint_markers[index] = std::move(labels);
  }
  for (size_t i = 0; i < kMarkerSetJoints.size(); ++i) {
    if (set.joint_markers[i].empty()) {
      r.Fail(joints, StrCat("joints: ", JointName(kMarkerSetJoints[i]), " is missing (every limb joint needs its marker)"));
    }
  }
  for (const auto& [name, model_node] : in_file_order) {
    const auto model = std::find_if(set.models.begin(), set.models.end(), [&](const MarkerSetModel& m) { return m.name == name; });
    if (model->role != ModelRole::kSegment) continue;
    if (std::find(set.joint_cluster.begin(), set.joint_cluster.end(), name) == set.joint_cluster.end()) {
      r.Fail(model_node, StrCat("models.", name, " is a limb cluster (role = \"segment\") but no joint is a point of it: "
                                "give one, e.g. r_knee = { cluster = \"", name, "\", at = [\"KNEE_LAT\", \"KNEE_MED\"] }, "
                                "or remove the model"));
    }
  }
  return set;
}

std::vector<std::string> BuiltinMarkerSetNames() {
  std::vector<std::string> names;
  for (const internal::BuiltinMarkerSetFile& file : internal::BuiltinMarkerSetFiles()) names.emplace_back(file.name);
  return names;
}

std::string_view BuiltinMarkerSetText(std::string_view name) {
  for (const internal::BuiltinMarkerSetFile& file : internal::BuiltinMarkerSetFiles())
    if (file.name == name) return file.text;
  std::string known;
  for (const std::string& n : BuiltinMarkerSetNames()) known += (known.empty() ? "" : ", ") + n;
  IRMOCAP_THROW_CHECK(false) << "no built-in marker set '" << name << "' (built-in: " << known
                             << "); give a markerset.toml file instead";
  return {};
}

MarkerSet BuiltinMarkerSet(std::string_view name) {
  return MarkerSet::Parse(BuiltinMarkerSetText(name), "built-in " + std::string(name));
}

MarkerSet ChooseMarkerSet(const std::string& name_or_path, std::span<const std::string> labels) {
  std::vector<MarkerSet> candidates;
  for (const std::string& name : BuiltinMarkerSetNames()) {
    MarkerSet set = BuiltinMarkerSet(name);
    if (set.name == name_or_path || (!set.family.empty() && set.family == name_or_path)) candidates.push_back(std::move(set));
  }
  const bool builtin = !candidates.empty();
  if (!builtin) {
    const std::filesystem::path path(name_or_path);
    if (!std::filesystem::exists(path)) {
      std::string known;
      for (const std::string& n : BuiltinMarkerSetNames()) known += (known.empty() ? "" : ", ") + n;
      IRMOCAP_THROW_CHECK(false) << "marker set '" << name_or_path << "' is neither a built-in set (" << known
                                 << ") nor a file";
    }
    candidates.push_back(MarkerSet::Load(path));
  }
  std::string lacks;
  for (MarkerSet& set : candidates) {
    const std::vector<std::string> missing = set.MissingLabels(labels);
    if (missing.empty()) return std::move(set);
    std::string list;
    for (const std::string& m : missing) list += (list.empty() ? "" : ", ") + m;
    lacks += StrCat(lacks.empty() ? "" : "; ", set.name, " lacks ", list);
  }
  IRMOCAP_THROW_CHECK(false) << "the labels do not fit marker set '" << name_or_path << "': " << lacks
                             << " (label those markers, or write a markerset.toml for this set)";
  return {};
}

}  // namespace irmocap
