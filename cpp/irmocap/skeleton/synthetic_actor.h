#pragma once
// A synthetic actor in the thesis' suit (SYSTEM.md §1): a 4-marker cap, an 8-marker vest and one
// marker on every limb joint (elbow, wrist, knee, ankle, foot). It stands, waves or walks
// towards the cameras of ThesisRig (+X), so the fitter, the pipeline and the simulator can be
// checked against a known skeleton. World Z up; the actor's left is +Y when facing +X.
//
// Markers sit exactly on the limb joints, so the true joint of a limb is the true marker.
#include <string>
#include <vector>

#include "irmocap/geometry/rigid3.h"
#include "irmocap/skeleton/mocap_config.h"
#include "irmocap/skeleton/skeleton.h"
#include "irmocap/track/rigid_model.h"

namespace irmocap {

// kTPose: standing, arms out sideways (the initial pose that teaches the actor).
enum class ActorMotion : uint8_t { kStanding = 0, kWaving = 1, kWalking = 2, kTPose = 3 };

struct SyntheticActorOptions {
  Vec3d start_mm{-500.0, 0.0, 0.0};  // floor point below the vest origin at t = 0
  double walk_speed_mm_s = 700.0;    // along +X, towards the cameras
  double step_hz = 0.9;              // gait cycles per second
  double heading_deg = 0.0;          // 0: facing +X
};

// One instant: every marker with its label, and the true skeleton.
struct ActorFrame {
  std::vector<Vec3d> markers_mm;
  // "head/<marker>", "vest/<marker>" for model markers; H-Anim joint names for limb markers.
  std::vector<std::string> labels;
  Skeleton truth;              // every joint the suit shows directly (limbs, shoulders, hips)
  Rigid3 world_from_vest;
  Rigid3 world_from_head;
};

class SyntheticActor {
 public:
  explicit SyntheticActor(SyntheticActorOptions options = {});

  // The actor's cap ("head") and vest ("vest"), in their local frames, with marker names.
  std::vector<RigidModel> Models() const;
  // A .mocap for this actor: its marker distances, the model names, defaults otherwise.
  MocapConfig Config() const;
  // The pose at time `t_s` (seconds). Reuses `frame`'s storage.
  void Pose(ActorMotion motion, double t_s, ActorFrame* frame) const;

 private:
  SyntheticActorOptions options_;
};

}  // namespace irmocap
