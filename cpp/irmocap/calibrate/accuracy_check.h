#pragma once
// The accuracy check (issue item "measure a wand waved through the volume with an existing rig"):
// the wand's length in every frame, by region of the volume, and each camera's reprojection
// error. A rig whose cameras moved (a knock, thermal drift) measures the wand too long or too
// short and one camera stops agreeing with the others: the report flags it and says which.
#include <string>
#include <vector>

#include "irmocap/calibrate/calibration_report.h"
#include "irmocap/calibrate/wand_recording.h"
#include "irmocap/camera/rig.h"

namespace irmocap {

struct AccuracyCheckOptions {
  double max_rms_error_mm = 1.0;   // wand length RMS error above this: drifted
  double max_mean_error_mm = 0.5;  // |mean length - nominal| above this: drifted (a scale change)
  double max_camera_rms_px = 0.5;  // a camera reprojecting worse than this has moved
  size_t min_frames = 30;
  void Check() const;
};

struct AccuracyRegion {
  std::string name;  // e.g. "+X -Y low": the half of the volume along each world axis
  WandLengthStats length;
};

struct CameraAccuracy {
  std::string name;
  size_t observations = 0;
  double rms_px = 0.0;
};

struct AccuracyReport {
  bool drifted = false;
  WandLengthStats overall;
  std::vector<AccuracyRegion> regions;  // 8 octants around the centre of the measured wand positions
  std::vector<CameraAccuracy> cameras;
  std::vector<std::string> reasons;  // why the rig counts as drifted, or why the check could not be made
  std::string ToJson() const;
};

// `recording.wand_length_mm` must be the wand's true length (> 0).
AccuracyReport CheckWandAccuracy(const Rig& rig, const WandRecording& recording, const AccuracyCheckOptions& options = {});

}  // namespace irmocap
