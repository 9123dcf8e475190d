#include "irmocap/camera/rig.h"

#include <iomanip>
#include <set>
#include <sstream>

#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"
#include "irmocap/util/internal/toml_helpers.h"

namespace irmocap {
namespace {

// Sizes a rig may give a camera: every image buffer of a session is allocated from them (a rig
// with width = height = 100000 once took 9.9 GB). Mocap sensors are at most a few thousand pixels a side.
constexpr int64_t kMaxImageSide = 16384;
constexpr int64_t kMaxImagePixels = int64_t{64} << 20;

// mask = [[x0, y0, x1, y1], ...]: the count is checked before anything is kept.
ImageMask ReadMask(const toml::table& table, const std::string& where, const CameraModel& model) {
  const toml::array* array = table["mask"].as_array();
  if (array == nullptr) IRMOCAP_THROW(FileError) << where << ": key 'mask' must be an array of [x0, y0, x1, y1]";
  if (array->size() > ImageMask::kMaxRects) {
    IRMOCAP_THROW(FileError) << where << ": key 'mask' has " << array->size() << " rectangles; at most "
                             << ImageMask::kMaxRects << " are allowed (learn it again with `irmocap mask`)";
  }
  std::vector<MaskRect> rects;
  rects.reserve(array->size());
  for (size_t i = 0; i < array->size(); ++i) {
    const toml::array* r = (*array)[i].as_array();
    int64_t v[4] = {0, 0, 0, 0};
    bool ok = r != nullptr && r->size() == 4;
    for (size_t k = 0; ok && k < 4; ++k) {
      const auto value = (*r)[k].value_exact<int64_t>();
      ok = value.has_value() && *value >= 0 && *value < kMaxImageSide;
      if (ok) v[k] = *value;
    }
    if (!ok) {
      IRMOCAP_THROW(FileError) << where << ": mask rectangle #" << i
                               << " must be 4 integer pixel coordinates [x0, y0, x1, y1]";
    }
    rects.push_back({static_cast<int>(v[0]), static_cast<int>(v[1]), static_cast<int>(v[2]), static_cast<int>(v[3])});
  }
  ImageMask mask(std::move(rects));
  try {
    mask.Check(model.width, model.height);
  } catch (const std::invalid_argument& e) {
    IRMOCAP_THROW(FileError) << where << ": " << e.what();
  }
  return mask;
}

}  // namespace

const char* ToString(IntrinsicsSource source) {
  switch (source) {
    case IntrinsicsSource::kUnknown: return "";
    case IntrinsicsSource::kBoard: return "board";
    case IntrinsicsSource::kWand: return "wand";
  }
  return "";
}

Rig::Rig(std::vector<Camera> cameras) : cameras_(std::move(cameras)) {
  std::set<std::string> names;
  for (const Camera& camera : cameras_) {
    IRMOCAP_THROW_CHECK(!camera.name.empty()) << "every camera needs a name";
    IRMOCAP_THROW_CHECK(names.insert(camera.name).second) << "camera name '" << camera.name << "' used twice";
    camera.model.Check();
    IRMOCAP_THROW_CHECK(IsRotation(camera.cam_from_world.rotation, 1e-6))
        << "camera '" << camera.name << "': rotation is not orthonormal with det +1";
    try {
      camera.mask.Check(camera.model.width, camera.model.height);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("camera '" + camera.name + "': " + e.what());
    }
  }
}

static Rig RigLoadUnchecked(const std::filesystem::path& path);

// Whatever goes wrong reading it (memory, a length, a stream) is a FileError naming the file.
Rig Rig::Load(const std::filesystem::path& path) {
  return ReadingFile(path, [&] { return RigLoadUnchecked(path); });
}

static Rig RigLoadUnchecked(const std::filesystem::path& path) {
  const toml::table root = internal::ParseTomlFile(path);
  internal::CheckFormat(root, path, "irmocap.rig", 1);
  internal::TableReader(root, path.string()).WarnUnknownKeys({"format", "camera"});
  const toml::array* array = root["camera"].as_array();
  if (array == nullptr || array->empty()) {
    IRMOCAP_THROW(FileError) << path.string() << ": no [[camera]] tables; a rig needs at least one camera";
  }
  std::vector<Camera> cameras;
  for (size_t i = 0; i < array->size(); ++i) {
    const toml::table* table = (*array)[i].as_table();
    if (table == nullptr) IRMOCAP_THROW(FileError) << path.string() << ": camera #" << i << " is not a table";
    std::string where = path.string() + ": camera #" + std::to_string(i);
    if (auto name = (*table)["name"].value<std::string>()) where = path.string() + ": camera '" + *name + "'";
    const internal::TableReader reader(*table, where);
    reader.WarnUnknownKeys(
        {"name", "width", "height", "fx", "fy", "cx", "cy", "distortion", "rotation", "translation", "mask", "intrinsics_from"});
    Camera camera;
    camera.name = reader.RequireString("name");
    camera.model.width = static_cast<int>(reader.RequireIntegerIn("width", 1, kMaxImageSide));
    camera.model.height = static_cast<int>(reader.RequireIntegerIn("height", 1, kMaxImageSide));
    if (int64_t{camera.model.width} * camera.model.height > kMaxImagePixels) {
      IRMOCAP_THROW(FileError) << where << ": " << camera.model.width << " x " << camera.model.height
                               << " pixels; a camera image is at most " << kMaxImagePixels << " pixels";
    }
    camera.model.fx = reader.RequireNumber("fx");
    camera.model.fy = reader.RequireNumber("fy");
    camera.model.cx = reader.RequireNumber("cx");
    camera.model.cy = reader.RequireNumber("cy");
    const auto distortion = reader.RequireNumbers("distortion", 5);
    std::copy(distortion.begin(), distortion.end(), camera.model.distortion.begin());
    camera.cam_from_world.rotation = Rigid3::RotationFromRowMajor(reader.RequireMatrix3("rotation"));
    const auto t = reader.RequireNumbers("translation", 3);
    camera.cam_from_world.translation = Vec3d(t[0], t[1], t[2]);
    try {
      camera.model.Check();
    } catch (const std::invalid_argument& e) {
      IRMOCAP_THROW(FileError) << where << ": " << e.what();
    }
    if (!IsRotation(camera.cam_from_world.rotation, 1e-6)) {
      IRMOCAP_THROW(FileError) << where << ": key 'rotation' is not a rotation matrix (orthonormal, det +1)";
    }
    if (reader.Has("mask")) camera.mask = ReadMask(*table, where, camera.model);
    if (reader.Has("intrinsics_from")) {
      const std::string source = reader.RequireString("intrinsics_from");
      if (source == "board") {
        camera.intrinsics_source = IntrinsicsSource::kBoard;
      } else if (source == "wand") {
        camera.intrinsics_source = IntrinsicsSource::kWand;
      } else {
        IRMOCAP_THROW(FileError) << where << ": key 'intrinsics_from' is '" << source
                                 << "'; it must be \"board\" or \"wand\" (or left out)";
      }
    }
    for (const Camera& other : cameras) {
      if (other.name == camera.name) IRMOCAP_THROW(FileError) << where << ": camera name used twice";
    }
    cameras.push_back(std::move(camera));
  }
  return Rig(std::move(cameras));
}

std::string Rig::ToToml() const {
  std::ostringstream out;
  out << std::setprecision(17);
  out << "format = \"irmocap.rig/1\"\n";
  for (const Camera& camera : cameras_) {
    const CameraModel& m = camera.model;
    out << "\n[[camera]]\nname = \"" << camera.name << "\"\nwidth = " << m.width << "\nheight = " << m.height
        << "\nfx = " << m.fx << "\nfy = " << m.fy << "\ncx = " << m.cx << "\ncy = " << m.cy << "\ndistortion = [";
    for (size_t i = 0; i < 5; ++i) out << (i ? ", " : "") << m.distortion[i];
    out << "]   # k1 k2 p1 p2 k3\nrotation = [";
    const auto rows = Rigid3::RowMajorFromRotation(camera.cam_from_world.rotation);
    for (size_t r = 0; r < 3; ++r) {
      out << (r ? ", " : "") << "[" << rows[r * 3] << ", " << rows[r * 3 + 1] << ", " << rows[r * 3 + 2] << "]";
    }
    const Vec3d& t = camera.cam_from_world.translation;
    out << "]  # cam_from_world, row-major\ntranslation = [" << t.x << ", " << t.y << ", " << t.z
        << "]  # cam_from_world, mm\n";
    if (camera.intrinsics_source != IntrinsicsSource::kUnknown)
      out << "intrinsics_from = \"" << ToString(camera.intrinsics_source) << "\"  # calibrate intrinsics (board) or wand\n";
    if (!camera.mask.empty()) {
      out << "mask = [  # pixels detection ignores: [x0, y0, x1, y1] inclusive (irmocap mask)\n";
      for (const MaskRect& r : camera.mask.rects())
        out << "  [" << r.x0 << ", " << r.y0 << ", " << r.x1 << ", " << r.y1 << "],\n";
      out << "]\n";
    }
  }
  return out.str();
}

void Rig::Save(const std::filesystem::path& path) const { WriteFileAtomically(path, ToToml()); }

std::optional<size_t> Rig::IndexOf(const std::string& name) const {
  for (size_t i = 0; i < cameras_.size(); ++i)
    if (cameras_[i].name == name) return i;
  return std::nullopt;
}

std::vector<std::string> Rig::Names() const {
  std::vector<std::string> names;
  for (const Camera& camera : cameras_) names.push_back(camera.name);
  return names;
}

}  // namespace irmocap
