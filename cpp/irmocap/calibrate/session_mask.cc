#include "irmocap/calibrate/session_mask.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "irmocap/source/replay_source.h"
#include "irmocap/util/check.h"

namespace irmocap {

Rig SessionMask::ApplyTo(const Rig& target) const {
  std::vector<Camera> cameras = target.cameras();
  for (size_t c = 0; c < rig.size(); ++c) {
    const auto index = target.IndexOf(rig[c].name);
    if (!index) {
      throw std::invalid_argument("the rig has no camera '" + rig[c].name + "' of the session; use the session's rig");
    }
    Camera& camera = cameras[*index];
    if (camera.model.width != rig[c].model.width || camera.model.height != rig[c].model.height) {
      throw std::invalid_argument("camera '" + rig[c].name + "' is " + std::to_string(camera.model.width) + " x " +
                                  std::to_string(camera.model.height) + " in the rig but its images are " +
                                  std::to_string(rig[c].model.width) + " x " + std::to_string(rig[c].model.height));
    }
    camera.mask = rig[c].mask;
  }
  return Rig(std::move(cameras));
}

SessionMask LearnSessionMask(const std::filesystem::path& folder, const StaticMaskOptions& options,
                             uint64_t min_empty_frames, const ProgressCallback& progress) {
  options.Check();
  if (!std::filesystem::is_regular_file(folder / "session.toml")) {
    IRMOCAP_THROW(FileError) << folder.string()
                             << " is not a recorded session (it has no session.toml): give the folder `irmocap record` "
                                "wrote while the volume was empty";
  }
  ReplaySource source(folder);
  source.Open();
  const Rig& rig = source.SessionRig();
  std::vector<StaticMaskLearner> learners;
  for (const Camera& camera : rig.cameras()) learners.emplace_back(camera.model.width, camera.model.height, options);
  std::vector<std::vector<uint64_t>> set_of_frame(rig.size());  // per camera: learner frame -> frame set
  const uint64_t total = source.FrameCount().value_or(0);
  uint64_t sets = 0;
  source.Start();
  while (true) {
    const auto set = source.WaitForFrameSet(std::chrono::seconds(10));
    if (!set) {
      if (source.Finished()) break;
      IRMOCAP_THROW(FileError) << folder.string() << ": no frame arrived for 10 s while reading the session";
    }
    for (size_t c = 0; c < set->frames.size() && c < rig.size(); ++c) {
      const Frame& f = set->frames[c];
      if (!f.valid) continue;
      if (f.image.width != rig[c].model.width || f.image.height != rig[c].model.height) {
        IRMOCAP_THROW(FileError) << folder.string() << ": camera '" << rig[c].name << "' delivered a "
                                 << f.image.width << " x " << f.image.height << " image; its rig entry says "
                                 << rig[c].model.width << " x " << rig[c].model.height;
      }
      learners[c].Add(f.image);
      set_of_frame[c].push_back(sets);
    }
    ++sets;
    if (progress) progress(sets, total);
  }
  source.Stop();
  source.Close();
  if (sets == 0) IRMOCAP_THROW(FileError) << folder.string() << ": the session holds no frames";

  SessionMask out;
  out.frames = sets;
  std::vector<uint8_t> empty(sets, 1);
  std::vector<Camera> cameras = rig.cameras();
  for (size_t c = 0; c < rig.size(); ++c) {
    StaticMaskResult result = learners[c].Finish();
    std::vector<uint8_t> seen(sets, 0);
    for (size_t f = 0; f < result.empty.size(); ++f) {
      seen[set_of_frame[c][f]] = 1;
      if (result.empty[f] == 0) empty[set_of_frame[c][f]] = 0;
    }
    for (uint64_t s = 0; s < sets; ++s)
      if (seen[s] == 0) empty[s] = 0;  // a camera's image missing: not known to be empty
    if (result.mask.size() > ImageMask::kMaxRects) {
      IRMOCAP_THROW(FileError) << folder.string() << ": camera '" << rig[c].name << "' has "
                               << result.static_regions << " static bright regions (" << result.mask.size()
                               << " rectangles, at most " << ImageMask::kMaxRects
                               << "): is the detector threshold below the sensor's noise?";
    }
    cameras[c].mask = result.mask;
    result.empty.clear();
    out.cameras.push_back(std::move(result));
  }
  out.empty_frames = static_cast<uint64_t>(std::count(empty.begin(), empty.end(), uint8_t{1}));
  if (out.empty_frames < min_empty_frames) {
    IRMOCAP_THROW(FileError) << folder.string() << ": only " << out.empty_frames << " of " << sets
                             << " frames show the empty volume (in the others bright spots move: markers); a mask "
                                "is learnt from at least "
                             << min_empty_frames
                             << ". Record a few seconds with nobody and nothing in the volume and run `irmocap "
                                "mask` on that recording";
  }
  out.rig = Rig(std::move(cameras));
  return out;
}

}  // namespace irmocap
