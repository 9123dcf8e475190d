#include "irmocap/engine/c3d_export.h"

#include <cmath>
#include <limits>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr size_t kMaskCameras = 7;  // C3D's camera mask has 7 bits

// The mm residual and camera mask of 3D marker `index`: the distance of the point from each
// supporting view's ray is about its reprojection error times depth over focal length.
void ResidualAndMask(const FrameContext& frame, int32_t index, float* residual_mm, uint8_t* mask) {
  const Marker3D& marker = frame.reconstruction.markers[static_cast<size_t>(index)];
  double sum_sq = 0.0;
  uint8_t bits = 0;
  const auto views = frame.reconstruction.ViewsOf(marker);
  for (const MarkerView& view : views) {
    const Camera& camera = (*frame.rig)[view.camera];
    const double focal_px = 0.5 * (camera.model.fx + camera.model.fy);
    const double distance_mm = view.residual_px * camera.DepthOf(marker.position) / focal_px;
    sum_sq += distance_mm * distance_mm;
    if (view.camera < kMaskCameras) bits |= static_cast<uint8_t>(1u << view.camera);
  }
  *residual_mm = views.empty() ? 0.0f : static_cast<float>(std::sqrt(sum_sq / static_cast<double>(views.size())));
  *mask = bits;
}

}  // namespace

size_t C3dExportModule::BytesPerFrame(size_t num_points) {
  return num_points * (sizeof(Vec3d) + sizeof(float) + sizeof(uint8_t));
}

C3dExportModule::C3dExportModule(std::filesystem::path path, double rate_hz, bool overwrite,
                                 size_t memory_budget_bytes)
    : overwrite_(overwrite), budget_bytes_(memory_budget_bytes), path_(std::move(path)) {
  IRMOCAP_THROW_CHECK(std::isfinite(rate_hz) && rate_hz > 0.0) << "C3D export: the rate must be positive, not " << rate_hz;
  IRMOCAP_THROW_CHECK(budget_bytes_ >= BytesPerFrame(kNumJoints + 64))
      << "C3D export: a memory budget of " << budget_bytes_ << " bytes does not hold one frame";
  if (!overwrite_ && std::filesystem::exists(path_)) {
    IRMOCAP_THROW(FileError) << path_.string() << " exists: choose another name or allow overwriting";
  }
  points_.rate_hz = rate_hz;
}

void C3dExportModule::Prepare(const FrameContext& frame) {
  if (frame.model_definitions != nullptr) {
    for (const RigidModel& model : *frame.model_definitions) {
      for (size_t m = 0; m < model.markers_mm.size(); ++m) {
        const std::string marker = model.marker_names.empty() ? "M" + std::to_string(m + 1) : model.marker_names[m];
        points_.labels.push_back(model.name + ":" + marker);
        points_.descriptions.push_back("marker of model " + model.name);
      }
    }
  }
  if (frame.actor_names != nullptr) {
    // Several actors: every actor's joints, prefixed with its name as Vicon names a subject's points.
    for (const std::string& actor : *frame.actor_names) {
      for (size_t j = 0; j < kNumJoints; ++j) {
        points_.labels.push_back(actor + ":" + std::string(JointName(static_cast<Joint>(j))));
        points_.descriptions.push_back("H-Anim joint of actor " + actor + " (computed)");
      }
    }
  } else {
    for (size_t j = 0; j < kNumJoints; ++j) {
      points_.labels.emplace_back(JointName(static_cast<Joint>(j)));
      points_.descriptions.emplace_back("H-Anim joint (computed)");
    }
  }
  const size_t n = points_.labels.size();
  const size_t capacity = budget_bytes_ / BytesPerFrame(n);
  points_.positions_mm.reserve(capacity * n);
  points_.residuals_mm.reserve(capacity * n);
  points_.camera_masks.reserve(capacity * n);
  capacity_ = capacity;
}

void C3dExportModule::Process(FrameContext& frame) {
  if (finishing_.load(std::memory_order_relaxed)) return;
  std::unique_lock<std::mutex> lock(data_mutex_, std::try_to_lock);
  if (!lock.owns_lock()) {  // a write is running
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (points_.labels.empty()) Prepare(frame);
  if (points_.num_frames >= capacity_.load(std::memory_order_relaxed)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  size_t point = 0;
  if (frame.model_definitions != nullptr) {
    for (size_t k = 0; k < frame.model_definitions->size(); ++k) {
      const RigidModel& model = (*frame.model_definitions)[k];
      const ModelMatch* match = k < frame.models.size() ? &frame.models[k] : nullptr;
      for (size_t m = 0; m < model.markers_mm.size(); ++m, ++point) {
        const int32_t index = match != nullptr && match->found && m < match->point_of_marker.size()
                                  ? match->point_of_marker[m] : -1;
        if (index < 0 || static_cast<size_t>(index) >= frame.reconstruction.markers.size()) {
          points_.positions_mm.emplace_back(kNaN);
          points_.residuals_mm.push_back(-1.0f);
          points_.camera_masks.push_back(0);
          continue;
        }
        float residual_mm = 0.0f;
        uint8_t mask = 0;
        ResidualAndMask(frame, index, &residual_mm, &mask);
        points_.positions_mm.push_back(frame.reconstruction.markers[static_cast<size_t>(index)].position);
        points_.residuals_mm.push_back(residual_mm);
        points_.camera_masks.push_back(mask);
      }
    }
  }
  auto add_joints = [&](const SkeletonFit* fit) {
    for (size_t j = 0; j < kNumJoints; ++j, ++point) {
      const auto p = fit != nullptr ? fit->skeleton.Get(static_cast<Joint>(j)) : std::nullopt;
      points_.positions_mm.push_back(p.value_or(Vec3d(kNaN)));
      points_.residuals_mm.push_back(p ? 0.0f : -1.0f);
      points_.camera_masks.push_back(0);
    }
  };
  if (frame.actor_names != nullptr) {
    for (size_t a = 0; a < frame.actor_names->size(); ++a) add_joints(a < frame.skeletons.size() ? &frame.skeletons[a] : nullptr);
  } else {
    add_joints(frame.has_skeleton ? &frame.skeleton : nullptr);
  }
  IRMOCAP_CHECK(point == points_.labels.size()) << "the session's models changed while exporting C3D";
  ++points_.num_frames;
  frames_.store(points_.num_frames, std::memory_order_relaxed);
}

void C3dExportModule::Finish() {
  finishing_ = true;
  std::filesystem::path path;
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    if (written_) return;
    path = path_;
  }
  WriteTo(path, overwrite_);
}

void C3dExportModule::WriteTo(const std::filesystem::path& path, bool overwrite) {
  finishing_ = true;
  std::lock_guard<std::mutex> data_lock(data_mutex_);
  IRMOCAP_THROW_CHECK(points_.num_frames > 0) << "C3D export: no frame was collected, nothing to write to "
                                              << path.string();
  try {
    WriteC3d(path, points_, C3dWriteOptions{overwrite});
  } catch (const FileError& e) {
    std::lock_guard<std::mutex> lock(status_mutex_);
    error_ = std::string(e.what()) + " (the " + std::to_string(points_.num_frames) +
             " frames are kept in memory: write them to another place with write_to)";
    IRMOCAP_THROW(FileError) << error_;
  }
  std::lock_guard<std::mutex> lock(status_mutex_);
  written_ = true;
  error_.clear();
  path_ = path;
}

C3dExportStatus C3dExportModule::Status() const {
  std::lock_guard<std::mutex> lock(status_mutex_);
  return C3dExportStatus{frames_.load(), dropped_.load(), capacity_.load(), written_, error_, path_};
}

}  // namespace irmocap
