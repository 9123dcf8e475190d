#include "irmocap/engine/drift_module.h"

#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "irmocap/util/check.h"

namespace irmocap {

DriftModule::DriftModule(CameraDriftOptions options) : options_(options) { options_.Check(); }

void DriftModule::Configure(const ModuleSetup& setup) {
  IRMOCAP_THROW_CHECK(setup.rig != nullptr && setup.rig->size() >= 2) << "DriftModule needs a rig of 2 or more cameras";
  rig_ = setup.rig;
  monitor_ = std::make_unique<CameraDriftMonitor>(*setup.rig, options_);
  points_.resize(setup.rig->size());
  for (auto& points : points_) points.reserve(256);
  std::lock_guard lock(status_mutex_);
  status_ = monitor_->status();
}

void DriftModule::Reset() {
  if (monitor_) monitor_->Reset();
  std::lock_guard lock(status_mutex_);
  if (monitor_) status_ = monitor_->status();
}

RigDriftStatus DriftModule::Status() const {
  std::lock_guard lock(status_mutex_);
  return status_;
}

namespace {

std::string FormatPx(double px) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(px < 0.1 ? 3 : 2) << px;
  return out.str();
}

}  // namespace

void DriftModule::Process(FrameContext& frame) {
  if (!monitor_) return;
  int64_t t_ns = 0;
  bool has_time = false;
  for (size_t c = 0; c < frame.timestamps_ns.size() && !has_time; ++c) {
    if (!frame.Delivered(c)) continue;
    t_ns = frame.timestamps_ns[c];
    has_time = true;
  }
  if (!has_time) return;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  for (size_t c = 0; c < points_.size(); ++c) {
    points_[c].clear();
    if (c >= frame.markers2d.size()) continue;
    // A split marker's centre is an estimate (its uncertainty says how good): no drift evidence.
    for (const Marker2D& marker : frame.markers2d[c])
      points_[c].push_back(marker.merged || marker.uncertainty_px > 0.0 ? Vec2d(kNaN) : marker.undistorted);
  }
  const DriftFinding finding = monitor_->AddFrame(t_ns, frame.reconstruction, points_);
  const RigDriftStatus& status = monitor_->status();
  if (finding) {  // rare: at most once per camera and take, so the message may allocate
    std::ostringstream message;
    if (finding.camera >= 0) {
      const CameraDriftStatus& camera = status.cameras[static_cast<size_t>(finding.camera)];
      message << "camera '" << (*rig_)[static_cast<size_t>(finding.camera)].name
              << "' has moved: its markers lie " << FormatPx(camera.shift_px)
              << " px from where the other cameras put them (RMS " << FormatPx(camera.window_rms_px)
              << " px, " << FormatPx(camera.baseline_rms_px)
              << " px when the take began); recalibrate it: irmocap calibrate refine SESSION --rig RIG";
    } else if (!status.pair_only) {
      message << "the cameras no longer agree with each other and no one camera explains it (more than one moved?): "
                 "calibrate again (irmocap calibrate wand)";
    } else {
      message << "the two cameras no longer agree (markers " << FormatPx(status.pair.shift_px)
              << " px off where the pair put them at first, RMS " << FormatPx(status.pair.window_rms_px) << " px, "
              << FormatPx(status.pair.baseline_rms_px)
              << " px when the take began): one of them moved; with two cameras the moved one cannot be told from "
                 "the other, so calibrate again (irmocap calibrate wand)";
    }
    frame.events.push_back({EventKind::kCameraDrift, finding.camera, message.str()});
  }
  std::lock_guard lock(status_mutex_);
  status_.cameras = status.cameras;  // element-wise copy into the kept storage
  status_.pair_only = status.pair_only;
  status_.pair = status.pair;
  status_.inconsistent = status.inconsistent;
  status_.inconsistent_at_ns = status.inconsistent_at_ns;
}

}  // namespace irmocap
