#include "irmocap/calibrate/accuracy_check.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "irmocap/calibrate/wand_association.h"
#include "irmocap/calibrate/wand_calibration.h"
#include "irmocap/util/check.h"

namespace irmocap {

void AccuracyCheckOptions::Check() const {
  IRMOCAP_THROW_CHECK(max_rms_error_mm > 0 && max_mean_error_mm > 0 && max_camera_rms_px > 0)
      << "accuracy limits must be > 0";
}

AccuracyReport CheckWandAccuracy(const Rig& rig, const WandRecording& recording, const AccuracyCheckOptions& options) {
  recording.Check();
  options.Check();
  IRMOCAP_THROW_CHECK(recording.wand_length_mm > 0)
      << "the accuracy check needs a wand of known length: set wand_length_mm (got 0, a single marker)";
  IRMOCAP_THROW_CHECK(rig.size() == recording.num_cameras())
      << "the rig has " << rig.size() << " cameras but the recording " << recording.num_cameras();
  AccuracyReport report;
  // Looser pairing limits than for calibration: a drifted rig fits worse, and that is what we measure.
  WandAssociationOptions association_options;
  association_options.max_rms_px = 10.0;
  const WandMeasurement measured = MeasureWand(rig, recording, association_options);
  report.cameras.resize(rig.size());
  for (size_t c = 0; c < rig.size(); ++c) {
    CameraAccuracy& a = report.cameras[c];
    a.name = rig[c].name;
    a.observations = measured.camera_observations[c];
    a.rms_px = a.observations ? std::sqrt(measured.camera_sum_sq_px[c] / static_cast<double>(a.observations)) : 0.0;
  }
  const std::vector<double>& lengths = measured.length_mm;
  std::vector<Vec3d> centres;
  for (const auto& ends : measured.ends) centres.push_back(0.5 * (ends[0] + ends[1]));
  if (lengths.size() < options.min_frames) {
    report.drifted = true;
    report.reasons.push_back(StrCat("the wand was measured in only ", lengths.size(), " frames (needs ",
                                    options.min_frames,
                                    "): wave it longer through the volume; if the cameras saw it but it could not be "
                                    "measured, the rig no longer fits them: recalibrate"));
    return report;
  }
  const double nominal = recording.wand_length_mm;
  report.overall = LengthStats(lengths, nominal);
  // Octants around the middle of the measured positions.
  Vec3d low(1e300), high(-1e300);
  for (const Vec3d& p : centres) {
    low = glm::min(low, p);
    high = glm::max(high, p);
  }
  const Vec3d middle = 0.5 * (low + high);
  std::vector<std::vector<double>> by_octant(8);
  for (size_t i = 0; i < centres.size(); ++i) {
    const int octant = (centres[i].x >= middle.x) | ((centres[i].y >= middle.y) << 1) | ((centres[i].z >= middle.z) << 2);
    by_octant[octant].push_back(lengths[i]);
  }
  for (int octant = 0; octant < 8; ++octant) {
    AccuracyRegion region;
    region.name = StrCat((octant & 1) ? "+X" : "-X", " ", (octant & 2) ? "+Y" : "-Y", " ", (octant & 4) ? "high" : "low");
    region.length = LengthStats(by_octant[octant], nominal);
    report.regions.push_back(region);
  }
  const double mean_error = report.overall.mean_mm - nominal;
  if (std::abs(mean_error) > options.max_mean_error_mm) {
    report.drifted = true;
    report.reasons.push_back(StrCat("the wand measures ", report.overall.mean_mm, " mm on average, ", mean_error,
                                    " mm off its ", nominal, " mm: the rig's scale has drifted: recalibrate"));
  }
  if (report.overall.rms_error_mm > options.max_rms_error_mm) {
    report.drifted = true;
    const AccuracyRegion* worst = nullptr;
    for (const AccuracyRegion& r : report.regions)
      if (r.length.frames >= 5 && (!worst || r.length.rms_error_mm > worst->length.rms_error_mm)) worst = &r;
    report.reasons.push_back(StrCat("the wand length is off by ", report.overall.rms_error_mm, " mm RMS (limit ",
                                    options.max_rms_error_mm, " mm), worst in the ", worst ? worst->name : "?",
                                    " part of the volume: recalibrate"));
  }
  for (const CameraAccuracy& a : report.cameras) {
    if (a.observations > 0 && a.rms_px > options.max_camera_rms_px) {
      report.drifted = true;
      report.reasons.push_back(StrCat(a.name, " reprojects at ", a.rms_px, " px RMS (limit ", options.max_camera_rms_px,
                                      "): it has moved since the calibration: recalibrate"));
    }
  }
  return report;
}

std::string AccuracyReport::ToJson() const {
  auto stats = [](const WandLengthStats& s) {
    std::ostringstream o;
    o << std::setprecision(8) << "{\"frames\": " << s.frames << ", \"mean_mm\": " << s.mean_mm << ", \"sd_mm\": " << s.sd_mm
      << ", \"rms_error_mm\": " << s.rms_error_mm << ", \"max_error_mm\": " << s.max_error_mm << "}";
    return o.str();
  };
  std::ostringstream j;
  j << std::setprecision(8);
  j << "{\n  \"format\": \"irmocap.accuracy_report/1\",\n  \"drifted\": " << (drifted ? "true" : "false") << ",\n";
  j << "  \"reasons\": [";
  for (size_t i = 0; i < reasons.size(); ++i) {
    std::string escaped;
    for (char ch : reasons[i]) escaped += (ch == '"' || ch == '\\') ? std::string("\\") + ch : std::string(1, ch);
    j << (i ? ", " : "") << "\"" << escaped << "\"";
  }
  j << "],\n  \"overall\": " << stats(overall) << ",\n  \"regions\": [";
  for (size_t i = 0; i < regions.size(); ++i)
    j << (i ? ",\n" : "\n") << "    {\"name\": \"" << regions[i].name << "\", \"length\": " << stats(regions[i].length) << "}";
  j << "\n  ],\n  \"cameras\": [";
  for (size_t i = 0; i < cameras.size(); ++i)
    j << (i ? ", " : "") << "{\"name\": \"" << cameras[i].name << "\", \"observations\": " << cameras[i].observations
      << ", \"rms_px\": " << cameras[i].rms_px << "}";
  j << "]\n}\n";
  return j.str();
}

}  // namespace irmocap
