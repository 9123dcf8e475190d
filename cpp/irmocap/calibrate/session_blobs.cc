#include "irmocap/calibrate/session_blobs.h"

#include <chrono>

#include "irmocap/source/replay_source.h"
#include "irmocap/util/check.h"

namespace irmocap {

void ForEachFrameSet(ReplaySource& source, const std::filesystem::path& folder,
                     const std::function<void(const FrameSet&)>& on_set, const ProgressCallback& progress) {
  const uint64_t total = source.FrameCount().value_or(0);
  uint64_t done = 0;
  while (true) {
    const auto set = source.WaitForFrameSet(std::chrono::seconds(10));
    if (!set) {
      if (source.Finished()) break;
      IRMOCAP_THROW(FileError) << folder.string() << ": no frame arrived for 10 s while reading the session";
    }
    on_set(*set);
    if (progress) progress(++done, total);
  }
}

SessionBlobs DetectSessionBlobs(const std::filesystem::path& folder, const BlobDetectorOptions& detector_options,
                                const ProgressCallback& progress) {
  ReplaySource source(folder);
  source.Open();
  const Rig& rig = source.SessionRig();
  SessionBlobs out;
  for (const Camera& camera : rig.cameras()) {
    out.camera_names.push_back(camera.name);
    out.intrinsics.push_back(camera.model);
    out.intrinsics_sources.push_back(camera.intrinsics_source);
  }
  const uint64_t total = source.FrameCount().value_or(0);
  out.blobs_px.reserve(total);
  std::vector<BlobDetector> detectors(rig.size(), BlobDetector(detector_options));
  for (size_t c = 0; c < rig.size(); ++c) detectors[c].set_mask(rig[c].mask);  // static reflections
  std::vector<Marker2D> markers;
  source.Start();
  ForEachFrameSet(source, folder, [&](const FrameSet& set) {
    std::vector<std::vector<Vec2d>> frame(rig.size());
    for (size_t c = 0; c < set.frames.size() && c < rig.size(); ++c) {
      const Frame& f = set.frames[c];
      if (!f.valid) continue;
      detectors[c].Detect(f.image, &rig[c].model, &markers);
      for (const Marker2D& m : markers)
        if (!m.merged) frame[c].push_back(m.pixel);
    }
    out.blobs_px.push_back(std::move(frame));
  }, progress);
  source.Stop();
  source.Close();
  return out;
}

WandRecording WandRecordingFromBlobs(SessionBlobs blobs, double wand_length_mm) {
  WandRecording recording;
  recording.camera_names = std::move(blobs.camera_names);
  recording.intrinsics = std::move(blobs.intrinsics);
  recording.intrinsics_sources = std::move(blobs.intrinsics_sources);
  recording.wand_length_mm = wand_length_mm;
  for (size_t f = 0; f < blobs.blobs_px.size(); ++f)
    recording.frames.push_back(WandFrame{f, std::move(blobs.blobs_px[f])});
  recording.Check();
  return recording;
}

}  // namespace irmocap
