#pragma once
// Shared by the several-actor tests (MultiActorFitter, Session with actors): a second actor in the
// thesis' suit with one cap marker and one vest marker placed differently from the first's (two
// people's suits are never laid out alike), so a first frame can tell them apart.
#include <vector>

#include "irmocap/skeleton/synthetic_actor.h"
#include "irmocap/track/rigid_model.h"

namespace irmocap::testing {

inline constexpr Vec3d kVestBackShift{0.0, 0.0, -45.0};    // vest marker "back" (6), body frame
inline constexpr Vec3d kCapBackLeftShift{0.0, 0.0, -35.0};  // cap marker "back_left" (2), head frame

// The second actor's models: `actor`'s with the two markers moved.
inline std::vector<RigidModel> ModelsOfSecondSuit(const SyntheticActor& actor) {
  std::vector<RigidModel> models = actor.Models();
  models[0].markers_mm[2] += kCapBackLeftShift;
  models[1].markers_mm[6] += kVestBackShift;
  return models;
}

// Moves the two markers of a frame posed with the first suit to where the second suit has them.
inline void WearSecondSuit(ActorFrame* frame) {
  for (size_t i = 0; i < frame->labels.size(); ++i) {
    if (frame->labels[i] == "vest/back")
      frame->markers_mm[i] = frame->world_from_vest * (frame->world_from_vest.Inverse() * frame->markers_mm[i] + kVestBackShift);
    if (frame->labels[i] == "head/back_left")
      frame->markers_mm[i] = frame->world_from_head * (frame->world_from_head.Inverse() * frame->markers_mm[i] + kCapBackLeftShift);
  }
}

}  // namespace irmocap::testing
