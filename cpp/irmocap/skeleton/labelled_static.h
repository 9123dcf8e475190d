#pragma once
// Subject calibration from a labelled static trial: the subject stands still, every marker is
// labelled (a lab's C3D/TRC static), and a marker set (marker_set.h) says which labels play which
// part. Teaches the head and torso models and the actor's MocapConfig (limb marker distances,
// shoulder/hip markers, model names), the way a lab calibrates a subject before its trials.
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "irmocap/skeleton/marker_set.h"
#include "irmocap/skeleton/mocap_config.h"
#include "irmocap/track/rigid_model.h"

namespace irmocap {

struct LabelledStaticOptions {
  // World up in the static's coordinates. Unset: from the static itself (the subject stands:
  // feet to head), taken as the nearest axis when within 20 degrees of one (a Y-up lab's files).
  std::optional<Vec3d> up;
  std::string actor = "subject";
};

struct TaughtActor {
  std::vector<RigidModel> models;  // one per model of the marker set, named as there
  MocapConfig config;
  std::vector<std::string> notes;  // what was chosen or looked odd, in words
};

// `labels[i]` names `points_mm[i]` (world mm). Labels outside the set are ignored. Throws
// std::invalid_argument naming the marker set and the labels that are missing, have no valid
// position (NaN or all zero), or give a degenerate frame.
TaughtActor TeachFromLabelledStatic(const MarkerSet& set, std::span<const std::string> labels,
                                    std::span<const Vec3d> points_mm, const LabelledStaticOptions& options = {});

}  // namespace irmocap
