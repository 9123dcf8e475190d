#pragma once
// FrameContext: the one object per frame set that flows through the pipeline (ARCHITECTURE.md).
// Contexts come from a pool and are reused; vectors keep their capacity between frames.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "irmocap/camera/rig.h"
#include "irmocap/detect/marker2d.h"
#include "irmocap/reconstruct/reconstructor.h"
#include "irmocap/skeleton/skeleton_fitter.h"
#include "irmocap/source/frame.h"
#include "irmocap/track/rigid_model.h"

namespace irmocap {

enum class EventKind : uint8_t {
  kCameraDropped = 0,  // a camera delivered no image for this frame set
  kModuleError = 1,    // a module threw; the frame went on without its result
  kWarning = 2,
  kCameraDrift = 3,   // a camera moved during the take (the "drift" stage names it; camera -1: a 2-camera rig)
};

struct Event {
  EventKind kind = EventKind::kWarning;
  int camera = -1;  // camera index, or -1
  std::string message;
};

struct FrameContext {
  uint64_t index = 0;
  std::vector<int64_t> timestamps_ns;  // mid-exposure time per camera
  std::shared_ptr<const FrameSet> frames;  // the images (keeps the pooled buffers alive)
  const Rig* rig = nullptr;
  std::vector<std::vector<Marker2D>> markers2d;  // per camera
  Reconstruction reconstruction;                  // 3D markers (confirmed and ghost candidates)
  // Rigid models (the "track" or "mocap" stage), in the order of *model_definitions; points are
  // indices into reconstruction.markers. Empty when the session has no models. Several actors:
  // every actor's models ("<actor>:<model>"), then the props (on markers no actor took).
  std::vector<ModelMatch> models;
  const std::vector<RigidModel>* model_definitions = nullptr;
  // Indices of the 3D markers no model claims (the limb search's candidates).
  std::vector<int32_t> free_markers;
  // The skeleton (the "mocap" stage); has_skeleton is false without an actor configuration.
  // With several actors (SessionOptions::actors) this is the first actor's.
  bool has_skeleton = false;
  SkeletonFit skeleton;
  // Several actors (SessionOptions::actors): every actor's fit, in the order of *actor_names
  // (the declared order); point indices refer to reconstruction.markers, and no point is in two
  // actors' fits. Empty (actor_names null) in a session of one actor given by `mocap`.
  std::vector<SkeletonFit> skeletons;
  const std::vector<std::string>* actor_names = nullptr;
  std::vector<int64_t> module_ns;                 // per pipeline module, same order as Pipeline::ModuleNames()
  const std::vector<std::string>* module_names = nullptr;
  int64_t pipeline_ns = 0;       // all modules
  int64_t delivered_host_ns = 0; // when the source handed the frame set over (steady clock)
  int64_t processed_host_ns = 0; // when the pipeline finished it
  std::vector<Event> events;

  size_t NumCameras() const { return timestamps_ns.size(); }
  ImageView Image(size_t camera) const {
    return frames && camera < frames->frames.size() ? frames->frames[camera].image : ImageView{};
  }
  // The camera delivered for this set: an image, or a camera node's blobs (source/frame.h).
  bool Delivered(size_t camera) const {
    return !Image(camera).empty() || (frames && camera < frames->frames.size() && frames->frames[camera].markers2d);
  }
  void Reset(size_t num_cameras, size_t num_modules);
};

}  // namespace irmocap
