#include "irmocap/calibrate/session_mask.h"

#include <algorithm>
#include <stdexcept>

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

RigMaskLearner::RigMaskLearner(Rig rig, StaticMaskOptions options) : rig_(std::move(rig)) {
  options.Check();
  for (const Camera& camera : rig_.cameras()) learners_.emplace_back(camera.model.width, camera.model.height, options);
  set_of_frame_.resize(rig_.size());
}

void RigMaskLearner::Add(const std::vector<ImageView>& images) {
  for (size_t c = 0; c < images.size() && c < rig_.size(); ++c) {
    const ImageView& image = images[c];
    if (image.empty()) continue;
    if (image.width != rig_[c].model.width || image.height != rig_[c].model.height) {
      throw std::invalid_argument("camera '" + rig_[c].name + "' delivered a " + std::to_string(image.width) + " x " +
                                  std::to_string(image.height) + " image; its rig entry says " +
                                  std::to_string(rig_[c].model.width) + " x " + std::to_string(rig_[c].model.height));
    }
    learners_[c].Add(image);
    set_of_frame_[c].push_back(sets_);
  }
  ++sets_;
}

SessionMask RigMaskLearner::Finish(uint64_t min_empty_frames) const {
  if (sets_ == 0) throw std::invalid_argument("no frames: nothing to learn a mask from");
  SessionMask out;
  out.frames = sets_;
  std::vector<uint8_t> empty(sets_, 1);
  std::vector<Camera> cameras = rig_.cameras();
  for (size_t c = 0; c < rig_.size(); ++c) {
    StaticMaskResult result = learners_[c].Finish();
    std::vector<uint8_t> seen(sets_, 0);
    for (size_t f = 0; f < result.empty.size(); ++f) {
      seen[set_of_frame_[c][f]] = 1;
      if (result.empty[f] == 0) empty[set_of_frame_[c][f]] = 0;
    }
    for (uint64_t s = 0; s < sets_; ++s)
      if (seen[s] == 0) empty[s] = 0;  // a camera's image missing: not known to be empty
    if (result.mask.size() > ImageMask::kMaxRects) {
      throw std::invalid_argument("camera '" + rig_[c].name + "' has " + std::to_string(result.static_regions) +
                                  " static bright regions (" + std::to_string(result.mask.size()) +
                                  " rectangles, at most " + std::to_string(ImageMask::kMaxRects) +
                                  "): is the detector threshold below the sensor's noise?");
    }
    cameras[c].mask = result.mask;
    result.empty.clear();
    out.cameras.push_back(std::move(result));
  }
  out.empty_frames = static_cast<uint64_t>(std::count(empty.begin(), empty.end(), uint8_t{1}));
  if (out.empty_frames < min_empty_frames) {
    throw std::invalid_argument(
        "only " + std::to_string(out.empty_frames) + " of " + std::to_string(sets_) +
        " frames show the empty volume (in the others bright spots move: markers); a mask is learnt from at least " +
        std::to_string(min_empty_frames) +
        ". Record a few seconds with nobody and nothing in the volume and learn the mask from that recording");
  }
  out.rig = Rig(std::move(cameras));
  return out;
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
  RigMaskLearner learner(source.SessionRig(), options);
  std::vector<ImageView> images;
  source.Start();
  ForEachFrameSet(source, folder, [&](const FrameSet& set) {
    images.assign(set.frames.size(), ImageView{});
    for (size_t c = 0; c < set.frames.size(); ++c)
      if (set.frames[c].valid) images[c] = set.frames[c].image;
    try {
      learner.Add(images);
    } catch (const std::invalid_argument& e) {
      IRMOCAP_THROW(FileError) << folder.string() << ": " << e.what();
    }
  }, progress);
  source.Stop();
  source.Close();
  if (learner.frames() == 0) IRMOCAP_THROW(FileError) << folder.string() << ": the session holds no frames";
  try {
    return learner.Finish(min_empty_frames);
  } catch (const std::invalid_argument& e) {
    IRMOCAP_THROW(FileError) << folder.string() << ": " << e.what();
  }
}

}  // namespace irmocap
