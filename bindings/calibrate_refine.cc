// calibrate: a moved camera's pose re-estimated from an ordinary take (pose_refinement.h).
#include "common.h"
#include "irmocap/calibrate/pose_refinement.h"

namespace irmocap::bindings {

void BindPoseRefinement(py::module_& m) {
  m.def(
      "refine_camera_poses",
      [](const std::filesystem::path& session, const Rig& rig, const std::vector<std::string>& cameras,
         const py::object& progress) {
        PoseRefinementOptions options;
        options.cameras = cameras;
        ProgressCallback callback;
        if (!progress.is_none()) {
          callback = [progress](uint64_t done, uint64_t total) {
            py::gil_scoped_acquire acquire;
            progress(done, total);
          };
        }
        PoseRefinementResult result;
        {
          py::gil_scoped_release release;
          result = RefineCameraPoses(session, rig, options, callback);
        }
        py::list refined;
        for (const RefinedCamera& c : result.cameras) {
          py::dict d;
          d["name"] = c.name;
          d["moved_mm"] = c.moved_mm;
          d["turned_deg"] = c.turned_deg;
          d["observations"] = c.observations;
          d["rms_before_px"] = c.rms_before_px;
          d["rms_after_px"] = c.rms_after_px;
          refined.append(d);
        }
        py::dict out;
        out["rig"] = result.rig;
        out["cameras"] = refined;
        out["named_by_drift"] = result.named_by_drift;
        out["from_frame"] = result.from_frame;
        out["from_s"] = result.from_s;
        out["frames"] = result.frames;
        out["frames_used"] = result.frames_used;
        out["points"] = result.points;
        out["converged"] = result.adjustment.converged;
        out["rms_px"] = result.adjustment.final_rms_px;
        out["time_s"] = result.adjustment.time_s;
        return out;
      },
      py::arg("session"), py::arg("rig"), py::arg("cameras") = std::vector<std::string>{},
      py::arg("progress") = py::none(),
      "Re-estimate the pose of cameras that moved, from an ordinary take (no wand): the cameras that\n"
      "stayed hold the world and its scale. cameras: names to re-estimate; empty: those the drift stage\n"
      "names during the take (then only the frames after it are used). Returns {rig (the input rig with\n"
      "the new poses), cameras: [{name, moved_mm, turned_deg, observations, rms_before_px, rms_after_px}],\n"
      "named_by_drift, from_frame, from_s, frames, frames_used, points, converged, rms_px, time_s}.\n"
      "FileError / ValueError name what is wrong (rig and session cameras differ, no camera moved, ...).");
}

}  // namespace irmocap::bindings
