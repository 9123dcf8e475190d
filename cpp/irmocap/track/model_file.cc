#include "irmocap/track/model_file.h"

#include <iomanip>
#include <set>
#include <sstream>

#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"
#include "irmocap/util/internal/toml_helpers.h"

namespace irmocap {
namespace {

// TOML basic string with the characters that need it escaped.
std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

static std::vector<RigidModel> LoadModelsUnchecked(const std::filesystem::path& path);

// Whatever goes wrong reading it (memory, a length, a stream) is a FileError naming the file.
std::vector<RigidModel> LoadModels(const std::filesystem::path& path) {
  return ReadingFile(path, [&] { return LoadModelsUnchecked(path); });
}

static std::vector<RigidModel> LoadModelsUnchecked(const std::filesystem::path& path) {
  const toml::table root = internal::ParseTomlFile(path);
  internal::CheckFormat(root, path, "irmocap.models", 1);
  internal::TableReader(root, path.string()).WarnUnknownKeys({"format", "model"});
  const toml::array* array = root["model"].as_array();
  if (array == nullptr || array->empty()) {
    IRMOCAP_THROW(FileError) << path.string() << ": no [[model]] tables; teach a model first";
  }
  std::vector<RigidModel> models;
  std::set<std::string> names;
  for (size_t i = 0; i < array->size(); ++i) {
    const toml::table* table = (*array)[i].as_table();
    if (table == nullptr) IRMOCAP_THROW(FileError) << path.string() << ": model " << i << " is not a table";
    const internal::TableReader reader(*table, StrCat(path.string(), ": model ", i));
    RigidModel model;
    model.name = reader.RequireString("name");
    const internal::TableReader named(*table, StrCat(path.string(), ": model '", model.name, "'"));
    named.WarnUnknownKeys({"name", "tolerance_mm", "position", "max_tilt_deg", "skin_drift_mm", "marker"});
    if (!names.insert(model.name).second) {
      IRMOCAP_THROW(FileError) << path.string() << ": two models are called '" << model.name << "'";
    }
    model.tolerance_mm = named.RequireNumber("tolerance_mm");
    if (named.Has("max_tilt_deg")) model.max_tilt_deg = named.RequireNumber("max_tilt_deg");
    if (named.Has("skin_drift_mm")) model.skin_drift_mm = named.RequireNumber("skin_drift_mm");
    const toml::array* markers = (*table)["marker"].as_array();
    if (markers == nullptr) named.Fail("marker", "is missing: give the model's markers as [[model.marker]] tables");
    bool any_slack = false;
    std::vector<double> slack;
    for (size_t m = 0; m < markers->size(); ++m) {
      const toml::table* marker = (*markers)[m].as_table();
      if (marker == nullptr) named.Fail("marker", "entries must be tables");
      const internal::TableReader mr(*marker, StrCat(path.string(), ": model '", model.name, "' marker ", m));
      mr.WarnUnknownKeys({"name", "position_mm", "slack_mm"});
      const auto p = mr.RequireNumbers("position_mm", 3);
      model.markers_mm.emplace_back(p[0], p[1], p[2]);
      if (mr.Has("name")) model.marker_names.push_back(mr.RequireString("name"));
      slack.push_back(mr.Has("slack_mm") ? mr.RequireNumber("slack_mm") : 0.0);
      any_slack |= slack.back() != 0.0;
    }
    if (any_slack) model.marker_slack_mm = slack;
    if (!model.marker_names.empty() && model.marker_names.size() != model.markers_mm.size()) {
      IRMOCAP_THROW(FileError) << path.string() << ": model '" << model.name
                               << "': name every marker or none (" << model.marker_names.size() << " of "
                               << model.markers_mm.size() << " have names)";
    }
    if (named.Has("position")) {
      const toml::node* position = table->get("position");
      if (auto index = position->value_exact<int64_t>()) {
        model.position_marker = static_cast<int>(*index);
      } else {
        const std::string value = named.RequireString("position");
        if (value != "centroid") {
          model.position_marker = model.MarkerIndex(value);
          if (model.position_marker < 0) {
            named.Fail("position", "= \"" + value + "\" is neither \"centroid\" nor one of the model's marker names");
          }
        }
      }
    }
    try {
      model.Check();
    } catch (const std::invalid_argument& e) {
      throw FileError(StrCat(path.string(), ": ", e.what()));
    }
    models.push_back(std::move(model));
  }
  return models;
}

std::string ModelsToToml(const std::vector<RigidModel>& models) {
  std::ostringstream out;
  out << std::setprecision(17) << "format = \"irmocap.models/1\"\n";
  for (const RigidModel& model : models) {
    model.Check();
    out << "\n[[model]]\nname = " << Quoted(model.name) << "\ntolerance_mm = " << model.tolerance_mm << "\n";
    if (model.position_marker < 0) {
      out << "position = \"centroid\"\n";
    } else if (!model.marker_names.empty()) {
      out << "position = " << Quoted(model.marker_names[static_cast<size_t>(model.position_marker)]) << "\n";
    } else {
      out << "position = " << model.position_marker << "\n";
    }
    out << "max_tilt_deg = " << model.max_tilt_deg << "\n";
    if (model.skin_drift_mm > 0.0) out << "skin_drift_mm = " << model.skin_drift_mm << "\n";
    for (size_t m = 0; m < model.markers_mm.size(); ++m) {
      const Vec3d& p = model.markers_mm[m];
      out << "[[model.marker]]\n";
      if (!model.marker_names.empty()) out << "name = " << Quoted(model.marker_names[m]) << "\n";
      out << "position_mm = [" << p.x << ", " << p.y << ", " << p.z << "]\n";
      if (!model.IsRigid(m)) out << "slack_mm = " << model.marker_slack_mm[m] << "\n";
    }
  }
  return out.str();
}

void SaveModels(const std::filesystem::path& path, const std::vector<RigidModel>& models) {
  IRMOCAP_THROW_CHECK(!models.empty()) << "SaveModels: no models to save";
  std::set<std::string> names;
  for (const RigidModel& m : models) {
    IRMOCAP_THROW_CHECK(names.insert(m.name).second) << "SaveModels: two models are called '" << m.name << "'";
  }
  WriteFileAtomically(path, ModelsToToml(models));
}

}  // namespace irmocap
