#pragma once
// The built-in stages as modules: detection (filter + blobs + undistortion) and 3D reconstruction.
#include <memory>
#include <vector>

#include "irmocap/detect/blob_detector.h"
#include "irmocap/detect/image_filter.h"
#include "irmocap/engine/module.h"
#include "irmocap/reconstruct/reconstructor.h"

namespace irmocap {

class DetectModule : public Module {
 public:
  DetectModule(BlobDetectorOptions options, bool use_filter = false, ImageFilterOptions filter = {});
  std::string Name() const override { return "detect"; }
  void Configure(const ModuleSetup& setup) override;
  void Process(FrameContext& frame) override;
  // Background learning for the filter (frames of the empty volume), per camera.
  void LearnBackground(size_t camera, const ImageView& image);

 private:
  BlobDetectorOptions options_;
  bool use_filter_;
  ImageFilterOptions filter_options_;
  const Rig* rig_ = nullptr;
  std::vector<BlobDetector> detectors_;
  std::vector<ImageFilter> filters_;
  std::vector<FrameBuffer> filtered_;
};

class ReconstructModule : public Module {
 public:
  explicit ReconstructModule(ReconstructorOptions options);
  std::string Name() const override { return "reconstruct"; }
  void Configure(const ModuleSetup& setup) override;
  void Process(FrameContext& frame) override;

 private:
  ReconstructorOptions options_;
  std::unique_ptr<Reconstructor> reconstructor_;
  std::vector<std::vector<Vec2d>> points_;
  std::vector<std::vector<uint32_t>> index_of_;
  std::vector<std::vector<Vec3d>> merged_;  // per camera: merged blobs (x, y, radius), ideal pixels
};

}  // namespace irmocap
