#include "irmocap/calibrate/wand_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "irmocap/reconstruct/triangulate.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

// How much wider the initialization's RANSAC thresholds are when intrinsics are to be refined.
constexpr double kLooseInitializationFactor = 3.0;

// `value` to `digits` decimals, for a sentence.
double Rounded(double value, int digits) {
  const double scale = std::pow(10.0, digits);
  return std::round(value * scale) / scale;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// The bundle problem of an association: one 3D point per used wand end, observations from the
// paired blobs, a length term per two-ended frame.
struct AssembledProblem {
  BundleProblem problem;
  std::vector<size_t> frame_of_point;
};

AssembledProblem Assemble(const std::vector<Camera>& cameras, const WandRecording& recording,
                          const WandAssociation& association) {
  AssembledProblem out;
  out.problem.cameras = cameras;
  const int ends = recording.markers_per_frame();
  std::vector<Observation> scratch;
  for (const AssociatedFrame& frame : association.frames) {
    uint32_t first_point = static_cast<uint32_t>(out.problem.points.size());
    bool ok = true;
    std::array<Vec3d, 2> points{};
    for (int end = 0; end < ends && ok; ++end) {
      scratch.clear();
      for (size_t c = 0; c < cameras.size(); ++c) {
        const int blob = frame.markers[end].blob_of_camera[c];
        if (blob < 0) continue;
        scratch.push_back({&cameras[c], cameras[c].model.UndistortPixel(recording.frames[frame.frame].blobs_px[c][blob])});
      }
      const TriangulationResult t = Triangulate(scratch, 3);
      ok = t.ok;
      points[end] = t.point;
    }
    if (!ok) continue;
    for (int end = 0; end < ends; ++end) {
      out.problem.points.push_back(points[end]);
      out.frame_of_point.push_back(frame.frame);
      for (size_t c = 0; c < cameras.size(); ++c) {
        const int blob = frame.markers[end].blob_of_camera[c];
        if (blob < 0) continue;
        out.problem.observations.push_back(BundleObservation{static_cast<uint32_t>(c), first_point + end,
                                                             recording.frames[frame.frame].blobs_px[c][blob]});
      }
    }
    if (ends == 2) out.problem.lengths.push_back({first_point, first_point + 1, recording.wand_length_mm});
  }
  return out;
}

}  // namespace

const char* ToString(IntrinsicsMode mode) {
  switch (mode) {
    case IntrinsicsMode::kFixed: return "fixed";
    case IntrinsicsMode::kRefine: return "refine";
    case IntrinsicsMode::kAuto: return "auto";
  }
  return "?";
}

std::vector<bool> CamerasToRefine(const WandRecording& recording, const WandCalibrationOptions& options) {
  const size_t n = recording.num_cameras();
  std::vector<bool> refine(n, false);
  for (size_t c = 0; c < n; ++c) {
    switch (options.intrinsics) {
      case IntrinsicsMode::kFixed: refine[c] = options.adjustment.RefinesIntrinsicsOf(c); break;
      case IntrinsicsMode::kRefine: refine[c] = true; break;
      case IntrinsicsMode::kAuto:
        refine[c] = recording.intrinsics_sources.empty() || recording.intrinsics_sources[c] != IntrinsicsSource::kBoard;
        break;
    }
  }
  return refine;
}

void WandCalibrationOptions::Check() const {
  adjustment.Check();
  IRMOCAP_THROW_CHECK(outlier_threshold_px > 0) << "outlier_threshold_px must be > 0, got " << outlier_threshold_px;
  IRMOCAP_THROW_CHECK(min_frames_per_camera >= 8) << "min_frames_per_camera must be >= 8";
  IRMOCAP_THROW_CHECK(min_coverage_regions >= 0 && min_coverage_regions <= 9) << "min_coverage_regions must be 0..9";
  IRMOCAP_THROW_CHECK(max_corner_sd_px > 0) << "max_corner_sd_px must be > 0, got " << max_corner_sd_px;
  IRMOCAP_THROW_CHECK(max_centre_error_mm > 0) << "max_centre_error_mm must be > 0, got " << max_centre_error_mm;
  IRMOCAP_THROW_CHECK(max_rotation_error_deg > 0) << "max_rotation_error_deg must be > 0, got " << max_rotation_error_deg;
}

WandLengthStats LengthStats(const std::vector<double>& length_mm, double nominal_mm) {
  WandLengthStats s;
  s.frames = length_mm.size();
  if (length_mm.empty()) return s;
  double sum = 0.0, sum_sq_error = 0.0;
  for (double l : length_mm) {
    sum += l;
    sum_sq_error += (l - nominal_mm) * (l - nominal_mm);
    s.max_error_mm = std::max(s.max_error_mm, std::abs(l - nominal_mm));
  }
  s.mean_mm = sum / static_cast<double>(length_mm.size());
  double var = 0.0;
  for (double l : length_mm) var += (l - s.mean_mm) * (l - s.mean_mm);
  s.sd_mm = length_mm.size() > 1 ? std::sqrt(var / static_cast<double>(length_mm.size() - 1)) : 0.0;
  s.rms_error_mm = std::sqrt(sum_sq_error / static_cast<double>(length_mm.size()));
  return s;
}

WandMeasurement MeasureWand(const Rig& rig, const WandRecording& recording, const WandAssociationOptions& options) {
  IRMOCAP_THROW_CHECK(rig.size() == recording.num_cameras())
      << "the rig has " << rig.size() << " cameras but the recording " << recording.num_cameras();
  WandMeasurement m;
  m.camera_observations.assign(rig.size(), 0);
  m.camera_sum_sq_px.assign(rig.size(), 0.0);
  const std::vector<bool> posed(rig.size(), true);
  const WandAssociation association = AssociateWandFrames(rig.cameras(), posed, recording, options);
  const int ends = recording.markers_per_frame();
  std::vector<Observation> scratch;
  for (const AssociatedFrame& frame : association.frames) {
    std::array<Vec3d, 2> points{};
    bool ok = true;
    for (int end = 0; end < ends && ok; ++end) {
      scratch.clear();
      for (size_t c = 0; c < rig.size(); ++c) {
        const int blob = frame.markers[end].blob_of_camera[c];
        if (blob >= 0)
          scratch.push_back({&rig[c], rig[c].model.UndistortPixel(recording.frames[frame.frame].blobs_px[c][blob])});
      }
      const TriangulationResult t = Triangulate(scratch, 3);
      ok = t.ok;
      points[end] = t.point;
    }
    if (!ok) continue;
    double sq = 0.0;
    int n = 0;
    for (int end = 0; end < ends; ++end) {
      for (size_t c = 0; c < rig.size(); ++c) {
        const int blob = frame.markers[end].blob_of_camera[c];
        if (blob < 0) continue;
        const double e = glm::length(rig[c].ProjectWorld(points[end]) - recording.frames[frame.frame].blobs_px[c][blob]);
        m.camera_sum_sq_px[c] += e * e;
        ++m.camera_observations[c];
        sq += e * e;
        ++n;
      }
    }
    m.frames.push_back(frame.frame);
    m.ends.push_back(points);
    m.length_mm.push_back(ends == 2 ? glm::length(points[0] - points[1]) : 0.0);
    m.rms_px.push_back(std::sqrt(sq / n));
  }
  return m;
}

namespace {

// The calibration with the intrinsics of the cameras flagged in `to_refine` estimated.
WandCalibrationResult CalibrateWandRefining(const WandRecording& recording, const WandCalibrationOptions& options,
                                            const std::vector<bool>& to_refine) {
  const auto start = std::chrono::steady_clock::now();
  WandCalibrationResult result;
  CalibrationReport& report = result.report;
  const size_t num_cameras = recording.num_cameras();
  report.frames_total = recording.frames.size();
  report.wand_length_mm = recording.wand_length_mm;
  report.cameras.resize(num_cameras);
  for (size_t c = 0; c < num_cameras; ++c) {
    report.cameras[c].name = recording.camera_names[c];
    report.image_sizes.emplace_back(recording.intrinsics[c].width, recording.intrinsics[c].height);
    for (size_t f = 0; f < recording.frames.size(); ++f) report.cameras[c].frames_seen += recording.Usable(f, c);
  }
  auto finish = [&](CalibrationStatus status) {
    report.status = status;
    report.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    result.ok = status != CalibrationStatus::kFailed;
    return result;
  };
  auto seen_samples = [&](size_t c) {
    std::vector<Vec2d> samples;
    for (const WandFrame& frame : recording.frames)
      if (frame.blobs_px[c].size() == static_cast<size_t>(recording.markers_per_frame()))
        samples.insert(samples.end(), frame.blobs_px[c].begin(), frame.blobs_px[c].end());
    return samples;
  };

  // Too little data for a camera: fail now, saying where it saw the wand.
  for (size_t c = 0; c < num_cameras; ++c) {
    CameraCalibrationQuality& q = report.cameras[c];
    if (q.frames_seen >= options.min_frames_per_camera) continue;
    std::string reason = StrCat(q.name, " saw the wand in only ", q.frames_seen, " frames (needs ",
                                options.min_frames_per_camera, ")");
    if (auto weak = DescribeWeakCoverage(q.name, q.frames_seen, seen_samples(c), recording.intrinsics[c].width,
                                         recording.intrinsics[c].height, options.min_coverage_regions)) {
      reason = StrCat(*weak, " (it needs ", options.min_frames_per_camera, " frames)");
    } else {
      reason += ": wave the wand longer and where this camera can see it";
    }
    report.reasons.push_back(reason);
  }
  if (!report.reasons.empty()) return finish(CalibrationStatus::kFailed);

  // Intrinsics to be refined may be far off (a nominal focal length, no distortion): the wand
  // then lands pixels off where the given model puts it, so the initialization's RANSAC accepts
  // wider errors (the adjustment sorts the rest out).
  ExtrinsicsInitializationOptions initialization = options.initialization;
  if (std::find(to_refine.begin(), to_refine.end(), true) != to_refine.end()) {
    initialization.centre_threshold_px *= kLooseInitializationFactor;
    initialization.end_threshold_px *= kLooseInitializationFactor;
  }
  const InitialExtrinsics initial = InitializeExtrinsics(recording, initialization);
  if (!initial.ok) {
    report.reasons = initial.reasons;
    return finish(CalibrationStatus::kFailed);
  }
  result.reference = initial.reference;

  // Pass 1: Huber loss from the initial poses (with intrinsics refined: poses first, then the
  // intrinsics too, then the ends paired again with them); last pass: outliers removed.
  BundleAdjustmentOptions adjustment = options.adjustment;
  adjustment.fixed_camera = static_cast<int>(initial.reference);
  adjustment.refine_intrinsics_of_camera = to_refine;
  const bool refine = std::find(adjustment.refine_intrinsics_of_camera.begin(),
                                adjustment.refine_intrinsics_of_camera.end(), true) !=
                      adjustment.refine_intrinsics_of_camera.end();
  BundleAdjustmentOptions poses_only = adjustment;
  poses_only.refine_intrinsics_of_camera.assign(num_cameras, false);
  // Before the intrinsics: only to bring the poses near (with intrinsics far off it cannot fit).
  if (refine) poses_only.max_iterations = std::min(poses_only.max_iterations, 20);
  std::vector<Camera> cameras = initial.cameras;
  WandAssociation association;
  AssembledProblem assembled;
  std::vector<bool> inlier;
  const int passes = refine ? 3 : 2;
  for (int pass = 0; pass < passes; ++pass) {
    // From intrinsics still far off, the first pairing accepts wider errors too (else a camera
    // whose focal length is 10 % off loses most of its frames and never recovers).
    WandAssociationOptions association_options = options.association;
    if (refine && pass == 0) association_options.max_rms_px *= kLooseInitializationFactor;
    association = AssociateWandFrames(cameras, initial.posed, recording, association_options);
    assembled = Assemble(cameras, recording, association);
    if (pass == passes - 1) {
      // Reject what the first pass could not explain.
      const std::vector<double> errors = ReprojectionErrors(assembled.problem);
      std::vector<double> finite;
      for (double e : errors)
        if (std::isfinite(e)) finite.push_back(e);
      // The median of a 2D Gaussian error norm is 1.177 sigma.
      const double sigma = Median(finite) / 1.177;
      const double threshold = std::max(options.outlier_threshold_px, 5.0 * sigma);
      BundleProblem kept = assembled.problem;
      kept.observations.clear();
      inlier.assign(errors.size(), false);
      for (size_t i = 0; i < errors.size(); ++i) {
        if (std::isfinite(errors[i]) && errors[i] <= threshold) {
          kept.observations.push_back(assembled.problem.observations[i]);
          inlier[i] = true;
        } else {
          ++report.cameras[assembled.problem.observations[i].camera].outliers;
        }
      }
      assembled.problem.observations = std::move(kept.observations);
    }
    if (pass == 0) {
      report.adjustment = BundleAdjust(assembled.problem, poses_only);
      if (refine) report.adjustment = BundleAdjust(assembled.problem, adjustment);
    } else {
      report.adjustment = BundleAdjust(assembled.problem, adjustment);
    }
    cameras = assembled.problem.cameras;
  }
  const std::vector<IntrinsicsUncertainty> uncertainty = EstimateIntrinsicsUncertainty(assembled.problem, adjustment);
  const std::vector<PoseUncertainty> pose_uncertainty = EstimatePoseUncertainty(assembled.problem, adjustment);
  for (size_t c = 0; c < num_cameras; ++c) {
    CameraCalibrationQuality& q = report.cameras[c];
    q.intrinsics_refined = adjustment.refine_intrinsics_of_camera[c];
    q.intrinsics_before = recording.intrinsics[c];
    q.intrinsics_after = cameras[c].model;
    q.uncertainty = uncertainty[c];
    q.pose_uncertainty = pose_uncertainty[c];
    const IntrinsicsSource given =
        recording.intrinsics_sources.empty() ? IntrinsicsSource::kUnknown : recording.intrinsics_sources[c];
    cameras[c].intrinsics_source = q.intrinsics_refined ? IntrinsicsSource::kWand : given;
    q.intrinsics_source = cameras[c].intrinsics_source;
  }
  report.frames_used = association.frames.size();
  report.frames_ambiguous = association.ambiguous_frames;
  report.frames_poor = association.poor_frames;
  result.rig = Rig(cameras);

  // Per camera: used observations, their RMS and where in the image they were.
  const std::vector<double> errors = ReprojectionErrors(assembled.problem);
  std::vector<double> sum_sq(num_cameras, 0.0);
  for (size_t i = 0; i < errors.size(); ++i) {
    const BundleObservation& o = assembled.problem.observations[i];
    CameraCalibrationQuality& q = report.cameras[o.camera];
    ++q.observations;
    sum_sq[o.camera] += errors[i] * errors[i];
    q.samples_px.push_back(o.pixel);
  }
  bool weak = false;
  for (size_t c = 0; c < num_cameras; ++c) {
    CameraCalibrationQuality& q = report.cameras[c];
    q.rms_px = q.observations > 0 ? std::sqrt(sum_sq[c] / static_cast<double>(q.observations)) : 0.0;
    q.coverage = CoverageOf(q.samples_px, recording.intrinsics[c].width, recording.intrinsics[c].height);
    int regions = 0;
    for (int count : q.coverage) regions += count >= kCoveredRegionMinSamples;
    q.coverage_fraction = regions / 9.0;
    if (q.observations < options.min_frames_per_camera * recording.markers_per_frame()) {
      report.reasons.push_back(StrCat(q.name, " has only ", q.observations,
                                      " usable observations after pairing and outlier removal: wave the wand "
                                      "longer where it and other cameras overlap"));
      return finish(CalibrationStatus::kFailed);
    }
    if (auto reason = DescribeWeakCoverage(q.name, q.frames_seen, q.samples_px, recording.intrinsics[c].width,
                                           recording.intrinsics[c].height, options.min_coverage_regions)) {
      report.reasons.push_back(*reason);
      weak = true;
    }
    if (q.intrinsics_refined && !(q.uncertainty.corner_sd_px <= options.max_corner_sd_px)) {
      q.intrinsics_determined = false;
      report.reasons.push_back(StrCat(q.name, "'s lens model is uncertain by ", q.uncertainty.corner_sd_px,
                                      " px in its image corners (limit ", options.max_corner_sd_px,
                                      "): wave the wand through the corners and edges of its view, near and far, "
                                      "or calibrate its intrinsics with a board (calibrate intrinsics)"));
      weak = true;
    }
    if (const PoseUncertainty& u = q.pose_uncertainty;
        u.estimated && (u.centre_sd_mm > options.max_centre_error_mm || u.rotation_sd_deg > options.max_rotation_error_deg)) {
      // The expected error falls with the square root of the number of frames.
      const double ratio = std::max(u.centre_sd_mm / options.max_centre_error_mm,
                                    u.rotation_sd_deg / options.max_rotation_error_deg);
      q.pose_determined = false;
      report.reasons.push_back(StrCat(q.name, "'s pose is determined to about ", Rounded(u.centre_sd_mm, 2), " mm and ",
                                      Rounded(u.rotation_sd_deg, 3), " degrees (limits ", options.max_centre_error_mm,
                                      " mm, ", options.max_rotation_error_deg,
                                      " degrees): wave the wand about ", Rounded(ratio * ratio, 1),
                                      " times as long, through the views it shares with other cameras, near and far "
                                      "and across its whole image"));
      weak = true;
    }
    if (q.rms_px > options.max_rms_px) {
      report.reasons.push_back(StrCat(q.name, " reprojects at ", q.rms_px, " px RMS (limit ", options.max_rms_px,
                                      "): check its intrinsics and that it did not move during the wave"));
      weak = true;
    }
  }
  for (size_t i = 0; i < assembled.problem.points.size(); i += recording.markers_per_frame()) {
    result.frames.push_back(assembled.frame_of_point[i]);
    std::array<Vec3d, 2> ends{assembled.problem.points[i], Vec3d(0.0)};
    if (recording.markers_per_frame() == 2) ends[1] = assembled.problem.points[i + 1];
    result.ends.push_back(ends);
  }
  if (recording.markers_per_frame() == 2) {
    const WandMeasurement measured = MeasureWand(result.rig, recording, options.association);
    report.wand = LengthStats(measured.length_mm, recording.wand_length_mm);
    if (report.wand.rms_error_mm > options.max_wand_error_mm) {
      report.reasons.push_back(StrCat("the wand measures ", report.wand.mean_mm, " mm on average (RMS error ",
                                      report.wand.rms_error_mm, " mm): check wand_length_mm and the intrinsics"));
      weak = true;
    }
  } else {
    report.reasons.push_back("single marker: the scale is arbitrary until the reference frame (an L-frame) sets it");
  }
  return finish(weak ? CalibrationStatus::kWeak : CalibrationStatus::kGood);
}

}  // namespace

WandCalibrationResult CalibrateWand(const WandRecording& recording, const WandCalibrationOptions& options) {
  recording.Check();
  options.Check();
  std::vector<bool> to_refine = CamerasToRefine(recording, options);
  WandCalibrationResult result = CalibrateWandRefining(recording, options, to_refine);
  if (options.intrinsics != IntrinsicsMode::kAuto) return result;
  const bool any = std::find(to_refine.begin(), to_refine.end(), true) != to_refine.end();
  if (!result.ok && any) {
    // auto: the given intrinsics held instead, when that calibrates.
    WandCalibrationResult held = CalibrateWandRefining(recording, options, std::vector<bool>(to_refine.size(), false));
    if (!held.ok) return result;
    held.report.reasons.insert(held.report.reasons.begin(),
                               StrCat("the intrinsics were held as given: refining them failed (",
                                      result.report.reasons.empty() ? std::string("no reason") : result.report.reasons[0],
                                      "); check them, or calibrate them with a board (calibrate intrinsics)"));
    held.report.time_s += result.report.time_s;
    return held;
  }
  if (!result.ok) return result;
  // auto: intrinsics the wave does not determine are held as given instead (a single marker seen
  // by two cameras, a camera that sees the wand only in part of its image), and the calibration
  // is run again with them held.
  std::vector<std::string> held;
  for (size_t c = 0; c < to_refine.size(); ++c) {
    const CameraCalibrationQuality& q = result.report.cameras[c];
    if (!q.intrinsics_refined || q.intrinsics_determined) continue;
    to_refine[c] = false;
    held.push_back(StrCat(q.name, "'s intrinsics were held as given: this wave does not determine them (they would be "
                          "uncertain by ", q.uncertainty.corner_sd_px, " px in its image corners, limit ",
                          options.max_corner_sd_px,
                          "): wave the wand through the corners and edges of its view, near and far, or calibrate "
                          "its intrinsics with a board (calibrate intrinsics)"));
  }
  if (held.empty()) return result;
  const double first_time_s = result.report.time_s;
  result = CalibrateWandRefining(recording, options, to_refine);
  result.report.reasons.insert(result.report.reasons.begin(), held.begin(), held.end());
  result.report.time_s += first_time_s;
  return result;
}

}  // namespace irmocap
