#pragma once
// Subject calibration from a labelled range-of-motion trial (issue 14, item 3): after the static
// (labelled_static.h) has taught the models and the limb distances, a trial of the same subject
// moving every joint through its range (a lab's "ROM" or any labelled trial of the session) tells
// what one standing frame cannot: how far skin carries each model marker against the others, how
// far a loose marker strays from its place, and the range of every distance the limb search
// tests. Those ranges replace the static's default tolerances, the way Qualisys AIM and Vicon
// Shogun learn a subject from a calibration trial.
//
// What is learned, each from the frames where the markers it needs are labelled:
// - per model, its layout where the static's is not the one the subject moves in (the static's
//   distances off by more than the model's tolerance in the median frame: a T-pose static's
//   acromia on a three-marker chest): the trial's mean shape, placed on the static's layout;
// - per torso/head model: `skin_drift_mm` (how far a rigid marker lies from where the model's
//   least-squares pose puts it) and each loose marker's slack (how far it lies from its place in
//   that pose), where the trial shows more than the static's defaults allow; the distance
//   tolerance stays (it is per frame, against the tracked layout; see the .cc);
// - per limb segment (shoulder-elbow, elbow-wrist, hip-knee from the hip marker or the hip joint
//   centre, knee-ankle, ankle-foot, the wrist band's width; a joint a limb cluster gives is where
//   the cluster's pose puts it): the distance becomes the middle of
//   its range (the static's value included) and the segment's tolerance half the range, widened
//   by `extrapolation`, replacing the static's default tolerance. A segment ending at a joint a
//   limb cluster gives is not learned (the cluster's pose places it, no shell), and the trial need
//   not have such a joint's calibration markers.
// A range is the `coverage` quantile of the samples (a few mislabelled ones, which lab trials
// have, do not widen it), plus `margin_mm` for noise.
#include <span>
#include <string>
#include <vector>

#include "irmocap/skeleton/labelled_static.h"
#include "irmocap/skeleton/marker_set.h"

namespace irmocap {

struct RangeOfMotionOptions {
  double coverage = 0.99;    // the fraction of a quantity's samples its learned range holds
  double margin_mm = 3.0;    // added to every learned range (noise, poses the trial lacks)
  // A segment's range is widened by this fraction of itself: the next take goes a little beyond
  // what one trial showed (a Plug-in-Gait wrist band: 78-86 mm in one walk, 78-91 in the next).
  double extrapolation = 0.5;
  size_t min_frames = 20;    // fewer samples of a quantity than this: it keeps the static's value
};

// `frames_mm` holds `num_frames` x labels.size() points, frame by frame (world mm, the static's
// world); a NaN or all-zero point is a gap. Updates `taught` (from TeachFromLabelledStatic with the
// same marker set) in place and adds a note per learned quantity. Throws std::invalid_argument when
// the sizes disagree or the trial has fewer than `min_frames` frames with the set's markers.
void LearnFromRangeOfMotion(const MarkerSet& set, std::span<const std::string> labels, std::span<const Vec3d> frames_mm,
                            size_t num_frames, TaughtActor* taught, const RangeOfMotionOptions& options = {});

}  // namespace irmocap
