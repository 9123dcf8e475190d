#include "irmocap/calibrate/wand_recording.h"

#include <cmath>
#include <set>

#include "irmocap/util/check.h"

namespace irmocap {

void WandRecording::Check() const {
  IRMOCAP_THROW_CHECK(camera_names.size() >= 2)
      << "a calibration needs at least 2 cameras; this recording has " << camera_names.size();
  IRMOCAP_THROW_CHECK(intrinsics.size() == camera_names.size())
      << "the recording names " << camera_names.size() << " cameras but has intrinsics for " << intrinsics.size();
  IRMOCAP_THROW_CHECK(intrinsics_sources.empty() || intrinsics_sources.size() == camera_names.size())
      << "the recording names " << camera_names.size() << " cameras but has intrinsics sources for "
      << intrinsics_sources.size();
  std::set<std::string> unique(camera_names.begin(), camera_names.end());
  IRMOCAP_THROW_CHECK(unique.size() == camera_names.size()) << "camera names must be unique";
  for (size_t c = 0; c < intrinsics.size(); ++c) {
    try {
      intrinsics[c].Check();
    } catch (const std::invalid_argument& e) {
      IRMOCAP_THROW_CHECK(false) << "camera " << camera_names[c] << ": " << e.what();
    }
  }
  IRMOCAP_THROW_CHECK(std::isfinite(wand_length_mm) && wand_length_mm >= 0.0)
      << "wand_length_mm must be >= 0 (0 = single marker), got " << wand_length_mm;
  for (const WandFrame& frame : frames) {
    IRMOCAP_THROW_CHECK(frame.blobs_px.size() == camera_names.size())
        << "frame " << frame.frame_index << " has blobs for " << frame.blobs_px.size() << " cameras, expected "
        << camera_names.size();
    for (const auto& blobs : frame.blobs_px) {
      for (const Vec2d& p : blobs) {
        IRMOCAP_THROW_CHECK(std::isfinite(p.x) && std::isfinite(p.y))
            << "frame " << frame.frame_index << " has a non-finite centroid";
      }
    }
  }
}

}  // namespace irmocap
