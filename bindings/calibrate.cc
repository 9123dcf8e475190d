// Python bindings of the calibrate layer's extrinsics: wand recordings, the simulator's wand
// sessions, wand calibration, reference frames, the accuracy check and the bundle adjuster.
#include "common.h"
#include "irmocap/calibrate/accuracy_check.h"
#include "irmocap/calibrate/bundle_adjustment.h"
#include "irmocap/calibrate/reference_frame.h"
#include "irmocap/calibrate/session_blobs.h"
#include "irmocap/calibrate/session_mask.h"
#include "irmocap/calibrate/wand_calibration.h"
#include "irmocap/calibrate/wand_simulation.h"
#include "irmocap/util/check.h"

namespace irmocap::bindings {

namespace {

// [frame][camera] -> (K, 2) arrays, as Python lists.
std::vector<std::vector<std::vector<Vec2d>>> BlobsArg(const py::object& blobs) {
  std::vector<std::vector<std::vector<Vec2d>>> out;
  for (const py::handle& frame : blobs) {
    std::vector<std::vector<Vec2d>> cameras;
    for (const py::handle& camera : frame) cameras.push_back(ToVec2(camera, "blobs[frame][camera]"));
    out.push_back(std::move(cameras));
  }
  return out;
}

py::list BlobsList(const WandRecording& r) {
  py::list frames;
  for (const WandFrame& f : r.frames) {
    py::list cameras;
    for (const auto& blobs : f.blobs_px) cameras.append(ToArray(blobs));
    frames.append(cameras);
  }
  return frames;
}

py::array_t<double> EndsArray(const std::vector<std::array<Vec3d, 2>>& ends, int count) {
  py::array_t<double> out({static_cast<py::ssize_t>(ends.size()), static_cast<py::ssize_t>(count), py::ssize_t{3}});
  auto a = out.mutable_unchecked<3>();
  for (size_t f = 0; f < ends.size(); ++f)
    for (int e = 0; e < count; ++e)
      for (int k = 0; k < 3; ++k) a(static_cast<py::ssize_t>(f), e, k) = ends[f][e][k];
  return out;
}

}  // namespace

void BindCalibrate(py::module_& m) {
  py::class_<WandRecording>(m, "WandRecording",
                            "2D marker centroids per camera and frame of a calibration wave: a two-marker wand of\n"
                            "known length (wand_length_mm > 0) or a single marker (0).")
      .def(py::init([](std::vector<std::string> camera_names, std::vector<CameraModel> intrinsics, const py::object& blobs,
                       double wand_length_mm) {
             WandRecording r;
             r.camera_names = std::move(camera_names);
             r.intrinsics = std::move(intrinsics);
             r.wand_length_mm = wand_length_mm;
             auto frames = BlobsArg(blobs);
             for (size_t f = 0; f < frames.size(); ++f) r.frames.push_back(WandFrame{f, std::move(frames[f])});
             r.Check();
             return r;
           }),
           py::arg("camera_names"), py::arg("intrinsics"), py::arg("blobs"), py::arg("wand_length_mm") = 0.0,
           "blobs[frame][camera]: an (K, 2) array of distorted pixel centroids (K = 2 for a wand, 1 for a marker).")
      .def_readonly("camera_names", &WandRecording::camera_names)
      .def_readonly("intrinsics", &WandRecording::intrinsics)
      .def_readonly("wand_length_mm", &WandRecording::wand_length_mm)
      .def_property_readonly("intrinsics_sources", [](const WandRecording& r) {
        std::vector<std::string> out;
        for (IntrinsicsSource s : r.intrinsics_sources) out.emplace_back(ToString(s));
        return out;
      }, "per camera 'board', 'wand' or '' (not recorded); empty when the recording does not say")
      .def_property_readonly("num_frames", [](const WandRecording& r) { return r.frames.size(); })
      .def_property_readonly("blobs", &BlobsList, "[frame][camera] -> (K, 2) pixel centroids")
      .def("__repr__", [](const WandRecording& r) {
        return StrCat("<WandRecording ", r.num_cameras(), " cameras, ", r.frames.size(), " frames, wand ",
                      r.wand_length_mm, " mm>");
      });

  // A Python progress callable, called with the GIL held from the releasing C++ loop.
  auto progress_arg = [](const py::object& progress) -> ProgressCallback {
    if (progress.is_none()) return {};
    return [progress](uint64_t done, uint64_t total) {
      py::gil_scoped_acquire acquire;
      progress(done, total);
    };
  };
  py::class_<SessionMask>(m, "SessionMask", "Each camera's static bright regions, learnt from a session of the empty volume.")
      .def_readonly("rig", &SessionMask::rig, "the session's rig, each camera with its mask")
      .def_readonly("cameras", &SessionMask::cameras, "per camera of `rig`: StaticMaskResult")
      .def_readonly("frames", &SessionMask::frames)
      .def_readonly("empty_frames", &SessionMask::empty_frames, "frames whose every blob lies in a masked region")
      .def("apply_to", &SessionMask::ApplyTo, py::arg("rig"),
           "`rig` with these masks, matched by camera name (ValueError for a missing camera or another image size)");
  py::class_<RigMaskLearner>(m, "RigMaskLearner", "Learns every camera's mask from frame sets of the empty volume (the studio's mask step).")
      .def(py::init<Rig, StaticMaskOptions>(), py::arg("rig"), py::arg("options") = StaticMaskOptions{})
      .def(
          "add",
          [](RigMaskLearner& learner, const py::list& images) {
            std::vector<py::array_t<uint8_t, py::array::c_style | py::array::forcecast>> arrays;
            std::vector<ImageView> views;
            for (const py::handle& item : images) {
              if (item.is_none()) {
                views.emplace_back();
                continue;
              }
              auto array = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>::ensure(item);
              if (!array || array.ndim() != 2) throw py::value_error("each image must be a 2-D uint8 array or None");
              views.push_back(ImageView{array.data(), static_cast<int>(array.shape(1)), static_cast<int>(array.shape(0)),
                                        static_cast<int>(array.shape(1))});
              arrays.push_back(std::move(array));
            }
            py::gil_scoped_release release;
            learner.Add(views);
          },
          py::arg("images"), "One frame set: a (H, W) uint8 image per rig camera (None: the camera delivered none).")
      .def_property_readonly("frames", &RigMaskLearner::frames)
      .def("finish", &RigMaskLearner::Finish, py::arg("min_empty_frames") = 25, py::call_guard<py::gil_scoped_release>(),
           "SessionMask; ValueError when fewer than min_empty_frames frame sets show the empty volume.");
  m.def(
      "learn_session_mask",
      [progress_arg](const std::filesystem::path& folder, const std::optional<StaticMaskOptions>& options,
                     uint64_t min_empty_frames, const py::object& progress) {
        const ProgressCallback callback = progress_arg(progress);
        py::gil_scoped_release release;
        return LearnSessionMask(folder, options.value_or(StaticMaskOptions{}), min_empty_frames, callback);
      },
      py::arg("folder"), py::arg("options") = py::none(), py::arg("min_empty_frames") = 25, py::arg("progress") = py::none(),
      "Learn every camera's static reflections from a recorded session of the empty volume. FileError when the\n"
      "folder is not a session, holds no frames, or fewer than min_empty_frames frames show the empty volume.");
  m.def(
      "detect_session_blobs",
      [progress_arg](const std::filesystem::path& folder, const std::optional<BlobDetectorOptions>& detector,
                     const py::object& progress) {
        const ProgressCallback callback = progress_arg(progress);
        SessionBlobs blobs;
        {
          py::gil_scoped_release release;
          blobs = DetectSessionBlobs(folder, detector.value_or(BlobDetectorOptions{}), callback);
        }
        py::list frames;
        for (const auto& frame : blobs.blobs_px) {
          py::list cameras;
          for (const auto& b : frame) cameras.append(ToArray(b));
          frames.append(cameras);
        }
        return py::make_tuple(blobs.camera_names, blobs.intrinsics, frames);
      },
      py::arg("folder"), py::arg("detector") = py::none(), py::arg("progress") = py::none(),
      "Every frame of a recorded session through the blob detector: (camera_names, intrinsics,\n"
      "blobs[frame][camera] (K, 2)). Merged blobs are left out. progress(done, total) after each frame.");
  m.def(
      "read_wand_session",
      [progress_arg](const std::filesystem::path& folder, double wand_length_mm,
                     const std::optional<BlobDetectorOptions>& detector, const py::object& progress) {
        const ProgressCallback callback = progress_arg(progress);
        py::gil_scoped_release release;
        return WandRecordingFromBlobs(DetectSessionBlobs(folder, detector.value_or(BlobDetectorOptions{}), callback),
                                      wand_length_mm);
      },
      py::arg("folder"), py::arg("wand_length_mm"), py::arg("detector") = py::none(), py::arg("progress") = py::none(),
      "A recorded calibration wave as a WandRecording (names and intrinsics from the session's rig.toml;\n"
      "its poses are not used). wand_length_mm = 0 for a single marker.");

  m.def(
      "simulate_wand_session",
      [](const Rig& rig, int num_frames, double wand_length_mm, const py::object& volume_center_mm,
         const py::object& volume_half_size_mm, double noise_px, double drop_probability, int restricted_camera,
         std::array<double, 4> restricted_region, uint64_t seed) {
        WandSimulationOptions o;
        o.num_frames = num_frames;
        o.wand_length_mm = wand_length_mm;
        o.volume_center_mm = ToVec3Single(volume_center_mm, "volume_center_mm");
        o.volume_half_size_mm = ToVec3Single(volume_half_size_mm, "volume_half_size_mm");
        o.noise_px = noise_px;
        o.drop_probability = drop_probability;
        o.restricted_camera = restricted_camera;
        for (int k = 0; k < 4; ++k) o.restricted_region[k] = restricted_region[k];
        o.seed = seed;
        const SimulatedWandSession s = SimulateWandSession(rig, o);
        const int ends = o.wand_length_mm > 0 ? 2 : 1;
        std::vector<std::array<Vec3d, 2>> truth;
        for (const auto& f : s.markers_in_world) truth.push_back({f[0], ends == 2 ? f[1] : f[0]});
        return py::make_tuple(s.recording, EndsArray(truth, ends));
      },
      py::arg("rig"), py::kw_only(), py::arg("num_frames") = 300, py::arg("wand_length_mm") = 500.0,
      py::arg("volume_center_mm") = std::array<double, 3>{0.0, 0.0, 1000.0},
      py::arg("volume_half_size_mm") = std::array<double, 3>{700.0, 700.0, 700.0}, py::arg("noise_px") = 0.1,
      py::arg("drop_probability") = 0.0, py::arg("restricted_camera") = -1,
      py::arg("restricted_region") = std::array<double, 4>{0.0, 0.0, 1.0, 1.0}, py::arg("seed") = 1,
      "A wand (or single marker) waved through the volume, seen by `rig` with Gaussian centroid noise of\n"
      "noise_px per axis. Returns (WandRecording, truth (F, ends, 3) mm). restricted_camera sees markers only\n"
      "inside restricted_region = (x0, y0, x1, y1) fractions of its image.");

  py::class_<WandLengthStats>(m, "WandLengthStats", "The wand's measured length over the frames (mm).")
      .def_readonly("frames", &WandLengthStats::frames)
      .def_readonly("mean_mm", &WandLengthStats::mean_mm)
      .def_readonly("sd_mm", &WandLengthStats::sd_mm)
      .def_readonly("rms_error_mm", &WandLengthStats::rms_error_mm)
      .def_readonly("max_error_mm", &WandLengthStats::max_error_mm);

  py::class_<BundleAdjustmentSummary>(m, "BundleAdjustmentSummary")
      .def_readonly("converged", &BundleAdjustmentSummary::converged)
      .def_readonly("iterations", &BundleAdjustmentSummary::iterations)
      .def_readonly("initial_rms_px", &BundleAdjustmentSummary::initial_rms_px)
      .def_readonly("final_rms_px", &BundleAdjustmentSummary::final_rms_px)
      .def_readonly("time_s", &BundleAdjustmentSummary::time_s)
      .def_readonly("message", &BundleAdjustmentSummary::message);

  py::class_<IntrinsicsUncertainty>(m, "IntrinsicsUncertainty",
                                    "How well a wand calibration determined one camera's intrinsics: standard\n"
                                    "deviations (inf: not determined by the data) and, in pixels, at the image corners.")
      .def_readonly("refined", &IntrinsicsUncertainty::refined)
      .def_readonly("aspect_refined", &IntrinsicsUncertainty::aspect_refined)
      .def_readonly("focal_sd_px", &IntrinsicsUncertainty::focal_sd_px)
      .def_readonly("fy_sd_px", &IntrinsicsUncertainty::fy_sd_px)
      .def_readonly("cx_sd_px", &IntrinsicsUncertainty::cx_sd_px)
      .def_readonly("cy_sd_px", &IntrinsicsUncertainty::cy_sd_px)
      .def_readonly("k1_sd", &IntrinsicsUncertainty::k1_sd)
      .def_readonly("k2_sd", &IntrinsicsUncertainty::k2_sd)
      .def_readonly("corner_sd_px", &IntrinsicsUncertainty::corner_sd_px);

  py::class_<PoseUncertainty>(m, "PoseUncertainty",
                              "How well a wand calibration determined one camera's pose, jointly with every other\n"
                              "camera's: the expected error of its centre and rotation relative to the rig as a whole.")
      .def_readonly("estimated", &PoseUncertainty::estimated)
      .def_readonly("centre_sd_mm", &PoseUncertainty::centre_sd_mm)
      .def_readonly("rotation_sd_deg", &PoseUncertainty::rotation_sd_deg)
      .def_readonly("focal_sd_percent", &PoseUncertainty::focal_sd_percent);

  py::class_<CameraCalibrationQuality>(m, "CameraCalibrationQuality")
      .def_readonly("name", &CameraCalibrationQuality::name)
      .def_readonly("frames_seen", &CameraCalibrationQuality::frames_seen)
      .def_readonly("observations", &CameraCalibrationQuality::observations)
      .def_readonly("outliers", &CameraCalibrationQuality::outliers)
      .def_readonly("rms_px", &CameraCalibrationQuality::rms_px)
      .def_readonly("coverage", &CameraCalibrationQuality::coverage, "observations per image third, row-major")
      .def_readonly("coverage_fraction", &CameraCalibrationQuality::coverage_fraction)
      .def_readonly("intrinsics_refined", &CameraCalibrationQuality::intrinsics_refined)
      .def_property_readonly("intrinsics_source",
                             [](const CameraCalibrationQuality& q) { return std::string(ToString(q.intrinsics_source)); })
      .def_readonly("intrinsics_before", &CameraCalibrationQuality::intrinsics_before)
      .def_readonly("intrinsics_after", &CameraCalibrationQuality::intrinsics_after)
      .def_readonly("uncertainty", &CameraCalibrationQuality::uncertainty)
      .def_readonly("intrinsics_determined", &CameraCalibrationQuality::intrinsics_determined)
      .def_readonly("pose_uncertainty", &CameraCalibrationQuality::pose_uncertainty)
      .def_readonly("pose_determined", &CameraCalibrationQuality::pose_determined);

  // A coverage region counts as covered from this many used observations on (the report's
  // coverage_fraction and image; the studio wizard's live count).
  m.attr("COVERED_REGION_MIN_SAMPLES") = kCoveredRegionMinSamples;

  py::class_<CalibrationReport>(m, "CalibrationReport",
                                "Per-camera quality, the wand's length and the reasons (in words) a calibration is\n"
                                "weak or failed.")
      .def_property_readonly("status", [](const CalibrationReport& r) { return std::string(ToString(r.status)); })
      .def_readonly("reasons", &CalibrationReport::reasons)
      .def_readonly("cameras", &CalibrationReport::cameras)
      .def_readonly("wand_length_mm", &CalibrationReport::wand_length_mm)
      .def_readonly("wand", &CalibrationReport::wand)
      .def_readonly("frames_total", &CalibrationReport::frames_total)
      .def_readonly("frames_used", &CalibrationReport::frames_used)
      .def_readonly("frames_ambiguous", &CalibrationReport::frames_ambiguous)
      .def_readonly("frames_poor", &CalibrationReport::frames_poor)
      .def_readonly("adjustment", &CalibrationReport::adjustment)
      .def_readonly("time_s", &CalibrationReport::time_s)
      .def("to_json", &CalibrationReport::ToJson)
      .def("coverage_png", [](const CalibrationReport& r) {
        const std::vector<uint8_t> png = r.CoveragePng();
        return py::bytes(reinterpret_cast<const char*>(png.data()), png.size());
      })
      .def("save", &CalibrationReport::Save, py::arg("rig_path"),
           "Writes <rig>.report.json and <rig>.coverage.png beside rig_path (atomic).");

  py::class_<WandCalibrationOptions>(m, "WandCalibrationOptions")
      .def(py::init<>())
      .def_readwrite("outlier_threshold_px", &WandCalibrationOptions::outlier_threshold_px)
      .def_readwrite("min_frames_per_camera", &WandCalibrationOptions::min_frames_per_camera)
      .def_readwrite("min_coverage_regions", &WandCalibrationOptions::min_coverage_regions)
      .def_readwrite("max_rms_px", &WandCalibrationOptions::max_rms_px)
      .def_readwrite("max_wand_error_mm", &WandCalibrationOptions::max_wand_error_mm)
      .def_readwrite("max_corner_sd_px", &WandCalibrationOptions::max_corner_sd_px)
      .def_readwrite("max_centre_error_mm", &WandCalibrationOptions::max_centre_error_mm)
      .def_readwrite("max_rotation_error_deg", &WandCalibrationOptions::max_rotation_error_deg)
      .def_property(
          "intrinsics", [](const WandCalibrationOptions& o) { return std::string(ToString(o.intrinsics)); },
          [](WandCalibrationOptions& o, const std::string& mode) {
            if (mode == "fixed") {
              o.intrinsics = IntrinsicsMode::kFixed;
            } else if (mode == "refine") {
              o.intrinsics = IntrinsicsMode::kRefine;
            } else if (mode == "auto") {
              o.intrinsics = IntrinsicsMode::kAuto;
            } else {
              throw std::invalid_argument("intrinsics must be 'fixed', 'refine' or 'auto', got '" + mode + "'");
            }
          },
          "'fixed' (held as given), 'refine' (every camera's focal length, principal point, k1, k2) or 'auto'\n"
          "(the cameras whose intrinsics did not come from `calibrate intrinsics`)")
      .def_property(
          "refine_intrinsics", [](const WandCalibrationOptions& o) { return o.adjustment.refine_intrinsics; },
          [](WandCalibrationOptions& o, bool v) { o.adjustment.refine_intrinsics = v; })
      .def_property(
          "huber_px", [](const WandCalibrationOptions& o) { return o.adjustment.huber_px; },
          [](WandCalibrationOptions& o, double v) { o.adjustment.huber_px = v; })
      .def_property(
          "length_weight_px_per_mm", [](const WandCalibrationOptions& o) { return o.adjustment.length_weight_px_per_mm; },
          [](WandCalibrationOptions& o, double v) { o.adjustment.length_weight_px_per_mm = v; });

  py::class_<WandCalibrationResult>(m, "WandCalibrationResult")
      .def_readonly("ok", &WandCalibrationResult::ok)
      .def_readonly("rig", &WandCalibrationResult::rig, "in the frame of camera `reference`")
      .def_readonly("reference", &WandCalibrationResult::reference)
      .def_readonly("report", &WandCalibrationResult::report)
      .def_readonly("frames", &WandCalibrationResult::frames)
      .def_property_readonly("ends", [](const WandCalibrationResult& r) { return EndsArray(r.ends, 2); });

  m.def(
      "calibrate_wand",
      [](const WandRecording& recording, const std::optional<WandCalibrationOptions>& options) {
        py::gil_scoped_release release;
        return CalibrateWand(recording, options.value_or(WandCalibrationOptions{}));
      },
      py::arg("recording"), py::arg("options") = py::none(),
      "Extrinsic calibration from a waved wand or marker: deterministic initialization, robust bundle\n"
      "adjustment, a quality report with reasons. The same recording gives the same rig, bit for bit.");

  py::class_<LFrameSpec>(m, "LFrameSpec", "A right-angle L-frame: X leg, Y leg (they must differ), marker height.")
      .def(py::init([](double x_leg_mm, double y_leg_mm, double marker_height_mm, double leg_tolerance_mm) {
             LFrameSpec s{x_leg_mm, y_leg_mm, marker_height_mm, leg_tolerance_mm};
             s.Check();
             return s;
           }),
           py::arg("x_leg_mm") = 500.0, py::arg("y_leg_mm") = 300.0, py::arg("marker_height_mm") = 0.0,
           py::arg("leg_tolerance_mm") = 10.0)
      .def_readwrite("x_leg_mm", &LFrameSpec::x_leg_mm)
      .def_readwrite("y_leg_mm", &LFrameSpec::y_leg_mm)
      .def_readwrite("marker_height_mm", &LFrameSpec::marker_height_mm)
      .def_readwrite("leg_tolerance_mm", &LFrameSpec::leg_tolerance_mm);

  m.def(
      "lframe_markers",
      [](const LFrameSpec& spec, const py::object& rotation, const py::object& translation) {
        Rigid3 pose;
        if (!rotation.is_none()) pose.rotation = ArrayToMat(rotation);
        if (!translation.is_none()) pose.translation = ToVec3Single(translation, "translation");
        return ToArray(LFrameMarkers(spec, pose));
      },
      py::arg("spec"), py::arg("rotation") = py::none(), py::arg("translation") = py::none(),
      "The L-frame's three marker centres (origin, X end, Y end) placed with world_from_lframe.");

  py::class_<ReferenceFrameResult>(m, "ReferenceFrameResult")
      .def_readonly("ok", &ReferenceFrameResult::ok)
      .def_property_readonly("world_from_rig", [](const ReferenceFrameResult& r) { return PoseTuple(r.world_from_rig); })
      .def_readonly("scale", &ReferenceFrameResult::scale)
      .def_readonly("reasons", &ReferenceFrameResult::reasons)
      .def_readonly("x_leg_mm", &ReferenceFrameResult::x_leg_mm)
      .def_readonly("y_leg_mm", &ReferenceFrameResult::y_leg_mm)
      .def_readonly("corner_angle_deg", &ReferenceFrameResult::corner_angle_deg)
      .def("apply", [](const ReferenceFrameResult& r, const Rig& rig) {
        if (!r.ok) throw py::value_error("this reference frame failed: " + (r.reasons.empty() ? "" : r.reasons[0]));
        return TransformRig(rig, r.world_from_rig, r.scale);
      }, py::arg("rig"), "The rig moved into the reference frame.");

  m.def(
      "reference_from_lframe",
      [](const Rig& rig, const py::object& blobs, const LFrameSpec& spec, bool estimate_scale) {
        const auto frames = BlobsArg(blobs);
        py::gil_scoped_release release;
        return ReferenceFromLFrameObservations(rig, frames, spec, estimate_scale);
      },
      py::arg("rig"), py::arg("blobs"), py::arg("spec") = LFrameSpec{}, py::arg("estimate_scale") = false,
      "The room frame from a still L-frame: blobs[frame][camera] are (3, 2) pixel centroids.");

  m.def(
      "reference_from_four_points",
      [](const py::object& origin, const py::object& on_x, const py::object& on_y, const py::object& above,
         double origin_height_mm) {
        return ReferenceFromFourPoints(ToVec3Single(origin, "origin"), ToVec3Single(on_x, "on_x"),
                                       ToVec3Single(on_y, "on_y"), ToVec3Single(above, "above"), origin_height_mm);
      },
      py::arg("origin"), py::arg("on_x"), py::arg("on_y"), py::arg("above"), py::arg("origin_height_mm") = 0.0,
      "The room frame from one marker shown at four points (rig frame, mm).");

  py::class_<AccuracyRegion>(m, "AccuracyRegion")
      .def_readonly("name", &AccuracyRegion::name)
      .def_readonly("length", &AccuracyRegion::length);
  py::class_<CameraAccuracy>(m, "CameraAccuracy")
      .def_readonly("name", &CameraAccuracy::name)
      .def_readonly("observations", &CameraAccuracy::observations)
      .def_readonly("rms_px", &CameraAccuracy::rms_px);
  py::class_<AccuracyReport>(m, "AccuracyReport")
      .def_readonly("drifted", &AccuracyReport::drifted)
      .def_readonly("overall", &AccuracyReport::overall)
      .def_readonly("regions", &AccuracyReport::regions)
      .def_readonly("cameras", &AccuracyReport::cameras)
      .def_readonly("reasons", &AccuracyReport::reasons)
      .def("to_json", &AccuracyReport::ToJson);
  m.def(
      "check_wand_accuracy",
      [](const Rig& rig, const WandRecording& recording, double max_rms_error_mm, double max_mean_error_mm,
         double max_camera_rms_px) {
        AccuracyCheckOptions o;
        o.max_rms_error_mm = max_rms_error_mm;
        o.max_mean_error_mm = max_mean_error_mm;
        o.max_camera_rms_px = max_camera_rms_px;
        py::gil_scoped_release release;
        return CheckWandAccuracy(rig, recording, o);
      },
      py::arg("rig"), py::arg("recording"), py::kw_only(), py::arg("max_rms_error_mm") = 1.0,
      py::arg("max_mean_error_mm") = 0.5, py::arg("max_camera_rms_px") = 0.5,
      "Measures a wand with an existing rig: length error by volume octant, per-camera reprojection, drift.");

  m.def(
      "bundle_adjust",
      [](std::vector<Camera> cameras, const py::object& points_mm, const py::array_t<int64_t>& camera_of,
         const py::array_t<int64_t>& point_of, const py::object& pixels, const py::object& lengths, int fixed_camera,
         bool refine_intrinsics, double huber_px, int max_iterations) {
        BundleProblem problem;
        problem.cameras = std::move(cameras);
        problem.points = ToVec3(points_mm, "points_mm");
        const std::vector<Vec2d> px = ToVec2(pixels, "pixels");
        if (camera_of.size() != static_cast<py::ssize_t>(px.size()) || point_of.size() != camera_of.size())
          throw py::value_error("camera_of, point_of and pixels must have one entry per observation");
        auto ci = camera_of.unchecked<1>();
        auto pi = point_of.unchecked<1>();
        for (size_t i = 0; i < px.size(); ++i)
          problem.observations.push_back({static_cast<uint32_t>(ci(static_cast<py::ssize_t>(i))),
                                          static_cast<uint32_t>(pi(static_cast<py::ssize_t>(i))), px[i]});
        if (!lengths.is_none()) {
          const std::vector<Vec3d> l = ToVec3(lengths, "lengths (point_a, point_b, length_mm)");
          for (const Vec3d& row : l)
            problem.lengths.push_back({static_cast<uint32_t>(row.x), static_cast<uint32_t>(row.y), row.z});
        }
        BundleAdjustmentOptions o;
        o.fixed_camera = fixed_camera;
        o.refine_intrinsics = refine_intrinsics;
        o.huber_px = huber_px;
        o.max_iterations = max_iterations;
        BundleAdjustmentSummary summary;
        {
          py::gil_scoped_release release;
          summary = BundleAdjust(problem, o);
        }
        return py::make_tuple(problem.cameras, ToArray(problem.points), summary);
      },
      py::arg("cameras"), py::arg("points_mm"), py::arg("camera_of"), py::arg("point_of"), py::arg("pixels"),
      py::arg("lengths") = py::none(), py::kw_only(), py::arg("fixed_camera") = 0, py::arg("refine_intrinsics") = false,
      py::arg("huber_px") = 1.0, py::arg("max_iterations") = 100,
      "Ceres bundle adjustment of camera poses and points from observations (camera_of[i], point_of[i],\n"
      "pixels[i]) with optional wand lengths (K, 3) = (point_a, point_b, length_mm). Returns\n"
      "(cameras, points (N, 3), BundleAdjustmentSummary). refine_intrinsics: also every camera's focal length\n"
      "(fy/fx held), principal point (weak prior towards its start, bounded to the middle of the image), k1, k2.");
}

}  // namespace irmocap::bindings
